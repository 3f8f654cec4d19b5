"""The rotation between two sets of directions (Kabsch): how a camera turned between two frames.

Convention:
    ``R`` maps the first frame's camera coordinates to the second's: a static direction ``a`` seen
    in the first frame is ``b = R a`` in the second, and so is the world's up vector
    (``up_2 = R up_1``). ``R`` minimises ``sum_i w_i |R a_i - b_i|^2`` over proper rotations
    (``det R = +1``), from the SVD of ``sum_i w_i a_i b_i^T``.

Worked example:
    ``a = (1, 0, 0), (0, 1, 0)`` and ``b = (0, 1, 0), (-1, 0, 0)`` (a quarter-turn about ``z``):
    ``R = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]``.

Takes torch tensors or numpy arrays and answers in kind (:mod:`uprightnet.geometry.arrays`).
"""

from __future__ import annotations

from uprightnet.geometry.arrays import Array, namespace
from uprightnet.geometry.checks import check_last_dim

__all__ = ["rotation_angle", "rotation_between"]


def rotation_between(a: Array, b: Array, weights: Array | None = None) -> Array:
    """The proper rotation ``R`` that best maps directions ``a`` onto ``b`` (module docstring).

    Args:
        a: ``(..., N, 3)`` directions in the first frame (unit, or weighted by their length).
        b: ``(..., N, 3)`` the same directions in the second frame.
        weights: ``(..., N)`` non-negative weights; ``None``: all 1.

    Returns:
        ``(..., 3, 3)`` rotations.
    """
    check_last_dim(a, 3, "a")
    check_last_dim(b, 3, "b")
    xp = namespace(a)
    if weights is not None:
        a = a * weights[..., None]
    M = a.swapaxes(-1, -2) @ b  # (..., 3, 3): sum_i w_i a_i b_i^T
    U, _, Vh = xp.linalg.svd(M)
    V = Vh.swapaxes(-1, -2)
    d = xp.sign(xp.linalg.det(V @ U.swapaxes(-1, -2)))
    d = xp.where(d == 0, xp.ones_like(d), d)
    flip = xp.stack((xp.ones_like(d), xp.ones_like(d), d), -1)  # diag(1, 1, det): no reflection
    return (V * flip[..., None, :]) @ U.swapaxes(-1, -2)  # type: ignore[no-any-return]


def rotation_angle(R: Array) -> Array:
    """``(..., 3, 3) -> (...)``: the angle (radians) each rotation turns by."""
    xp = namespace(R)
    trace = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    return xp.acos(xp.clip((trace - 1) / 2, -1.0, 1.0))  # type: ignore[no-any-return]
