"""Cameras of the synthetic scenes: pose from (pitch, roll, yaw), intrinsics from the field of view.

Convention:
    World frame z up. The camera frame is the project's (x right, y down, z forward); ``R_wc`` maps
    camera coordinates to world coordinates, so the up vector in camera coordinates is
    ``up = R_wc^T (0, 0, 1)``. A camera with yaw ``psi`` and zero pitch and roll looks along
    ``(cos psi, sin psi, 0)``; pitch and roll then tilt it:
    ``R_wc = R_level(psi) L`` with ``L = leveling_rotation(up_from_pitch_roll(pitch, roll))`` (one
    copy of that math, in :mod:`uprightnet.geometry`). ``K`` has square pixels and the principal
    point at the image centre (``((W - 1) / 2, (H - 1) / 2)``, pixel centres at integers).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from uprightnet.geometry import centred_intrinsics, focal_for_fov, leveling_rotation, up_from_pitch_roll


@dataclass(frozen=True)
class Camera:
    K: np.ndarray  # (3, 3)
    R_wc: np.ndarray  # (3, 3) camera -> world
    position: np.ndarray  # (3,) world
    width: int
    height: int

    @property
    def up(self) -> np.ndarray:
        """``(3,)`` world up in camera coordinates."""
        return self.R_wc[2].copy()

    def pixel_rays(self, jitter: np.ndarray | None = None) -> np.ndarray:
        """World directions ``(H * W, 3)`` through pixel centres (plus ``jitter`` ``(H * W, 2)`` px)."""
        ys, xs = np.mgrid[0 : self.height, 0 : self.width]
        px = np.stack((xs.ravel(), ys.ravel()), -1).astype(np.float64)
        if jitter is not None:
            px = px + jitter
        return self.rays(px)

    def rays(self, px: np.ndarray) -> np.ndarray:
        """World directions ``(N, 3)`` through pixels ``(N, 2)`` (x, y)."""
        d_cam = np.stack(
            (
                (px[:, 0] - self.K[0, 2]) / self.K[0, 0],
                (px[:, 1] - self.K[1, 2]) / self.K[1, 1],
                np.ones(len(px)),
            ),
            -1,
        )
        d = d_cam @ self.R_wc.T
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points ``(N, 3)`` -> pixels ``(N, 2)`` (points behind the camera give nonsense)."""
        cam = (points - self.position) @ self.R_wc
        uvw = cam @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]


def intrinsics(width: int, height: int, vfov: float) -> np.ndarray:
    """``K`` with square pixels and a centred principal point for a vertical FoV (radians)."""
    return centred_intrinsics(focal_for_fov(float(vfov), height), width, height).numpy()


def camera_rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """``R_wc`` (camera -> world) of a camera with the given yaw, pitch and roll (radians)."""
    forward = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    level = np.stack((right, down, forward), 1)
    up = up_from_pitch_roll(torch.tensor(pitch, dtype=torch.float64), torch.tensor(roll, dtype=torch.float64))
    L = leveling_rotation(up).numpy()
    return level @ L
