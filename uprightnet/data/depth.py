"""Camera-frame normals from a depth map, for datasets that give depth and a pose (ScanNet, InteriorNet).

Convention: ``depth`` is z-depth in metres (0 where unknown), ``K`` the intrinsics of the depth
map; normals are unit vectors in the camera frame (x right, y down, z forward) facing the camera.
A pixel gets a normal where its four neighbours have depth within ``max_jump`` (relative) of its own.
"""

from __future__ import annotations

import numpy as np


def backproject(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``(H, W)`` depth -> ``(H, W, 3)`` camera-frame points."""
    h, w = depth.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    x = (xs - K[0, 2]) / K[0, 0]
    y = (ys - K[1, 2]) / K[1, 1]
    return np.stack((x * depth, y * depth, depth), -1)


def normals_from_depth(
    depth: np.ndarray, K: np.ndarray, max_jump: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """Normals ``(H, W, 3)`` (zero where invalid) and their validity mask ``(H, W)``."""
    d = np.asarray(depth, dtype=np.float64)
    p = backproject(d, K)
    dx = np.zeros_like(p)
    dy = np.zeros_like(p)
    dx[:, 1:-1] = p[:, 2:] - p[:, :-2]
    dy[1:-1] = p[2:] - p[:-2]
    n = np.cross(dy, dx)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    valid = (d > 0) & (norm[..., 0] > 0)
    valid[:, [0, -1]] = False
    valid[[0, -1], :] = False
    for shifted in (np.roll(d, 1, 0), np.roll(d, -1, 0), np.roll(d, 1, 1), np.roll(d, -1, 1)):
        valid &= (shifted > 0) & (np.abs(shifted - d) <= max_jump * np.maximum(d, 1e-9))
    n = np.where(norm > 0, n / np.maximum(norm, 1e-12), 0.0)
    n = np.where(((n * p).sum(-1, keepdims=True) > 0), -n, n)  # face the camera
    return np.where(valid[..., None], n, 0.0).astype(np.float32), valid
