"""Surface frames ``F = [n t b]`` and scene layout vectors ``f = F^T up``.

Convention:
    A surface frame is a 3x3 matrix whose columns are the unit normal ``n``, tangent ``t`` and
    bitangent ``b`` of a surface point, in camera coordinates (x right, y down, z forward).
    ``t`` is the up vector projected onto the tangent plane, normalised (on every wall exactly ``up``).
    On surfaces within 10 degrees of horizontal (``|n . up| > cos 10 deg``), where that projection
    vanishes, ``t = normalize(n x e_x)`` with ``e_x = (1, 0, 0)`` the camera's right axis (the paper's
    rule). ``b = n x t``. The scene layout vector is ``f = F^T up = (n . up, t . up, b . up)``.

Worked example (level camera, ``up = (0, -1, 0)``):
    floor ``n = (0, -1, 0)``: ``t = (0, 0, 1)``, ``b = (-1, 0, 0)``, ``f = (1, 0, 0)``;
    ceiling ``n = (0, 1, 0)``: ``f = (-1, 0, 0)``; any wall (``n . up = 0``): ``t = up``, ``f = (0, 1, 0)``.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from uprightnet.geometry.checks import check_last_dim, check_matrix
from uprightnet.geometry.vectors import dot, normalize

__all__ = [
    "HORIZONTAL_SURFACE_DEG",
    "frame_columns",
    "frame_map_to_frames",
    "frames_to_frame_map",
    "layout_from_frames",
    "surface_frames",
]

HORIZONTAL_SURFACE_DEG = 10.0
"""Surfaces whose normal is within this many degrees of +-up use the ``n x e_x`` tangent rule."""


def frame_columns(representation: str) -> list[int]:
    """The surface-frame columns a representation keeps: ``"ntb"`` -> ``[0, 1, 2]``, ``"nb"`` -> ``[0, 2]``.

    Raises ``ValueError`` for anything but a non-empty subset of ``"ntb"``.
    """
    r = representation
    if not r or any(c not in "ntb" for c in r) or len(set(r)) != len(r):
        raise ValueError(f"representation must be a non-empty subset of 'ntb', got {representation!r}")
    return sorted("ntb".index(c) for c in r)


def surface_frames(normals: Tensor, up: Tensor, horizontal_deg: float = HORIZONTAL_SURFACE_DEG) -> Tensor:
    """Camera-frame surface frames from camera-frame normals and the up vector.

    Args:
        normals: ``(..., 3)`` surface normals in camera coordinates (normalised here). Zero vectors
            (no surface) give all-zero frames.
        up: ``(..., 3)`` unit up vectors, broadcastable with ``normals`` (e.g. ``(B, 1, 1, 3)``
            against ``(B, H, W, 3)``).
        horizontal_deg: threshold of the horizontal-surface rule, in degrees.

    Returns:
        ``(..., 3, 3)`` frames with columns ``n, t, b``.
    """
    check_last_dim(normals, 3, "normals")
    check_last_dim(up, 3, "up")
    n = normalize(normals)
    up = up.expand_as(n)
    cos_nu = dot(n, up, keepdim=True)
    t_wall = normalize(up - cos_nu * n)
    e_x = torch.zeros_like(n)
    e_x[..., 0] = 1
    t_horizontal = normalize(torch.linalg.cross(n, e_x))
    horizontal = cos_nu.abs() > math.cos(math.radians(horizontal_deg))
    t = torch.where(horizontal, t_horizontal, t_wall)
    b = torch.linalg.cross(n, t)
    valid = (torch.linalg.vector_norm(normals, dim=-1, keepdim=True) > 0).to(n.dtype)
    return torch.stack((n, t * valid, b * valid), dim=-1)


def layout_from_frames(frames: Tensor, up: Tensor) -> Tensor:
    """Scene layout vectors ``f = F^T up``, the third row of the upright frame.

    Args:
        frames: ``(..., 3, 3)`` camera-frame surface frames, columns ``n, t, b``.
        up: ``(..., 3)`` up vectors, broadcastable with ``frames[..., 0]``.

    Returns:
        ``(..., 3)``: ``(n . up, t . up, b . up)``; floor ``(1, 0, 0)``, ceiling ``(-1, 0, 0)``,
        wall ``(0, 1, 0)``.
    """
    check_matrix(frames, 3, 3, "frames")
    check_last_dim(up, 3, "up")
    return (frames * up.unsqueeze(-1)).sum(-2)


def frame_map_to_frames(frame_map: Tensor) -> Tensor:
    """Per-pixel frames from a channel-first map.

    Args:
        frame_map: ``(..., 9, H, W)``, channels ``[n_xyz, t_xyz, b_xyz]``.

    Returns:
        ``(..., H, W, 3, 3)`` frames, columns ``n, t, b``.
    """
    if frame_map.ndim < 3 or frame_map.shape[-3] != 9:
        raise ValueError(f"frame_map must have shape (..., 9, H, W), got {tuple(frame_map.shape)}")
    *lead, _, h, w = frame_map.shape
    x = frame_map.reshape(*lead, 3, 3, h, w)  # (..., column k, component c, H, W)
    return x.movedim((-4, -3), (-1, -2))  # (..., H, W, c, k)


def frames_to_frame_map(frames: Tensor) -> Tensor:
    """Inverse of :func:`frame_map_to_frames`: ``(..., H, W, 3, 3) -> (..., 9, H, W)``."""
    if frames.ndim < 4:
        raise ValueError(f"frames must have shape (..., H, W, 3, 3), got {tuple(frames.shape)}")
    check_matrix(frames, 3, 3, "frames")
    *lead, h, w, _, _ = frames.shape
    x = frames.movedim((-1, -2), (-4, -3))  # (..., k, c, H, W)
    return x.reshape(*lead, 9, h, w)
