"""The result of an estimate: :class:`Estimate`, the camera's orientation in one photo (radians,
the caller's pixels), with its horizon, vanishing point and a JSON form."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uprightnet.geometry import horizon_line, vertical_vanishing_point
from uprightnet.inference.turns import TURN_WORDS

__all__ = ["Estimate"]


@dataclass
class Estimate:
    """The camera's orientation in one photo. Angles in radians; pixels of the caller's image."""

    up: np.ndarray  # (3,) unit world-up vector, camera frame (x right, y down, z forward)
    pitch: float  # asin(up_z), > 0: looking up
    roll: float  # atan2(up_x, -up_y), > 0: the horizon descends to the right
    sigma_pitch: float  # standard deviation, radians (inf: unconstrained)
    sigma_roll: float
    K: np.ndarray  # (3, 3) the intrinsics used
    focal_source: str  # given | exif | estimated | default
    width: int
    height: int
    method: str
    weak: bool  # True: no usable lines, or lines and network disagree (the answer is the network's)
    reason: str  # why it is weak; on a strong estimate a note (lines far from the network's answer) or ""
    n_vertical: int = 0  # vertical segments that support the answer
    n_vanishing: int = 0  # horizontal vanishing points used
    network_up: np.ndarray | None = None  # (3,) the network's own answer
    network_sigma: tuple[float, float] | None = None
    """The network's own standard deviations of its pitch and roll (radians), from a network that
    says how sure it is (``model.uncertainty``); ``None`` from one that does not."""
    segments: np.ndarray | None = None  # (N, 4) segments the line fit used
    vertical: np.ndarray | None = None  # (N,) bool, the vertical inliers among them
    maps: dict[str, np.ndarray] | None = None  # frames (9, h, w), layout (3, h, w), weights (3, h, w)
    """The network's per-pixel maps on request, of its input: the photo's centred window of at most
    :attr:`EstimatorConfig.network_aspect`, resized to about :attr:`EstimatorConfig.network_area`."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds per stage: decode, resize, network, orientation, lines, solver."""
    image: str | None = None  # the file, when one was given
    pixels: np.ndarray | None = None  # (H, W, 3) uint8, the decoded photo (with return_maps, for overlays)
    turned: int = 0  # quarter-turns (counter-clockwise) found from upright: roll near -90 k deg
    turn_probabilities: np.ndarray | None = None
    """``(4,)`` how likely the photo is turned by 0-3 quarter-turns counter-clockwise (the turn
    decision's combined answer; ``None`` where turns are not looked for)."""
    orientation_doubt: bool = False  # the orientation reported is less likely than ``turn_doubt``
    exif_orientation: int = 1  # the file's EXIF orientation tag, applied before anything else (1: none)
    focal_sigma_log: float | None = None
    """The standard deviation of ``log focal_px``: 0 for a ``K``, focal or field of view given, the
    focal search's where it was estimated (``lines.focal.search_focal``), the spread of the
    search's range where the default was assumed (``FocalSearch.spread_log``, 0.54), ``None``
    where it is not known (EXIF)."""

    @property
    def pitch_deg(self) -> float:
        return math.degrees(self.pitch)

    @property
    def roll_deg(self) -> float:
        return math.degrees(self.roll)

    @property
    def sigma_deg(self) -> tuple[float, float]:
        """``(sigma_pitch, sigma_roll)`` in degrees."""
        return math.degrees(self.sigma_pitch), math.degrees(self.sigma_roll)

    @property
    def focal_px(self) -> float:
        return float(self.K[0, 0])

    @property
    def fov_deg(self) -> float:
        """The field of view across the photo's width, degrees."""
        return math.degrees(2 * math.atan(self.width / (2 * self.focal_px)))

    @property
    def sigma_fov_deg(self) -> float | None:
        """The standard deviation of :attr:`fov_deg` (from :attr:`focal_sigma_log`), or ``None``."""
        if self.focal_sigma_log is None:
            return None
        half = self.width / (2 * self.focal_px)  # d fov / d log f = -2 half / (1 + half^2)
        return math.degrees(2 * half / (1 + half**2) * self.focal_sigma_log)

    @property
    def horizon(self) -> np.ndarray:
        """``(3,)`` homogeneous horizon line ``l = K^-T up`` scaled to ``l_x^2 + l_y^2 = 1``."""
        return horizon_line(self.K, self.up)

    @property
    def vertical_vanishing_point(self) -> np.ndarray:
        """``(3,)`` homogeneous ``K up`` (last entry 0: at infinity)."""
        return vertical_vanishing_point(self.K, self.up)

    @property
    def orientation_note(self) -> str:
        """Where the orientation is in doubt, what else it may be: "" otherwise."""
        probs = self.turn_probabilities
        if not self.orientation_doubt or probs is None:
            return ""
        other = max((k for k in range(4) if k != self.turned), key=lambda k: probs[k])
        return (
            f"orientation in doubt: {TURN_WORDS[self.turned]} {probs[self.turned]:.2f}, "
            f"{TURN_WORDS[other]} {probs[other]:.2f}"
        )

    def horizon_points(self) -> list[tuple[float, float]]:
        """Where the horizon meets the image border (0 or 2 points, pixels)."""
        a, b, c = self.horizon
        w, h = self.width - 1, self.height - 1
        points: list[tuple[float, float]] = []
        if abs(b) > 1e-12:
            for x in (0.0, float(w)):
                y = -(a * x + c) / b
                if 0 <= y <= h:
                    points.append((x, y))
        if abs(a) > 1e-12:
            for y in (0.0, float(h)):
                x = -(b * y + c) / a
                if 0 < x < w:
                    points.append((x, y))
        return sorted(set(points))[:2] if len(points) >= 2 else []

    def to_json(self) -> dict[str, Any]:
        """A JSON-safe summary (degrees, pixels)."""
        sp, sr = self.sigma_deg

        def num(x: float, digits: int) -> float | None:
            return round(float(x), digits) if math.isfinite(x) else None

        return {
            "image": self.image,
            "pitch_deg": num(self.pitch_deg, 4),
            "roll_deg": num(self.roll_deg, 4),
            "up": [num(v, 7) for v in self.up],
            "horizon": [num(v, 6) for v in self.horizon],
            "vertical_vp": [num(v, 4) for v in self.vertical_vanishing_point],
            "focal_px": num(self.focal_px, 2),
            "focal_source": self.focal_source,
            "fov_deg": round(self.fov_deg, 3),
            "sigma_fov_deg": None if self.sigma_fov_deg is None else round(self.sigma_fov_deg, 3),
            "sigma_deg": [num(sp, 4), num(sr, 4)],
            "network_sigma_deg": None
            if self.network_sigma is None
            else [num(math.degrees(v), 4) for v in self.network_sigma],
            "weak": self.weak,
            "reason": self.reason,
            "method": self.method,
            "n_vertical": self.n_vertical,
            "n_vanishing": self.n_vanishing,
            "turned": self.turned,
            "turn_probabilities": None
            if self.turn_probabilities is None
            else [num(p, 4) for p in self.turn_probabilities],
            "orientation_doubt": self.orientation_doubt,
            "exif_orientation": self.exif_orientation,
            "width": self.width,
            "height": self.height,
        }
