"""How the camera turned between consecutive frames, from features tracked in the images.

A camera's tilt changes between frames by exactly the rotation the camera makes, and that
rotation can be measured from the frames themselves far more precisely than either frame's tilt:
corners found in one frame (OpenCV's ``goodFeaturesToTrack``) are followed into the next by
pyramidal Lucas-Kanade optical flow; a homography fitted by RANSAC keeps the points that move
together (the static, distant scene), and the rotation between their viewing rays
(:func:`uprightnet.geometry.rotation_between`, through the clip's ``K``) is the camera's. On
views of real panoramas along the test paths (``uprightnet pano-video``) it predicts the next
frame's up vector to 0.004-0.014 deg (median) in about 1.3 ms a 640x480 frame (tracked at half
size). A camera that also travels (walking, a drone) adds parallax, which the homography's RANSAC
only partly removes: past a near scene the tracked rotations drift more than on the test clips, and
the smoother's drift (``--smooth``) must allow for it (docs/cli.md). Where too few points agree (too
few in all, or too small a share of those tracked, as across a cut), or the rotation is implausibly
large, the link is left unmeasured, and the smoother bridges it
(:func:`uprightnet.video.smooth.smooth_linked`).

Convention: ``R`` maps the previous frame's camera coordinates to this frame's
(``up_t = R up_{t-1}``), camera x right, y down, z forward, as everywhere in uprightnet.
"""

from __future__ import annotations

import numpy as np

from uprightnet.geometry.angles import angular_error
from uprightnet.geometry.lines import homogeneous_rays
from uprightnet.geometry.rotation import rotation_angle, rotation_between
from uprightnet.video.config import MotionConfig

__all__ = ["MotionConfig", "RotationTracker", "stack_links"]  # MotionConfig: uprightnet.video.config


class RotationTracker:
    """Feed the frames of a clip in order; each call answers the rotation from the previous one.

    ``tracker = RotationTracker(K, (w, h)); R = tracker.add(rgb)`` -> ``(3, 3)`` or ``None`` (the
    first frame, or the link could not be measured).
    """

    def __init__(self, K: np.ndarray, size: tuple[int, int], config: MotionConfig | None = None) -> None:
        self.config = config or MotionConfig()
        w, h = size
        self.scale = min(1.0, self.config.max_side / max(w, 1))
        S = np.diag([self.scale, self.scale, 1.0])
        S[0, 2] = S[1, 2] = 0.5 * self.scale - 0.5  # pixel centres stay pixel centres
        self.K = S @ np.asarray(K, dtype=np.float64)
        self.size = (max(1, round(w * self.scale)), max(1, round(h * self.scale)))
        self.previous: np.ndarray | None = None

    def _gray(self, rgb: np.ndarray) -> np.ndarray:
        import cv2

        gray = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
        if self.scale < 1.0:
            gray = cv2.resize(gray, self.size, interpolation=cv2.INTER_AREA)
        return gray  # type: ignore[no-any-return]

    def add(self, rgb: np.ndarray) -> np.ndarray | None:
        """``rgb`` ``(H, W, 3)`` uint8, the next frame -> the rotation from the previous frame."""
        gray = self._gray(rgb)
        previous, self.previous = self.previous, gray
        if previous is None or previous.shape != gray.shape:
            return None
        return self.rotation(previous, gray)

    def rotation(self, previous: np.ndarray, gray: np.ndarray) -> np.ndarray | None:
        """The rotation between two grey frames of the tracked size, or ``None``."""
        import cv2

        c = self.config
        p0 = cv2.goodFeaturesToTrack(previous, c.corners, 0.01, 8, blockSize=7)
        if p0 is None or len(p0) < c.min_points:
            return None
        p1, status, _ = cv2.calcOpticalFlowPyrLK(previous, gray, p0, None, winSize=(21, 21), maxLevel=3)
        found = status.reshape(-1) == 1
        a, b = p0.reshape(-1, 2)[found], p1.reshape(-1, 2)[found]
        if len(a) < c.min_points:
            return None
        H, inliers = cv2.findHomography(a, b, cv2.RANSAC, c.ransac_px)
        if H is None or inliers is None:
            return None
        keep = inliers.reshape(-1).astype(bool)
        if keep.sum() < max(c.min_points, c.min_share * len(keep)):
            return None
        rays = homogeneous_rays(np.stack((a[keep], b[keep])).astype(np.float64), self.K)  # (2, N, 3)
        rays = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
        R = rotation_between(rays[0], rays[1])
        misfit = np.degrees(angular_error(rays[0] @ R.T, rays[1]))
        if np.median(misfit) > c.max_residual_deg or np.degrees(rotation_angle(R)) > c.max_turn_deg:
            return None
        return R


def stack_links(links: list[np.ndarray | None]) -> np.ndarray:
    """``(T, 3, 3)``: :meth:`RotationTracker.add`'s answers frame by frame, NaN where a link was not
    measured (the form :func:`uprightnet.video.smooth.smooth_linked` takes)."""
    out = np.full((len(links), 3, 3), np.nan)
    for index, R in enumerate(links):
        if R is not None:
            out[index] = R
    return out
