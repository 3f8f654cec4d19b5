"""Image-space consequences of the up vector: horizon, vertical vanishing point, straightening.

Convention:
    Intrinsics ``K`` are in pixels with the centre of the top-left pixel at ``(0, 0)``. The horizon
    is the image of the plane through the camera centre orthogonal to ``up``: ``l = K^-T up``
    (homogeneous; a pixel ``x`` lies on it when ``l . (x, y, 1) = 0``). The vertical vanishing point
    is ``K up``, where the images of all vertical 3D lines meet.

Worked example:
    Level camera, ``K = [[500, 0, 319.5], [0, 500, 239.5], [0, 0, 1]]``: the horizon is the row
    ``y = 239.5`` (``l`` proportional to ``(0, 1, -239.5)``); pitched up 10 degrees it moves down the
    image to ``y = 239.5 + 500 tan(10 deg) = 327.66``.

Numpy arrays: the functions the estimator, ``straighten`` and ``video`` call on their numpy
paths (:func:`focal_for_fov` and :func:`centred_intrinsics` given a numpy number,
:func:`horizon_line`, :func:`vertical_vanishing_point`, :func:`centring_rotation`,
:func:`quarter_turn`, :func:`mirror`, :func:`leveling_rotation`, :func:`straighten_homography`)
take numpy arrays too and answer in kind (:mod:`uprightnet.geometry.arrays`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from uprightnet.geometry.arrays import Array, clamp_min, cross, is_array, namespace
from uprightnet.geometry.checks import check_last_dim, check_matrix
from uprightnet.geometry.vectors import normalize
from uprightnet.lazy import is_tensor

if TYPE_CHECKING:
    import torch
    from torch import Tensor
else:  # imported where a tensor first needs it (uprightnet.geometry.arrays)
    from uprightnet.lazy import torch_lazy as torch

__all__ = [
    "DEFAULT_FOV_DEG",
    "FOV_LIMITS_DEG",
    "centred_intrinsics",
    "centring_rotation",
    "extent_for_fov",
    "focal_for_fov",
    "fov_for_focal",
    "horizon_line",
    "horizon_parameters",
    "leveling_rotation",
    "mirror",
    "pixel_rays",
    "quarter_turn",
    "straighten_homography",
    "up_from_horizon",
    "vertical_vanishing_point",
]

DEFAULT_FOV_DEG = 60.0
"""The field of view (degrees, across the image's long side) assumed where nothing gives one."""
FOV_LIMITS_DEG = (1.0, 170.0)
"""Fields of view outside this range give degenerate (or no) pinhole cameras: what a given field
of view may be (the estimator, the command line, the synthetic cameras)."""


@overload
def focal_for_fov(fov: np.ndarray | np.generic, extent: float) -> np.ndarray: ...
@overload
def focal_for_fov(fov: Tensor | float, extent: float) -> Tensor: ...
def focal_for_fov(fov: Any, extent: float) -> Any:
    """The focal length (pixels) at which ``extent`` pixels span the field of view ``fov``
    (radians), any shape: ``(extent / 2) / tan(fov / 2)``. 640 px across 90 deg: 320 px. A
    numpy array or number gives numpy's answer; a plain number, a float64 tensor."""
    if is_array(fov):
        return (extent / 2) / np.tan(np.asarray(fov) / 2)  # type: ignore[no-any-return]
    if not is_tensor(fov):  # a number: float64, libm's tangent
        return torch.tensor((extent / 2) / math.tan(fov / 2), dtype=torch.float64)
    return (extent / 2) / torch.tan(fov / 2)


def extent_for_fov(fov: Tensor | float, focal: Tensor | float) -> Tensor:
    """The extent (pixels) that the field of view ``fov`` (radians) spans at ``focal`` pixels, any
    shape: ``2 focal tan(fov / 2)``, the inverse of :func:`focal_for_fov` in its extent. 90 deg
    at 320 px: 640 px."""
    if not is_tensor(fov):  # libm's tangent; a float64 tensor for numbers alone
        extent = 2 * focal * math.tan(fov / 2)  # type: ignore[arg-type]
        return extent if is_tensor(extent) else torch.tensor(extent, dtype=torch.float64)  # type: ignore[return-value]
    return 2 * focal * torch.tan(fov / 2)


def fov_for_focal(focal: Tensor | float, extent: float) -> Tensor:
    """The field of view (radians) that ``extent`` pixels span at ``focal`` pixels, any shape:
    the inverse of :func:`focal_for_fov`."""
    if not is_tensor(focal):
        return torch.tensor(2 * math.atan((extent / 2) / focal), dtype=torch.float64)  # type: ignore[operator]
    return 2 * torch.atan((extent / 2) / focal)


@overload
def centred_intrinsics(focal: np.ndarray | np.generic, width: int, height: int) -> np.ndarray: ...
@overload
def centred_intrinsics(focal: Tensor | float, width: int, height: int) -> Tensor: ...
def centred_intrinsics(focal: Any, width: int, height: int) -> Any:
    """``K`` ``(..., 3, 3)`` of square pixels with focal lengths ``focal`` (pixels, any shape
    ``(...)``) and the principal point at the centre of a ``width x height`` image,
    ``((width - 1) / 2, (height - 1) / 2)`` (this module's pixel-centre convention). A numpy
    array or number of focal lengths gives numpy ``K`` (float64 for a number)."""
    cx, cy = (width - 1) / 2, (height - 1) / 2
    if is_array(focal):
        fa = np.asarray(focal, dtype=np.result_type(focal, np.float32))
        K_np = np.zeros((*fa.shape, 3, 3), dtype=fa.dtype)
        K_np[..., 0, 0], K_np[..., 1, 1] = fa, fa
        K_np[..., 0, 2], K_np[..., 1, 2], K_np[..., 2, 2] = cx, cy, 1.0
        return K_np
    if not is_tensor(focal):  # one number: one float64 K, built at once (a tenth of the time)
        return torch.tensor([[focal, 0.0, cx], [0.0, focal, cy], [0.0, 0.0, 1.0]], dtype=torch.float64)
    f: Tensor = focal
    K = torch.zeros(*f.shape, 3, 3, dtype=f.dtype, device=f.device)
    K[..., 0, 0], K[..., 1, 1] = f, f
    K[..., 0, 2], K[..., 1, 2], K[..., 2, 2] = cx, cy, 1.0
    return K


def horizon_line(K: Array, up: Array) -> Array:
    """Homogeneous horizon line ``l = K^-T up``, scaled so that ``l_x^2 + l_y^2 = 1``.

    With that scaling, ``l . (x, y, 1)`` is the signed distance in pixels of ``(x, y)`` from the
    horizon, positive below it (on the side the up vector points away from). Level camera with
    ``cy = 239.5``: ``l = (0, -1, 239.5)``.

    Args:
        K: ``(..., 3, 3)`` intrinsics.
        up: ``(..., 3)`` up vectors, broadcastable with ``K[..., 0]``.

    Returns:
        ``(..., 3)`` lines.
    """
    check_matrix(K, 3, 3, "K")
    check_last_dim(up, 3, "up")
    xp = namespace(K)
    line = (xp.linalg.inv(K).swapaxes(-1, -2) @ up[..., None])[..., 0]
    return line / clamp_min(xp.linalg.vector_norm(line[..., :2], axis=-1, keepdims=True), 1e-12)  # type: ignore[no-any-return]


def vertical_vanishing_point(K: Array, up: Array) -> Array:
    """Homogeneous vertical vanishing point ``K up`` (third coordinate 0 when it is at infinity).

    Level camera: ``K up = (0, -fy, 0)``, the point at infinity straight up the image.

    Args:
        K: ``(..., 3, 3)`` intrinsics.
        up: ``(..., 3)`` up vectors.

    Returns:
        ``(..., 3)`` homogeneous image points; divide by the last entry for pixels.
    """
    check_matrix(K, 3, 3, "K")
    check_last_dim(up, 3, "up")
    return (K @ up[..., None])[..., 0]  # type: ignore[no-any-return]


def leveling_rotation(up: Array, remove_pitch: bool = True) -> Array:
    """Rotation ``R`` from the camera frame to a levelled camera frame.

    ``R = R_x(pitch) R_z(-roll)``: first undo the roll about the optical axis, then the pitch about
    the camera's x axis, so that ``R up = (0, -1, 0)`` and the yaw (heading) is kept. With
    ``remove_pitch=False`` only the roll is undone: ``R = R_z(-roll)`` and ``R up`` has zero x.
    Example: ``up`` of roll 90 deg is ``(1, 0, 0)``; ``R`` maps it to ``(0, -1, 0)``.

    Args:
        up: ``(..., 3)`` up vectors (normalised here).
        remove_pitch: undo the pitch too (a fully levelled camera), or only the roll.

    Returns:
        ``(..., 3, 3)`` rotation matrices.
    """
    check_last_dim(up, 3, "up")
    xp = namespace(up)
    u: Any = normalize(up)
    x, y, z = u[..., 0], u[..., 1], u[..., 2]
    rho = xp.sqrt(x * x + y * y)
    safe = rho > 1e-12
    rho_s = xp.where(safe, rho, xp.ones_like(rho))
    cos_r = xp.where(safe, -y / rho_s, xp.ones_like(rho))
    sin_r = xp.where(safe, x / rho_s, xp.zeros_like(rho))
    zero, one = xp.zeros_like(x), xp.ones_like(x)
    # R_z(-roll)
    unroll = xp.stack(
        (
            xp.stack((cos_r, sin_r, zero), -1),
            xp.stack((-sin_r, cos_r, zero), -1),
            xp.stack((zero, zero, one), -1),
        ),
        -2,
    )
    if not remove_pitch:
        return unroll  # type: ignore[no-any-return]
    cos_p, sin_p = rho, z
    # R_x(pitch): maps (0, -cos p, sin p) to (0, -1, 0)
    unpitch = xp.stack(
        (
            xp.stack((one, zero, zero), -1),
            xp.stack((zero, cos_p, -sin_p), -1),
            xp.stack((zero, sin_p, cos_p), -1),
        ),
        -2,
    )
    return unpitch @ unroll  # type: ignore[no-any-return]


def centring_rotation(K: Array, width: int, height: int) -> Array:
    """Rotation ``R`` from the frame of a camera looking through the image centre to ``K``'s frame.

    A network that never sees ``K`` learns from images whose principal point is their centre, so
    its answer is the up vector of a camera whose optical axis is the ray through the image centre
    ``c = ((width - 1) / 2, (height - 1) / 2)``: ``R`` is the smallest rotation that takes that
    camera's axis ``(0, 0, 1)`` to the ray ``K^-1 (c, 1)``, and ``R u`` puts its answer ``u`` in the
    frame of ``K`` (to first order in the principal point's offset over the focal length). The
    identity when the principal point is the centre. Example: ``fy = 675``, the principal point
    10.95 px below the centre: that ray points ``atan(10.95 / 675) = 0.93`` deg up, so a level
    camera's up vector reads as pitched up 0.93 deg in the centred camera, and ``R`` takes it back.

    Args:
        K: ``(..., 3, 3)`` intrinsics.
        width: image width, pixels.
        height: image height, pixels.

    Returns:
        ``(..., 3, 3)`` rotation matrices.
    """
    check_matrix(K, 3, 3, "K")
    xp = namespace(K)
    like: dict[str, Any] = {"dtype": K.dtype, "device": K.device}
    centre = xp.asarray([(width - 1) / 2, (height - 1) / 2, 1.0], **like)
    ray: Any = normalize(xp.linalg.solve(K, xp.broadcast_to(centre, K.shape[:-1])[..., None])[..., 0])
    z = xp.zeros_like(ray)
    z[..., 2] = 1.0
    axis = cross(z, ray)  # sin(angle) times the unit axis
    cos = ray[..., 2]
    a = xp.zeros((*ray.shape, 3), **like)  # the cross-product matrix [axis]x
    a[..., 0, 1], a[..., 0, 2], a[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    a = a - a.swapaxes(-1, -2)
    eye = xp.eye(3, **like)
    return eye + a + (a @ a) / clamp_min(1 + cos, 1e-12)[..., None, None]  # type: ignore[no-any-return]  # Rodrigues


def straighten_homography(K: Array, up: Array, remove_pitch: bool = False) -> Array:
    """Homography ``K R K^-1`` from original pixels to the pixels of the straightened photo.

    ``R`` is :func:`leveling_rotation`. By default only the roll is removed (the horizon becomes
    level and verticals through the vanishing point's column become vertical); ``remove_pitch=True``
    also removes the pitch (all vertical lines become parallel, as with a shift lens). Use it as
    ``x_straight ~ H x`` (for example with ``cv2.warpPerspective(image, H, size)``).

    Args:
        K: ``(..., 3, 3)`` intrinsics.
        up: ``(..., 3)`` up vectors.
        remove_pitch: also undo the pitch.

    Returns:
        ``(..., 3, 3)`` homographies, normalised so that ``H[..., 2, 2] = 1`` where it is non-zero.
    """
    check_matrix(K, 3, 3, "K")
    xp = namespace(K)
    R = leveling_rotation(up, remove_pitch=remove_pitch)
    H = K @ R @ xp.linalg.inv(K)
    scale = H[..., 2:3, 2:3]
    return xp.where(abs(scale) > 1e-12, H / scale, H)  # type: ignore[no-any-return]


def quarter_turn(K: Array, width: int, height: int, turns: int) -> tuple[Array, Array, Array]:
    """The camera of an image turned by ``turns`` quarter-turns counter-clockwise (``numpy.rot90``).

    Turning a ``width x height`` image rotates its camera about the optical axis. Returns
    ``(K_turned, R, A)``, each ``(..., 3, 3)`` in ``K``'s dtype: a camera-frame vector ``v`` becomes
    ``R v`` (so ``up_turned = R up``), a homogeneous pixel ``p`` becomes ``A p``, and
    ``K_turned = A K R^T`` (the turned image is ``height x width`` for an odd ``turns``).

    Convention:
        One turn maps pixel ``(x, y)`` to ``(y, width - 1 - x)`` and a vector ``(v_x, v_y, v_z)`` to
        ``(v_y, -v_x, v_z)``. Worked example: a level camera's ``up = (0, -1, 0)`` becomes
        ``(-1, 0, 0)`` after one turn: the sky is on the left, a roll of -90 deg.
    """
    check_matrix(K, 3, 3, "K")
    xp = namespace(K)
    like: dict[str, Any] = {"dtype": K.dtype, "device": K.device}
    R = xp.eye(3, **like)
    A = xp.eye(3, **like)
    w, h = width, height
    for _ in range(turns % 4):
        one = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
        step = xp.asarray([one[0], [-1.0, 0.0, w - 1], one[2]], **like)  # a turn of the current (w x h) image
        A = step @ A
        R = xp.asarray(one, **like) @ R
        w, h = h, w
    return A @ K @ R.swapaxes(-1, -2), _expanded(xp, R, K), _expanded(xp, A, K)


def _expanded(xp: Any, matrix: Any, like: Any) -> Any:
    """``matrix`` ``(3, 3)`` copied to each of ``like``'s ``(..., 3, 3)``."""
    return xp.asarray(xp.broadcast_to(matrix, like.shape), copy=True)


def mirror(K: Array, width: int) -> tuple[Array, Array, Array]:
    """The camera of an image mirrored left to right (``image[..., ::-1]`` along its width).

    Returns ``(K_mirrored, M, A)``, each ``(..., 3, 3)`` in ``K``'s dtype, as :func:`quarter_turn`
    does: a camera-frame vector ``v`` becomes ``M v`` (``M = diag(-1, 1, 1)``, its own inverse), a
    homogeneous pixel ``p`` becomes ``A p``, and ``K_mirrored = A K M``.

    Convention:
        Pixel ``(x, y)`` goes to ``(width - 1 - x, y)``; ``(v_x, v_y, v_z)`` to ``(-v_x, v_y, v_z)``.
        Worked example: a camera rolled by +10 deg (``up = (sin 10, -cos 10, 0)``) mirrored is rolled
        by -10 deg; the pitch stays.
    """
    check_matrix(K, 3, 3, "K")
    xp = namespace(K)
    like: dict[str, Any] = {"dtype": K.dtype, "device": K.device}
    M = xp.asarray([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], **like)
    A = xp.asarray([[-1.0, 0.0, width - 1], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], **like)
    return A @ K @ M, _expanded(xp, M, K), _expanded(xp, A, K)


def horizon_parameters(K: Tensor, up: Tensor, width: int, height: int) -> tuple[Tensor, Tensor]:
    """The horizon as ``(slope, offset)``, the parameters DeepHorizon and Hold-Geoffroy et al. classify.

    ``slope`` is the horizon's angle in the image (radians, ``atan(dy/dx)``; > 0: it descends to the
    right); ``offset`` is where it crosses the centre column ``x = (width - 1) / 2``, below the
    centre row, in image heights. Shapes: ``K (..., 3, 3)``, ``up (..., 3)`` -> two ``(...)``.

    Convention:
        Worked example: level camera, ``K = [[500, 0, 319.5], [0, 500, 239.5], [0, 0, 1]]``, pitched
        up 10 degrees: slope 0, offset ``500 tan(10 deg) / 480 = 0.1837`` (the horizon below the centre).
    """
    line = horizon_line(K, up)
    a, b, c = line.unbind(-1)
    cx, cy = (width - 1) / 2, (height - 1) / 2
    slope = torch.atan(-a / b)
    y = -(a * cx + c) / b
    return slope, (y - cy) / height


def up_from_horizon(K: Tensor, slope: Tensor, offset: Tensor, width: int, height: int) -> Tensor:
    """The inverse of :func:`horizon_parameters`: the unit up vector ``(..., 3)`` whose horizon has
    this ``slope`` and ``offset`` (the sign chosen so that the sky is above the horizon, ``up_y < 0``
    for rolls within +-90 degrees)."""
    cx, cy = (width - 1) / 2, (height - 1) / 2
    y = cy + offset * height
    point = torch.stack((torch.full_like(y, cx), y, torch.ones_like(y)), -1)
    direction = torch.stack((torch.cos(slope), torch.sin(slope), torch.zeros_like(slope)), -1)
    line = torch.linalg.cross(point, direction)
    up = normalize((K.transpose(-1, -2) @ line[..., None])[..., 0])
    # K^-T up . p > 0 for a pixel p above the horizon (towards -y, turned with the slope)
    above = point + torch.stack((torch.sin(slope), -torch.cos(slope), torch.zeros_like(slope)), -1)
    sign = torch.where((line * above).sum(-1) > 0, 1.0, -1.0).to(up.dtype)
    return up * sign[..., None]


def pixel_rays(K: Tensor, width: int, height: int) -> Tensor:
    """Unit viewing rays ``normalize(K^-1 (x, y, 1))`` of every pixel: ``K (B, 3, 3)`` ->
    ``(B, 3, height, width)`` (camera frame; the camera-aware network input)."""
    check_matrix(K, 3, 3, "K")
    ys, xs = torch.meshgrid(
        torch.arange(height, dtype=K.dtype, device=K.device),
        torch.arange(width, dtype=K.dtype, device=K.device),
        indexing="ij",
    )
    pixels = torch.stack((xs, ys, torch.ones_like(xs)), 0).reshape(3, -1)  # (3, H W)
    rays = torch.linalg.solve(K, pixels.expand(*K.shape[:-2], 3, height * width))
    return normalize(rays.transpose(-1, -2)).transpose(-1, -2).reshape(*K.shape[:-2], 3, height, width)
