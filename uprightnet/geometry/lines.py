"""Line segments as constraints on the up vector: interpretation planes and their residuals.

Convention:
    A segment is ``(x1, y1, x2, y2)`` in pixels (the centre of the top-left pixel at ``(0, 0)``).
    Its interpretation plane (through the camera centre and the segment) has the unit normal
    ``m = normalize((K^-1 p1) x (K^-1 p2))``. The image of a 3D line of direction ``d`` lies on
    the plane exactly when ``m . d = 0``: a vertical segment constrains the up vector by
    ``m . up = 0``, and a horizontal vanishing direction ``d`` by ``d . up = 0``; both are the
    quadratic term ``up^T (m m^T) up`` of the solver (:func:`uprightnet.geometry.solve_up`).

Worked example:
    Level camera, ``K = [[500, 0, 319.5], [0, 500, 239.5], [0, 0, 1]]``: the segment from
    ``(419.5, 100)`` to ``(419.5, 300)`` is vertical in the image, ``m = (+-1, 0, -0.2) / |.|``
    and ``m . (0, -1, 0) = 0``; its residual :func:`segment_residuals` is 0.

Noise model:
    Each end point is displaced by isotropic Gaussian noise of ``sigma_px`` pixels. To first order
    (:func:`segment_residual_std`) the residual ``r = m . u`` then has the standard deviation
    ``sigma_px * sqrt(|grad_p1 r|^2 + |grad_p2 r|^2)`` (a Sampson-style error), which makes ``r /
    std`` comparable across segments of any length and position, and ``1 / std^2`` the weight of a
    segment in the solver.

Every function takes torch tensors or numpy arrays (the line fit's) and answers in kind
(:mod:`uprightnet.geometry.arrays`).
"""

from __future__ import annotations

from uprightnet.geometry.arrays import Array, cross, namespace
from uprightnet.geometry.checks import check_last_dim, check_matrix

__all__ = [
    "homogeneous_rays",
    "segment_directions",
    "segment_normals",
    "segment_residual_std",
    "segment_residuals",
]


def homogeneous_rays(points: Array, K: Array) -> Array:
    """``K^-1 (x, y, 1)``: ``(..., N, 2)`` pixels, ``(..., 3, 3)`` -> ``(..., N, 3)`` rays (not unit)."""
    check_last_dim(points, 2, "points")
    check_matrix(K, 3, 3, "K")
    return _rays(points, namespace(K).linalg.inv(K))


def _rays(points: Array, K_inv: Array) -> Array:
    """:func:`homogeneous_rays` given ``K^-1`` ``(..., 3, 3)``."""
    xp = namespace(points)
    return xp.concat((points, xp.ones_like(points[..., :1])), -1) @ K_inv.swapaxes(-1, -2)  # type: ignore[no-any-return]


def _unit(x: Array, tiny: float) -> Array:
    """``x / |x|`` along the last axis, the norm at least ``tiny``."""
    xp = namespace(x)
    return x / xp.clip(xp.linalg.vector_norm(x, axis=-1, keepdims=True), tiny, None)  # type: ignore[no-any-return]


def segment_normals(segments: Array, K: Array) -> Array:
    """Unit normals of the segments' interpretation planes.

    Args:
        segments: ``(..., N, 4)`` end points ``(x1, y1, x2, y2)`` in pixels.
        K: ``(..., 3, 3)`` intrinsics, broadcastable over the leading dimensions.

    Returns:
        ``(..., N, 3)`` unit normals ``m`` (zero for a segment of zero length).
    """
    check_last_dim(segments, 4, "segments")
    xp = namespace(segments)
    r1 = homogeneous_rays(segments[..., :2], K)
    r2 = homogeneous_rays(segments[..., 2:], K)
    m = cross(r1, r2)
    norm = xp.linalg.vector_norm(m, axis=-1, keepdims=True)
    scale = xp.linalg.vector_norm(r1, axis=-1, keepdims=True) * xp.linalg.vector_norm(
        r2, axis=-1, keepdims=True
    )
    ok = norm > 1e-12 * scale  # rounding leaves a tiny cross product for coincident end points
    return xp.where(ok, m / xp.clip(norm, xp.finfo(m.dtype).tiny, None), 0)  # type: ignore[no-any-return]


def segment_directions(segments: Array) -> Array:
    """Unit image directions of the segments: ``(..., N, 4) -> (..., N, 2)``."""
    check_last_dim(segments, 4, "segments")
    return _unit(segments[..., 2:] - segments[..., :2], 1e-12)


def segment_residuals(normals: Array, up: Array) -> Array:
    """``m . up``: the sine of the angle between ``up`` and each interpretation plane.

    Args:
        normals: ``(..., N, 3)`` unit plane normals.
        up: ``(..., 3)`` unit up vectors.

    Returns:
        ``(..., N)`` signed residuals (0 for a segment of a vertical 3D line).
    """
    check_last_dim(normals, 3, "normals")
    check_last_dim(up, 3, "up")
    return (normals * up[..., None, :]).sum(-1)  # type: ignore[no-any-return]


def segment_residual_std(segments: Array, K: Array, up: Array, sigma_px: float = 1.0) -> Array:
    """First-order standard deviation of ``m . up`` under end-point noise of ``sigma_px`` pixels.

    With ``c = r1 x r2`` (``r_i = K^-1 p_i``), ``m = c / |c|`` and ``v = (I - m m^T) u / |c|``, the
    residual's gradient is ``r2 x v`` with respect to ``r1`` and ``v x r1`` with respect to ``r2``;
    the pixel gradients follow through ``K^-1``.

    Args:
        segments: ``(..., N, 4)`` pixels.
        K: ``(..., 3, 3)``.
        up: ``(..., 3)`` the up vector at which to linearise.
        sigma_px: end-point noise in pixels.

    Returns:
        ``(..., N)`` positive standard deviations.
    """
    check_last_dim(segments, 4, "segments")
    check_last_dim(up, 3, "up")
    check_matrix(K, 3, 3, "K")
    xp = namespace(segments)
    K_inv = xp.linalg.inv(K)  # once (a 3x3 inverse costs as much as the rest on a few hundred segments)
    r1, r2 = _rays(segments[..., :2], K_inv), _rays(segments[..., 2:], K_inv)
    c = cross(r1, r2)
    cn = xp.clip(xp.linalg.vector_norm(c, axis=-1, keepdims=True), 1e-12, None)
    m = c / cn
    u = up[..., None, :]
    v = (u - (u * m).sum(-1, keepdims=True) * m) / cn
    k_inv = K_inv[..., None, :, :2]  # (..., 1, 3, 2): d ray / d pixel
    g1 = (cross(r2, v)[..., None, :] @ k_inv)[..., 0, :]  # (..., N, 2)
    g2 = (cross(v, r1)[..., None, :] @ k_inv)[..., 0, :]
    var = (g1 * g1).sum(-1) + (g2 * g2).sum(-1)
    return sigma_px * xp.clip(xp.sqrt(var), 1e-12, None)  # type: ignore[no-any-return]
