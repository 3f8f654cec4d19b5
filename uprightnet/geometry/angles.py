"""Up vector <-> (pitch, roll), and the angular errors between up vectors.

Convention:
    Camera frame x right, y down, z forward (OpenCV). ``up`` is the unit world-up vector in camera
    coordinates; a level camera has ``up = (0, -1, 0)``.
    ``pitch = asin(up_z)`` (> 0: the camera looks up), ``roll = atan2(up_x, -up_y)`` (> 0: the horizon
    descends to the right), so ``up = (sin r cos p, -cos r cos p, sin p)``. Radians throughout.

Worked example:
    A camera pitched up 10 degrees and rolled 5 degrees has ``up = (0.08583, -0.98106, 0.17365)``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from uprightnet.lazy import is_tensor

if TYPE_CHECKING:
    import torch
    from torch import Tensor
else:  # imported where a tensor first needs it (uprightnet.geometry.arrays)
    from uprightnet.lazy import torch_lazy as torch

from uprightnet.geometry.arrays import Array, cross, is_array, namespace
from uprightnet.geometry.checks import check_last_dim

__all__ = [
    "angular_error",
    "pitch_roll_errors",
    "pitch_roll_from_up",
    "up_from_pitch_roll",
    "wrap_angle",
]


@overload
def up_from_pitch_roll(pitch: np.ndarray | np.generic, roll: np.ndarray | np.generic) -> np.ndarray: ...
@overload
def up_from_pitch_roll(pitch: Tensor | float, roll: Tensor | float) -> Tensor: ...
def up_from_pitch_roll(pitch: Any, roll: Any) -> Any:
    """Unit up vector in camera coordinates from pitch and roll.

    Convention:
        ``up = (sin(roll) cos(pitch), -cos(roll) cos(pitch), sin(pitch))``.
        Pitch 10 deg, roll 5 deg -> ``(0.08583, -0.98106, 0.17365)``; pitch 0, roll 0 -> ``(0, -1, 0)``.

    Args:
        pitch: ``(...)`` radians; a float gives a 0-d result.
        roll: ``(...)`` radians, broadcastable with ``pitch``.

    Returns:
        ``(..., 3)`` unit vectors, in the dtype and device of the inputs (numpy arrays or numbers
        for numpy ones).
    """
    if is_array(pitch) and is_array(roll):
        c = np.cos(pitch)
        return np.stack(np.broadcast_arrays(np.sin(roll) * c, -np.cos(roll) * c, np.sin(pitch)), axis=-1)
    pitch_t, roll_t = _as_tensors(pitch, roll)
    cp = torch.cos(pitch_t)
    return torch.stack((torch.sin(roll_t) * cp, -torch.cos(roll_t) * cp, torch.sin(pitch_t)), dim=-1)


def pitch_roll_from_up(up: Array) -> tuple[Array, Array]:
    """Pitch and roll (radians) of up vectors.

    Convention:
        ``pitch = asin(up_z)`` in ``[-pi/2, pi/2]``, ``roll = atan2(up_x, -up_y)`` in ``(-pi, pi]``.
        ``up = (0.08583, -0.98106, 0.17365)`` -> pitch 10 deg, roll 5 deg.

    The input need not be exactly unit length: pitch is computed as ``atan2(up_z, |up_xy|)``, which
    equals ``asin(up_z)`` for unit vectors and keeps finite gradients at the poles.

    Args:
        up: ``(..., 3)`` up vectors in camera coordinates (a tensor, or a numpy array: the answer
            in kind).

    Returns:
        ``(pitch, roll)``, each ``(...)``.
    """
    check_last_dim(up, 3, "up")
    xp = namespace(up)
    x, y, z = up[..., 0], up[..., 1], up[..., 2]
    horizontal = xp.sqrt(x * x + y * y + xp.finfo(up.dtype).tiny)
    return xp.atan2(z, horizontal), xp.atan2(x, 0.0 - y)  # 0 - y: no -0.0, so roll(0) = 0, not pi


def wrap_angle(angle: Tensor) -> Tensor:
    """Wrap angles (radians) to ``(-pi, pi]``; ``wrap_angle(3 pi / 2) = -pi / 2``.

    Args:
        angle: ``(...)`` radians.

    Returns:
        ``(...)`` radians in ``(-pi, pi]``.
    """
    wrapped = torch.remainder(angle + math.pi, 2 * math.pi) - math.pi
    return torch.where(wrapped <= -math.pi, wrapped + 2 * math.pi, wrapped)


def angular_error(up: Array, up_gt: Array) -> Array:
    """Angle (radians) between estimated and true up vectors, ``acos(u . u_gt)`` for unit vectors.

    Computed as ``atan2(|u x u_gt|, u . u_gt)``, which is accurate near 0 and pi and accepts vectors
    that are not exactly unit length. ``angular_error((0, -1, 0), (0, 0, 1)) = pi / 2``.

    Args:
        up: ``(..., 3)`` (tensors, or numpy arrays: the answer in kind).
        up_gt: ``(..., 3)``, broadcastable with ``up``.

    Returns:
        ``(...)`` radians in ``[0, pi]``.
    """
    check_last_dim(up, 3, "up")
    check_last_dim(up_gt, 3, "up_gt")
    xp = namespace(up)
    sine = xp.linalg.vector_norm(cross(up, up_gt), axis=-1)
    return xp.atan2(sine, (up * up_gt).sum(-1))  # type: ignore[no-any-return]


def pitch_roll_errors(up: Tensor, up_gt: Tensor) -> tuple[Tensor, Tensor]:
    """Absolute pitch and roll errors (radians), the roll difference wrapped to ``(-pi, pi]``.

    Example: rolls of 179 deg and -179 deg differ by 2 deg, not 358.

    Args:
        up: ``(..., 3)``.
        up_gt: ``(..., 3)``, broadcastable with ``up``.

    Returns:
        ``(pitch_error, roll_error)``, each ``(...)``, non-negative.
    """
    pitch, roll = pitch_roll_from_up(up)
    pitch_gt, roll_gt = pitch_roll_from_up(up_gt)
    return (pitch - pitch_gt).abs(), wrap_angle(roll - roll_gt).abs()


def _as_tensors(a: Tensor | float, b: Tensor | float) -> tuple[Tensor, Tensor]:
    like = a if is_tensor(a) else b if is_tensor(b) else None
    if like is None:
        dtype = torch.get_default_dtype()
        return torch.tensor(a, dtype=dtype), torch.tensor(b, dtype=dtype)
    a_t = a if is_tensor(a) else torch.tensor(a, dtype=like.dtype, device=like.device)
    b_t = b if is_tensor(b) else torch.tensor(b, dtype=like.dtype, device=like.device)
    return torch.broadcast_tensors(a_t, b_t)  # type: ignore[return-value]
