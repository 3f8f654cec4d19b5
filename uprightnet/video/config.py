"""The settings of :mod:`uprightnet.video` (the single source of the defaults of the API and of
``uprightnet video``): plain dataclasses, importable without numpy or torch, so that the command
line can show its defaults without loading them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["MotionConfig", "SmoothConfig", "VideoConfig"]


@dataclass(frozen=True)
class SmoothConfig:
    """The smoother's settings (the single source of its defaults, and of ``--smooth``)."""

    rate_deg: float = 2.0
    """RMS change of the true pitch and roll over one second (degrees): smaller is steadier, larger
    follows faster motion (chosen with every frame estimated, on clips of the training panoramas'
    held-out groups, never a dev set: docs/experiments/2026-12-24-every-frame.md)."""
    floor_deg: float = 0.3
    """Added in quadrature to every estimate's standard deviation (degrees): frames of one clip
    share their scene, so their errors are not independent and no single one is trusted beyond
    this."""
    outlier_sigmas: float = 3.0
    """An estimate further from the track than this many innovation standard deviations is
    down-weighted (its variance inflated by the square of the excess)."""
    robust_steps: int = 3
    """Smoothing passes with re-weighting after the first."""
    drift_deg: float = 0.1
    """With the camera's rotation tracked (:attr:`VideoConfig.motion`): the RMS drift over one
    second (degrees) of the tracked rotations against the truth, the only change the smoother
    then allows the world's up vector: the largest that met every goal of the video issue on the
    held-out clips (docs/experiments/2026-12-24-the-camera-rotation-between-frames.md)."""
    gap_deg: float = 1.0
    """Where the rotation between two frames could not be measured, how far (degrees RMS) the up
    vector may change between them beyond the drift (:func:`uprightnet.video.smooth.smooth_linked`)."""

    def __post_init__(self) -> None:
        if not (self.rate_deg > 0 and math.isfinite(self.rate_deg)):
            raise ValueError(f"the smoothing rate must be positive and finite, got {self.rate_deg}")
        if not (self.drift_deg > 0 and math.isfinite(self.drift_deg)):
            raise ValueError(f"the drift must be positive and finite, got {self.drift_deg}")
        if not (self.gap_deg > 0 and math.isfinite(self.gap_deg)):
            raise ValueError(f"gap_deg must be positive and finite, got {self.gap_deg}")
        if self.floor_deg < 0 or self.outlier_sigmas <= 0 or self.robust_steps < 0:
            raise ValueError("floor_deg and robust_steps must be >= 0 and outlier_sigmas > 0")


@dataclass(frozen=True)
class MotionConfig:
    """How the camera's rotation between frames is tracked (:mod:`uprightnet.video.motion`)."""

    max_side: int = 320
    """Frames are tracked at most this wide (the rays keep full precision: hundreds of points)."""
    corners: int = 300
    """Corners looked for in each frame."""
    min_points: int = 8
    """Fewer agreeing points than this leave the link unmeasured."""
    min_share: float = 0.6
    """Nor does a link where fewer than this share of the tracked points agree: across a cut
    between two scenes 0.38-0.44 of them may agree by chance, on the test clips' true links at
    least 0.89 do (docs/experiments/2026-12-24-the-camera-rotation-between-frames.md)."""
    ransac_px: float = 1.5
    """The homography's RANSAC threshold, in pixels of the tracked (reduced) frame."""
    max_turn_deg: float = 25.0
    """A larger turn between two frames is taken for a tracking failure (a cut, a flash)."""
    max_residual_deg: float = 0.5
    """The agreeing points' median ray misfit above which the rotation is not trusted."""


@dataclass(frozen=True)
class VideoConfig:
    """How a clip is estimated and levelled (the single source of the defaults of the API and
    ``uprightnet video``)."""

    every: int = 1
    """Estimate every n-th frame (the others are filled in by the smoother): every frame keeps
    640x480 at about 50 frames a second end to end on two cores of the AVX-512 host (results.md,
    "Video"); a larger n trades the shake the track can follow for speed on a slower CPU."""
    sample_frames: int = 8
    """Frames spread over the clip that settle its orientation and, without ``K``, its focal length."""
    roll_only: bool = False
    """Remove only the roll (the horizon level), not the pitch."""
    workers: int | None = None
    """Worker processes for the per-frame estimates (``None``: one a core)."""
    motion: bool = True
    """Track the camera's rotation between frames and smooth with it
    (:func:`uprightnet.video.smooth.smooth_linked`); off: each frame's tilt a random walk
    (:func:`uprightnet.video.smooth.smooth_track`)."""
    tracker: MotionConfig = field(default_factory=MotionConfig)
    smooth: SmoothConfig = field(default_factory=SmoothConfig)

    def __post_init__(self) -> None:
        if self.every < 1:
            raise ValueError(f"every must be at least 1, got {self.every}")
        if self.sample_frames < 1:
            raise ValueError(f"sample_frames must be at least 1, got {self.sample_frames}")
