"""Configuration of the synthetic-scene generator (rooms and streets): the single source of its defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from uprightnet.geometry.camera import FOV_LIMITS_DEG


@dataclass(frozen=True)
class Range:
    """A scalar distribution on ``[low, high]``: uniform, or a normal truncated to the range."""

    low: float
    high: float
    kind: Literal["uniform", "normal"] = "uniform"
    """``normal``: mean at the centre, standard deviation a quarter of the width, clipped."""

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ValueError(f"range needs low <= high, got [{self.low}, {self.high}]")
        if self.kind not in ("uniform", "normal"):
            raise ValueError(f"range kind must be 'uniform' or 'normal', got {self.kind!r}")

    def within(self, low: float, high: float, name: str) -> None:
        """Raise ``ValueError`` unless the range lies inside ``[low, high]`` (degrees, say)."""
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ValueError(f"{name} range must be finite, got [{self.low}, {self.high}]")
        if self.low < low or self.high > high:
            raise ValueError(
                f"{name} range must lie within [{low:g}, {high:g}], got [{self.low:g}, {self.high:g}]"
            )

    def sample(self, rng: np.random.Generator) -> float:
        if self.kind == "uniform":
            return float(rng.uniform(self.low, self.high))
        mid, std = (self.low + self.high) / 2, (self.high - self.low) / 4
        return float(np.clip(rng.normal(mid, std), self.low, self.high))


def check_camera_ranges(pitch: Range, roll: Range, fov: Range, fov_name: str) -> None:
    """Pitch within [-90, 90], roll within [-180, 180], a field of view within :data:`FOV_LIMITS_DEG`."""
    pitch.within(-90.0, 90.0, "pitch")
    roll.within(-180.0, 180.0, "roll")
    fov.within(*FOV_LIMITS_DEG, fov_name)


@dataclass(frozen=True)
class CameraConfig:
    """Distributions of the camera parameters (degrees and metres)."""

    pitch_deg: Range = Range(-30.0, 30.0)
    roll_deg: Range = Range(-20.0, 20.0)
    vfov_deg: Range = Range(35.0, 60.0)
    height_m: Range = Range(0.9, 1.9, "normal")
    min_view_distance_m: float = 2.0
    """The centre ray must travel at least this far: the camera looks into the room, not at a wall."""

    def __post_init__(self) -> None:
        check_camera_ranges(self.pitch_deg, self.roll_deg, self.vfov_deg, "vfov")
        self.height_m.within(0.05, 10.0, "camera height")


@dataclass(frozen=True)
class EffectsConfig:
    """Photographic variation and camera effects (probabilities per sample and strengths)."""

    enabled: bool = True
    exposure_stops: float = 0.7
    """Exposure varies uniformly by up to this many stops around the auto exposure."""
    white_balance: float = 0.08
    """Standard deviation of the log gains of the red and blue channels."""
    noise_prob: float = 0.6
    noise_max: float = 0.025
    blur_prob: float = 0.4
    blur_max_px: float = 0.9
    vignette_prob: float = 0.5
    vignette_max: float = 0.35
    jpeg_prob: float = 0.5
    jpeg_quality: tuple[int, int] = (55, 95)


@dataclass(frozen=True)
class SynthConfig:
    """Everything that defines a synthetic dataset besides its seed and length."""

    width: int = 256
    height: int = 192
    camera: CameraConfig = field(default_factory=CameraConfig)
    effects: EffectsConfig = field(default_factory=EffectsConfig)
    spp: int = 4
    """Path-traced samples per pixel (then denoised)."""
    bounces: int = 2
    """Indirect bounces after the first hit."""
    denoise: bool = True
    image_format: Literal["png", "jpg"] = "png"
    write_depth: bool = False
    scene: Literal["rooms", "streets"] = "rooms"
    """What the samples show: furnished rooms (:mod:`~uprightnet.data.synthetic.rooms`) or
    streets lined with buildings (:mod:`~uprightnet.data.synthetic.streets`)."""

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ValueError(f"image size must be at least 16x16, got {self.width}x{self.height}")
        if self.spp < 1 or self.bounces < 0:
            raise ValueError("spp must be >= 1 and bounces >= 0")
        if self.scene not in ("rooms", "streets"):
            raise ValueError(f"scene must be 'rooms' or 'streets', got {self.scene!r}")
        if self.image_format not in ("png", "jpg"):
            raise ValueError(f"image_format must be 'png' or 'jpg', got {self.image_format!r}")
