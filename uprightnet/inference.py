"""The one inference path: a photo (and optional intrinsics) in, a typed :class:`Estimate` out.

The Python API (:func:`estimate`, :class:`Estimator`), the CLI and ``evaluate`` all run
:meth:`Estimator.estimate`. Methods:

- ``network``: no lines: the up-vector network (:attr:`EstimatorConfig.model`; by default the
  pitch and roll regression ``real-lite0-reg``, or an UprightNet, whose solver works over its
  per-pixel maps), by default on the photo and its mirror image, with an optional second
  network's answer averaged in (:attr:`EstimatorConfig.mirror`, :attr:`EstimatorConfig.second_model`);
- ``lines``: line segments and vanishing points, no network (the classical baseline), with a weak
  level-camera prior so that an image without lines still gets a finite (flagged) answer;
- ``hybrid`` (default): the line fit of :mod:`uprightnet.lines.fit` with the network's up vector as
  its prior, in the same solver (where the lines leave it weak, the prior is the network method's
  answer and the fit is made again).

Intrinsics, in this order: ``K``; a focal length in pixels or a horizontal field of view (the
principal point at the image centre); the EXIF 35 mm-equivalent focal length; for ``lines`` and
``hybrid`` the focal length estimated from the segments (:mod:`uprightnet.lines.focal`); a default
field of view across the photo's long side (:attr:`EstimatorConfig.default_fov_deg`, also the
centre of the focal search's weak prior). ``Estimate.focal_source`` says which:
``given``, ``exif``, ``estimated`` or ``default``.

A photo taken sideways or upside down (without EXIF to say so) is told by the quarter-turn
classifier (:attr:`EstimatorConfig.orientation_model`) and the network's own orientation head (when
it has one) together, times a prior over the turns (:func:`combine_turn_probabilities`): when one
turn is sure enough, the estimate is made on the photo turned upright and reported in the photo's own
frame (``Estimate.turned``); where the orientation reported is less likely than
:attr:`EstimatorConfig.turn_doubt`, ``Estimate.orientation_doubt`` says so.

Convention: every pixel quantity (``K``, the horizon, the vanishing point, segments) is in the
caller's image, after EXIF orientation, with the centre of the top-left pixel at ``(0, 0)``.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import math
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image

from uprightnet.data.images import DEFAULT_MAX_PIXELS, ImageError, LoadedImage, load_image, to_rgb8
from uprightnet.geometry import (
    DEFAULT_FOV_DEG,
    centring_rotation,
    focal_for_fov,
    horizon_line,
    mirror,
    pitch_roll_from_up,
    quarter_turn,
    vertical_vanishing_point,
)
from uprightnet.lines.fit import LineConfig, fit_up
from uprightnet.lines.focal import FocalSearch, estimate_focal, focal_from_fov, intrinsics
from uprightnet.methods import METHODS, MIRRORS, Method, Mirror
from uprightnet.registry import DEFAULT_MAPS_MODEL, DEFAULT_ORIENTATION_MODEL

__all__ = [
    "METHODS",
    "Estimate",
    "Estimator",
    "EstimatorConfig",
    "ImageError",
    "combine_turn_probabilities",
    "estimate",
    "focal_from_35mm",
    "input_intrinsics",
    "prepare_image",
    "square_views",
]

ImageLike = str | Path | Image.Image | np.ndarray | torch.Tensor | LoadedImage


@dataclass(frozen=True)
class EstimatorConfig:
    """How estimates are made (the single source of the defaults of the API and the CLI)."""

    method: Method = "hybrid"
    """``network``, ``lines`` or ``hybrid``."""
    model: str | None = None
    """Registry name or checkpoint path of the up-vector network (``None``: the shipped default,
    :data:`uprightnet.registry.DEFAULT_MODEL`)."""
    device: str = "cpu"
    network_area: int = 256 * 192
    """The network sees the photo resized to about this many pixels (sides multiples of 32)."""
    network_aspect: float | None = 4 / 3
    """The network sees at most this wide or tall a centred window of the photo (width over
    height): 4:3, the shape every network here learnt from, so that a portrait or a 16:9 photo
    gives it its 4:3 middle (a centred crop keeps the up vector); ``None``: the whole photo."""
    bf16: bool = True
    """bfloat16 autocast for the network on the CPU (the solver always runs in float32 or better)."""
    mirror: Mirror = "weak"
    """When the network also looks at the photo mirrored left to right, its up vector then being
    the mean of its two answers, the mirrored one mirrored back (two looks average out part of
    each one's error; its maps and orientation head come from the photo as it is): ``always``; ``weak``
    (the default): always for the ``network`` method, and for ``hybrid`` only where the lines
    leave the estimate weak, where the network's answer is what the estimate rests on (the line
    fit is then made again with that prior), so that a photo with good lines pays nothing;
    ``never``."""
    second_model: str | None = None
    """A second up-vector network (registry name or checkpoint), asked wherever the mirror image
    is (``mirror``), about the photo and its mirror image: the up vector is then the mean
    direction of the two networks' answers, each the mean of its two looks (its maps and
    orientation head, if any, are not used); ``None`` (the default): one network."""
    maps_model: str | None = DEFAULT_MAPS_MODEL
    """Where ``model`` has no per-pixel maps (a regression network), the UprightNet (registry
    name or checkpoint) whose maps are returned on request (``return_maps``, ``predict --viz``),
    from one look at the photo as the estimate saw it; they never change the estimate.
    ``None``: no maps from such a model."""
    prior_sigma_deg: float = 10.0
    """Standard deviation given to the network's up vector as the hybrid's prior."""
    level_prior_sigma_deg: float = 45.0
    """``lines``: the weak level-camera prior that keeps an image without lines finite."""
    default_fov_deg: float = DEFAULT_FOV_DEG
    """Field of view across the photo's long side assumed when nothing gives the focal length (a
    camera held upright keeps its focal length: a portrait photo gets the same one as a landscape
    photo of the same size turned); the focal search's weak prior is centred on it too."""
    estimate_focal: bool = True
    """Estimate an unknown focal length from the segments (``lines`` and ``hybrid``)."""
    recentre: bool = True
    """Where ``K`` is known and the network does not take it, put the network's answer through
    :func:`uprightnet.geometry.centring_rotation`: such a network learnt from images centred on
    their principal point, so it answers for the ray through the image centre (YUD's principal
    point is 11 px below its centre: 0.93 deg of pitch)."""
    lsd_scale: float = 0.8
    """LSD's internal scale."""
    lsd_strips: int = 1
    """LSD searches this many side-by-side strips of the photo, one thread each, and joins the
    pieces of a segment that crosses a cut (:func:`uprightnet.lines.detect.detect_segments`).
    Two: about 60% of the lines stage's time on two cores, the same estimates within noise with
    ``K``, but worse without it on held-out panorama crops (the focal search: median 1.25 ->
    1.48 deg), so one by default."""
    max_pixels: int | None = DEFAULT_MAX_PIXELS
    """Image files larger than this are refused (a decompression bomb?); ``None``: no limit."""
    detect_turns: bool = True
    """``network`` and ``hybrid``: tell a photo taken sideways or upside down (no EXIF orientation)
    and estimate on the photo turned upright."""
    orientation_model: str | None = DEFAULT_ORIENTATION_MODEL
    """The quarter-turn classifier (registry name or checkpoint of a ``model.head=orientation``
    network), asked about all four turns of squares of the photo (``orientation_views``);
    ``None``: the network's own orientation head, when it has one."""
    orientation_side: int = 192
    """The side, in pixels, each square is resized to for the classifier."""
    orientation_views: int = 3
    """How many squares along the photo's long side the classifier looks at (1: the centre one)."""
    turn_recheck: float = 0.99
    """The classifier looks at the centre square first, and at all ``orientation_views`` only when
    that decision gives an upright photo less than this probability (on held-out and dev photos,
    the same decisions as looking at all of them always, at a third of the cost for most photos)."""
    turn_threshold: float = 0.998
    """The probability of one non-zero quarter-turn needed to turn the photo (with
    ``classifier_turn_weight``, set on held-out crops, our rooms and our streets: the setting among
    weights 1.5-3 and thresholds 0.98-0.998 that finds the most turned crops where neither it nor a
    step either way turns an upright photo of the three)."""
    turn_doubt: float = 0.5
    """An estimate whose orientation as reported (upright, or the turn found) has a probability
    below this is marked ``Estimate.orientation_doubt``: the photo may be turned by a quarter-turn
    or two that was not sure enough to act on (its answer then 90 or 180 degrees off)."""
    turn_prior: tuple[float, float, float, float] = (0.85, 0.07, 0.01, 0.07)
    """How often a photo without EXIF orientation comes turned by 0, 1, 2, 3 quarter-turns: the
    quarter-turn answers are multiplied by it (their classifiers learnt from balanced turns), so an
    upside-down answer needs far stronger evidence than a sideways one."""
    classifier_turn_weight: float = 2.25
    """The weight of the classifier's answer in the turn decision (see ``head_turn_weight``)."""
    head_turn_weight: float = 0.5
    """With a classifier: the weights of its answer and of the network's own orientation head
    (when it has one) in the decision, ``log P = classifier_turn_weight * log P_classifier +
    head_turn_weight * log P_head + log turn_prior`` renormalised (a product of the two experts,
    each sharpened or softened; set on held-out crops of the training panoramas); a head weight
    of 0: the classifier alone."""
    lines: LineConfig = field(default_factory=LineConfig)
    focal: FocalSearch = field(default_factory=FocalSearch)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.mirror not in MIRRORS:
            raise ValueError(f"mirror must be one of {', '.join(MIRRORS)}, got {self.mirror!r}")
        for name in ("prior_sigma_deg", "level_prior_sigma_deg", "default_fov_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if self.orientation_side < 32:
            raise ValueError(f"orientation_side must be at least 32, got {self.orientation_side!r}")
        prior = tuple(self.turn_prior)
        if len(prior) != 4 or not all(math.isfinite(x) and x > 0 for x in prior):
            raise ValueError(f"turn_prior must be 4 positive numbers, got {self.turn_prior!r}")
        for name in ("classifier_turn_weight", "head_turn_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a number >= 0, got {value!r}")
        if self.orientation_views < 1:
            raise ValueError(f"orientation_views must be at least 1, got {self.orientation_views!r}")
        if not 0 <= self.turn_recheck <= 1:
            raise ValueError(f"turn_recheck must be in [0, 1], got {self.turn_recheck!r}")
        if not 0 < self.turn_threshold <= 1:
            raise ValueError(f"turn_threshold must be in (0, 1], got {self.turn_threshold!r}")
        if not 0 <= self.turn_doubt <= 1:
            raise ValueError(f"turn_doubt must be in [0, 1], got {self.turn_doubt!r}")
        if not 0 < self.default_fov_deg < 180:
            raise ValueError(f"default_fov_deg must be in (0, 180), got {self.default_fov_deg}")
        if self.network_aspect is not None and not (
            math.isfinite(self.network_aspect) and self.network_aspect > 0
        ):
            raise ValueError(f"network_aspect must be a positive number or None, got {self.network_aspect!r}")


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
    def horizon(self) -> np.ndarray:
        """``(3,)`` homogeneous horizon line ``l = K^-T up`` scaled to ``l_x^2 + l_y^2 = 1``."""
        return horizon_line(torch.from_numpy(self.K), torch.from_numpy(self.up)).numpy()

    @property
    def vertical_vanishing_point(self) -> np.ndarray:
        """``(3,)`` homogeneous ``K up`` (last entry 0: at infinity)."""
        return vertical_vanishing_point(torch.from_numpy(self.K), torch.from_numpy(self.up)).numpy()

    @property
    def orientation_note(self) -> str:
        """Where the orientation is in doubt, what else it may be: "" otherwise."""
        probs = self.turn_probabilities
        if not self.orientation_doubt or probs is None:
            return ""
        other = max((k for k in range(4) if k != self.turned), key=lambda k: probs[k])
        return (
            f"orientation in doubt: {_TURN_WORDS[self.turned]} {probs[self.turned]:.2f}, "
            f"{_TURN_WORDS[other]} {probs[other]:.2f}"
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
            "sigma_deg": [num(sp, 4), num(sr, 4)],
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
            "width": self.width,
            "height": self.height,
        }


def _input_geometry(
    h: int, w: int, area: int, multiple: int, aspect: float | None = None
) -> tuple[int, int, int, int, int, int]:
    """How :func:`prepare_image` maps a ``w x h`` photo: resized to ``nw x nh``, then the
    ``cw x ch`` window at ``(x0, y0)`` cut. Returns ``(nw, nh, x0, y0, cw, ch)``."""
    vw, vh = float(w), float(h)  # the part of the photo the window shows
    if aspect is not None:
        vw, vh = min(vw, h * aspect), min(vh, w / aspect)
    s = math.sqrt(area / (vw * vh))
    cw = max(multiple, round(vw * s / multiple) * multiple)
    ch = max(multiple, round(vh * s / multiple) * multiple)
    cover = max(cw / vw, ch / vh)
    nw, nh = max(cw, round(w * cover)), max(ch, round(h * cover))
    return nw, nh, (nw - cw) // 2, (nh - ch) // 2, cw, ch


def prepare_image(
    image: np.ndarray, area: int = 256 * 192, multiple: int = 32, aspect: float | None = None
) -> np.ndarray:
    """Resize isotropically and centre-crop to about ``area`` pixels with sides multiples of ``multiple``.

    The output size is the multiple-of-32 size nearest to the image scaled to ``area``; the image is
    scaled to cover it and the overhang cropped. With ``aspect`` (width over height), the centred
    window of the photo cut is at most that wide or tall (a portrait photo gives the landscape
    middle of it). Neither step rotates the camera, so the up vector of the result is the
    original's (its intrinsics are :func:`input_intrinsics`).
    """
    h, w = image.shape[:2]
    nw, nh, x0, y0, cw, ch = _input_geometry(h, w, area, multiple, aspect)
    sx, sy = nw / w, nh / h  # the window of the photo scaled by (sx, sy): only it is resampled
    box = (x0 / sx, y0 / sy, (x0 + cw) / sx, (y0 + ch) / sy)
    return np.asarray(Image.fromarray(image).resize((cw, ch), Image.Resampling.BILINEAR, box=box))


def input_intrinsics(
    K: np.ndarray,
    width: int,
    height: int,
    area: int = 256 * 192,
    multiple: int = 32,
    aspect: float | None = None,
) -> np.ndarray:
    """``(3, 3)`` intrinsics of :func:`prepare_image`'s output for a photo with intrinsics ``K``."""
    nw, nh, x0, y0, _, _ = _input_geometry(height, width, area, multiple, aspect)
    sx, sy = nw / width, nh / height  # pixel centres: x' = sx (x + 0.5) - 0.5 - x0
    T = np.array([[sx, 0, 0.5 * sx - 0.5 - x0], [0, sy, 0.5 * sy - 0.5 - y0], [0, 0, 1.0]])
    return T @ np.asarray(K, dtype=np.float64)


def focal_from_35mm(focal_35mm: float, width: int, height: int) -> float:
    """Pixels from a 35 mm-equivalent focal length (by the diagonal, as the CIPA standard defines it)."""
    return focal_35mm * math.hypot(width, height) / math.hypot(36.0, 24.0)


def _check_focal(value: float, name: str) -> float:
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(f) and f > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return f


@dataclass
class _Prepared:
    """An image decoded and its segments found: the part of an estimate that needs no network."""

    rgb: np.ndarray
    loaded: LoadedImage | None
    segments: np.ndarray | None
    times: dict[str, float]


def _as_rgb8(
    image: ImageLike, max_pixels: int | None = DEFAULT_MAX_PIXELS
) -> tuple[np.ndarray, LoadedImage | None]:
    """Any accepted image -> ``(H, W, 3)`` uint8 RGB (and the loaded file's metadata)."""
    if isinstance(image, str | Path):
        loaded = load_image(image, max_pixels)
        return loaded.rgb, loaded
    if isinstance(image, LoadedImage):
        return image.rgb, image
    if isinstance(image, Image.Image):
        return to_rgb8(image), None
    if isinstance(image, torch.Tensor):
        if image.ndim != 3 or image.shape[0] not in (1, 3):
            raise ValueError(f"an image tensor must be (3, H, W) (or (B, 3, H, W)), got {tuple(image.shape)}")
        image = image.detach().cpu().permute(1, 2, 0).numpy()
    if isinstance(image, np.ndarray):
        a = image
        if a.ndim == 2:
            a = a[..., None]
        if a.ndim != 3 or a.shape[2] not in (1, 3, 4):
            raise ValueError(f"an image array must be (H, W), (H, W, 3) or (H, W, 4), got {image.shape}")
        a = a[..., :3]
        if a.shape[2] == 1:
            a = np.repeat(a, 3, axis=2)
        if a.dtype == np.uint8:
            return np.ascontiguousarray(a), None
        if a.dtype == np.uint16:
            return (a.astype(np.float64) / 65535 * 255).round().astype(np.uint8), None
        if np.issubdtype(a.dtype, np.floating):
            if not np.isfinite(a).all():
                raise ValueError("the image holds NaN or infinite values")
            if a.min() < -1e-3 or a.max() > 1 + 1e-3:
                raise ValueError(
                    f"a float image must be in [0, 1], got values in [{a.min():.3g}, {a.max():.3g}] "
                    "(divide 0..255 values by 255)"
                )
            return np.clip(np.rint(a * 255), 0, 255).astype(np.uint8), None
        raise ValueError(f"unsupported image dtype {a.dtype} (use uint8, uint16 or floats in [0, 1])")
    raise TypeError(f"unsupported image type {type(image).__name__}")


class Estimator:
    """Reusable estimation (the network is loaded once, on first use).

    Example:
        >>> est = Estimator(method="hybrid").estimate("photo.jpg")  # doctest: +SKIP
        >>> est.pitch_deg, est.roll_deg  # doctest: +SKIP
    """

    def __init__(self, config: EstimatorConfig | None = None, **overrides: Any) -> None:
        base = config or EstimatorConfig()
        self.config = replace(base, **overrides) if overrides else base
        self._model: torch.nn.Module | None = None
        self._orientation_model: torch.nn.Module | None = None
        self._second_model: torch.nn.Module | None = None
        self._maps_model: torch.nn.Module | None = None

    def _load(self, name: str | None) -> torch.nn.Module:
        from uprightnet.registry import load_model

        model = load_model(name, self.config.device)
        return model.to(memory_format=torch.channels_last)  # 1.5-3x faster convolutions on CPUs

    def _input(self, small: np.ndarray) -> torch.Tensor:
        """``(h, w, 3)`` uint8 -> ``(1, 3, h, w)`` float in [0, 1], channels-last, on the device."""
        x = torch.from_numpy(small.copy()).permute(2, 0, 1)[None].float().div(255)
        return x.to(self.config.device).contiguous(memory_format=torch.channels_last)

    @contextlib.contextmanager
    def _inference(self) -> Iterator[None]:
        """No gradients; bfloat16 autocast on the CPU when ``config.bf16``."""
        kind = torch.device(self.config.device).type
        bf16 = self.config.bf16 and kind == "cpu"
        with torch.no_grad(), torch.autocast(kind, dtype=torch.bfloat16, enabled=bf16):
            yield

    def _load_up_network(self, name: str | None, role: str) -> torch.nn.Module:
        """An up-vector network (not a quarter-turn classifier) for ``role``."""
        model = self._load(name)
        if getattr(getattr(model, "config", None), "classifier", False):
            raise ValueError(
                f"{role} {name!r} is a quarter-turn classifier, not an up-vector network: "
                "give it as orientation_model"
            )
        return model

    @property
    def model(self) -> torch.nn.Module:
        if self._model is None:
            self._model = self._load_up_network(self.config.model, "model")
        return self._model

    @property
    def second_model(self) -> torch.nn.Module | None:
        """The second up-vector network (loaded on first use), or ``None``."""
        if self._second_model is None and self.config.second_model is not None:
            self._second_model = self._load_up_network(self.config.second_model, "second_model")
        return self._second_model

    @property
    def maps_model(self) -> torch.nn.Module | None:
        """The UprightNet of :attr:`EstimatorConfig.maps_model` (loaded on first use), or ``None``."""
        if self._maps_model is None and self.config.maps_model is not None:
            model = self._load_up_network(self.config.maps_model, "maps_model")
            if not hasattr(model, "maps"):
                raise ValueError(f"maps_model {self.config.maps_model!r} has no per-pixel maps")
            self._maps_model = model
        return self._maps_model

    @property
    def orientation_model(self) -> torch.nn.Module | None:
        """The quarter-turn classifier (loaded on first use), or ``None`` to use the network's head."""
        if self.config.orientation_model is None:
            return None
        if self._orientation_model is None:
            model = self._load(self.config.orientation_model)
            if not hasattr(model, "turn_logits"):
                raise ValueError(
                    f"orientation_model {self.config.orientation_model!r} does not tell quarter-turns"
                )
            self._orientation_model = model
        return self._orientation_model

    def turn_probabilities(
        self,
        rgb: np.ndarray,
        times: dict[str, float] | None = None,
        views: int | None = None,
        centre: np.ndarray | None = None,
    ) -> np.ndarray:
        """``(4,)`` probabilities that an ``(H, W, 3)`` uint8 photo is turned by 0-3 counter-clockwise
        quarter-turns: the classifier's answers on all four turns of each of ``views`` (default
        :attr:`EstimatorConfig.orientation_views`) squares spread along the photo's long side
        (:func:`square_views`), combined as a geometric mean (renormalised), as
        :func:`uprightnet.models.orientation.turn_probabilities` combines the turns. ``centre``:
        the answer already given for the centre square alone (``views=1``), taken as it is rather
        than asked again when an odd number of views includes that square."""
        from uprightnet.models.orientation import turn_probabilities

        model = self.orientation_model
        if model is None:
            raise ValueError("no quarter-turn classifier: set orientation_model")
        t = time.perf_counter()
        side = self.config.orientation_side
        chosen = square_views(rgb, views or self.config.orientation_views)
        known = []
        if centre is not None and len(chosen) % 2 == 1:
            del chosen[len(chosen) // 2]
            known = [torch.as_tensor(centre, dtype=torch.float64)]
        squares = [
            self._input(prepare_image(np.ascontiguousarray(square), side * side, multiple=1))
            for square in chosen
        ]
        answers = list(known)
        if squares:
            with self._inference():
                answers.append(turn_probabilities(model, torch.cat(squares)).double().cpu())
        probs = torch.cat([a.reshape(-1, 4) for a in answers])
        combined = torch.softmax(torch.log(probs.clamp_min(1e-12)).mean(0), 0)
        if times is not None:
            times["orientation"] = times.get("orientation", 0.0) + time.perf_counter() - t
        return combined.numpy()  # type: ignore[no-any-return]

    def _network(
        self,
        rgb: np.ndarray,
        maps: bool,
        times: dict[str, float],
        K: np.ndarray | None = None,
        looks: tuple[bool, ...] = (False,),
        network: torch.nn.Module | None = None,
    ) -> tuple[np.ndarray, dict[str, np.ndarray] | None, np.ndarray | None]:
        """The network's up vector, its maps (on request: the network's own, an UprightNet's, else
        those of :attr:`maps_model` for the first network) and its quarter-turn probabilities
        ``(4,)`` (``None`` without an orientation head). ``K``: the photo's
        intrinsics, for a baseline that needs them (else it uses its own or the default FoV), and
        to put the answer of a network that does not take them into their frame
        (:attr:`EstimatorConfig.recentre`).
        ``looks``: one batch of the photo as it is (``False``) or mirrored (``True``); the up
        vector is the mean of their answers, each mirrored back; maps and turns come from the first.
        ``network``: which network (default :attr:`model`)."""
        t = time.perf_counter()
        small = prepare_image(rgb, self.config.network_area, aspect=self.config.network_aspect)
        times["resize"] = times.get("resize", 0.0) + time.perf_counter() - t
        model = network if network is not None else self.model  # loaded on first use, outside the timings
        t = time.perf_counter()
        x0 = self._input(small)
        _, M, _ = mirror(torch.eye(3, dtype=torch.float64), small.shape[1])
        x = torch.cat([x0.flip(3) if m else x0 for m in looks]).contiguous(memory_format=torch.channels_last)
        kwargs = self._intrinsics_input(model, rgb.shape[:2], K, looks, small.shape[1])
        with self._inference():
            pred = model(x, **kwargs)
        ups = torch.nn.functional.normalize(pred.up.double().cpu(), dim=-1)
        up = _mean_direction(np.stack([(M @ u if m else u).numpy() for u, m in zip(ups, looks, strict=True)]))
        if K is not None and self.config.recentre and not getattr(model, "takes_intrinsics", False):
            K_in = self._input_intrinsics(rgb.shape[:2], K)
            R = centring_rotation(torch.from_numpy(K_in), small.shape[1], small.shape[0])
            up = R.numpy() @ up
        out = None
        if maps and hasattr(pred, "frames"):
            out = {k: getattr(pred, k)[0].float().cpu().numpy() for k in ("frames", "layout", "weights")}
        elif maps and network is None and self.maps_model is not None:
            out = self._maps_of(self.maps_model, x0, rgb.shape[:2], K)
        turns = None
        if pred.orientation is not None:
            turns = torch.softmax(pred.orientation[0].double(), 0).cpu().numpy()
        times["network"] = times.get("network", 0.0) + time.perf_counter() - t
        return up, out, turns

    def _maps_of(
        self, model: torch.nn.Module, x: torch.Tensor, size: tuple[int, int], K: np.ndarray | None
    ) -> dict[str, np.ndarray]:
        """An UprightNet's ``frames`` ``(9, h, w)``, ``layout`` and ``weights`` ``(3, h, w)`` for
        the network input ``x`` ``(1, 3, h, w)`` of an ``size = (H, W)`` photo."""
        kwargs = self._intrinsics_input(model, size, K, (False,), x.shape[-1])
        with self._inference():
            frames, layout, weights = model.maps(x, **kwargs)  # type: ignore[operator]
        return {
            k: v[0].float().cpu().numpy()
            for k, v in (("frames", frames), ("layout", layout), ("weights", weights))
        }

    def _intrinsics_input(
        self,
        model: torch.nn.Module,
        size: tuple[int, int],
        K: np.ndarray | None,
        looks: tuple[bool, ...],
        width: int,
    ) -> dict[str, torch.Tensor]:
        """``{"K": (len(looks), 3, 3)}``, the network input's intrinsics (``width`` pixels wide) for
        each look of a ``size = (H, W)`` photo, mirrored for a mirrored look, for a model that takes
        them; ``{}`` for one that does not (or keeps an unknown ``K`` unknown)."""
        K_in = self._input_intrinsics(size, K) if getattr(model, "takes_intrinsics", False) else None
        if K_in is None:
            return {}
        K_t = torch.from_numpy(K_in)[None]
        K_m = mirror(K_t, width)[0]
        return {"K": torch.cat([K_m if m else K_t for m in looks]).float().to(self.config.device)}

    def _mirrored_mean(
        self, rgb: np.ndarray, up: np.ndarray, K: np.ndarray | None, times: dict[str, float]
    ) -> np.ndarray:
        """The mean direction of the network's ``up`` for the photo and its answer for the mirror
        image, mirrored back (:attr:`EstimatorConfig.mirror` ``weak``), with the second network's
        (:meth:`_second_opinion`)."""
        up = _mean_direction(np.stack([up, self._network(rgb, False, times, K, (True,))[0]]))
        return self._second_opinion(rgb, up, K, times)

    def _second_opinion(
        self, rgb: np.ndarray, up: np.ndarray, K: np.ndarray | None, times: dict[str, float]
    ) -> np.ndarray:
        """``up`` (the first network's answer) and the second network's for the photo and its
        mirror image, weighted alike (:attr:`EstimatorConfig.second_model`); ``up`` without one."""
        second = self.second_model
        if second is None:
            return up
        other = self._network(rgb, False, times, K, (False, True), second)[0]
        return _mean_direction(np.stack([up, other]))

    def _with_second(
        self,
        rgb: np.ndarray,
        net: tuple[np.ndarray, dict[str, np.ndarray] | None, np.ndarray | None],
        K: np.ndarray | None,
        times: dict[str, float],
    ) -> tuple[np.ndarray, dict[str, np.ndarray] | None, np.ndarray | None]:
        """``net``, the first network's answer from :meth:`_first_looks`, with the second network's
        averaged in where those looks include the mirror image (asked only once the photo's turn
        is settled: a photo found turned is looked at again upright)."""
        if len(self._first_looks()) == 1:
            return net
        return self._second_opinion(rgb, net[0], K, times), net[1], net[2]

    def _first_looks(self) -> tuple[bool, ...]:
        """The network's looks before any line fit (``EstimatorConfig.mirror``)."""
        mode = self.config.mirror
        both = mode == "always" or (mode == "weak" and self.config.method == "network")
        return (False, True) if both else (False,)

    def default_focal(self, width: int, height: int) -> float:
        """The focal length (pixels) assumed where nothing gives it (``default_fov_deg``)."""
        return focal_from_fov(self.config.default_fov_deg, width, height)

    def _estimated_intrinsics(
        self, segments: np.ndarray, size: tuple[int, int], prior: np.ndarray | None, prior_sigma_deg: float
    ) -> np.ndarray | None:
        """``(3, 3)`` centred ``K`` at the focal length the ``(N, 4)`` segments of a ``size = (w, h)``
        photo give (:func:`~uprightnet.lines.focal.estimate_focal`, with an up-vector ``prior`` of
        ``prior_sigma_deg`` or none), or ``None`` where they give none."""
        w, h = size
        config = self.config
        f = estimate_focal(
            segments, size, prior, prior_sigma_deg, config.lines, config.focal, self.default_focal(w, h)
        )
        return intrinsics(f, w, h) if f is not None and math.isfinite(f) and f > 0 else None

    def _input_intrinsics(self, size: tuple[int, int], K: np.ndarray | None) -> np.ndarray | None:
        """``K`` of the network's input for a ``size = (h, w)`` photo; an unknown ``K`` stays
        unknown for a model that predicts its own field of view, else it is the default's."""
        h, w = size
        if K is None:
            if getattr(self.model, "predicts_fov", False):
                return None
            K = intrinsics(self.default_focal(w, h), w, h)
        return input_intrinsics(K, w, h, self.config.network_area, aspect=self.config.network_aspect)

    def _intrinsics(
        self,
        size: tuple[int, int],
        K: np.ndarray | torch.Tensor | Sequence[Sequence[float]] | None,
        focal_px: float | None,
        fov_deg: float | None,
        focal_35mm: float | None,
    ) -> tuple[np.ndarray | None, str]:
        w, h = size
        given = sum(v is not None for v in (K, focal_px, fov_deg))
        if given > 1:
            raise ValueError("give at most one of K, focal_px and fov_deg")
        if K is not None:
            Km = np.asarray(K.detach().cpu() if isinstance(K, torch.Tensor) else K, dtype=np.float64)
            if Km.shape != (3, 3) or not np.isfinite(Km).all():
                raise ValueError(f"K must be a finite 3x3 matrix, got shape {Km.shape}")
            if not (Km[0, 0] > 0 and Km[1, 1] > 0) or abs(np.linalg.det(Km)) < 1e-12:
                raise ValueError("K must have positive focal lengths")
            return Km, "given"
        if focal_px is not None:
            return intrinsics(_check_focal(focal_px, "focal_px"), w, h), "given"
        if fov_deg is not None:
            fov = _check_focal(fov_deg, "fov_deg")
            if fov >= 180:
                raise ValueError(f"fov_deg must be below 180, got {fov_deg!r}")
            return intrinsics(float(focal_for_fov(math.radians(fov), w)), w, h), "given"
        if focal_35mm is not None:
            return intrinsics(focal_from_35mm(focal_35mm, w, h), w, h), "exif"
        return None, "unknown"

    def estimate(
        self,
        image: ImageLike,
        K: np.ndarray | torch.Tensor | None = None,
        focal_px: float | None = None,
        fov_deg: float | None = None,
        return_maps: bool = False,
    ) -> Estimate:
        """Estimate the camera's orientation in one photo.

        Args:
            image: a file path (or a :class:`~uprightnet.data.images.LoadedImage`), a PIL image,
                an ``(H, W, 3)`` uint8 array (or floats in [0, 1]), or a
                ``(3, H, W)`` tensor in [0, 1].
            K: ``(3, 3)`` intrinsics of ``image``; or ``focal_px`` (pixels) or ``fov_deg``
                (horizontal field of view), with the principal point at the centre.
            return_maps: keep the network's per-pixel maps in ``Estimate.maps``.

        Raises:
            ImageError: the file cannot be read. ValueError: bad intrinsics or array.
        """
        return self._finish(self._prepare(image), K, focal_px, fov_deg, return_maps)

    def estimate_iter(
        self,
        images: Iterable[ImageLike],
        K: np.ndarray | torch.Tensor | None = None,
        focal_px: float | None = None,
        fov_deg: float | None = None,
        return_maps: bool = False,
    ) -> Iterator[Estimate | Exception]:
        """:meth:`estimate` over many images, with both cores busy: while the network and the fit
        run on one image (torch's threads), a background thread decodes the next one and finds its
        segments (OpenCV releases the GIL). Yields, in order, an :class:`Estimate` or the
        :class:`ImageError` / ``ValueError`` of an image that could not be used."""
        from concurrent.futures import Future, ThreadPoolExecutor

        def safe_prepare(image: ImageLike) -> _Prepared | Exception:
            try:
                return self._prepare(image)
            except (ImageError, ValueError) as error:
                return error

        with ThreadPoolExecutor(1) as pool:
            pending: list[Future[_Prepared | Exception]] = []
            iterator = iter(images)
            for image in itertools.islice(iterator, 2):
                pending.append(pool.submit(safe_prepare, image))
            while pending:
                prepared = pending.pop(0).result()
                following = next(iterator, None)
                if following is not None:
                    pending.append(pool.submit(safe_prepare, following))
                if isinstance(prepared, Exception):
                    yield prepared
                    continue
                try:
                    yield self._finish(prepared, K, focal_px, fov_deg, return_maps)
                except (ImageError, ValueError) as error:
                    yield error

    def _prepare(self, image: ImageLike) -> _Prepared:
        """Decode and find the segments (no torch: safe in a worker thread)."""
        times: dict[str, float] = {}
        t = time.perf_counter()
        rgb, loaded = _as_rgb8(image, self.config.max_pixels)
        times["decode"] = time.perf_counter() - t
        h, w = rgb.shape[:2]
        segments = None
        if self.config.method != "network" and min(w, h) >= 8:
            from uprightnet.lines.detect import detect_segments

            t = time.perf_counter()
            segments = detect_segments(rgb, scale=self.config.lsd_scale, strips=self.config.lsd_strips)
            times["lines"] = time.perf_counter() - t
        return _Prepared(rgb, loaded, segments, times)

    def _finish(
        self,
        prepared: _Prepared,
        K: np.ndarray | torch.Tensor | None,
        focal_px: float | None,
        fov_deg: float | None,
        return_maps: bool,
    ) -> Estimate:
        config = self.config
        rgb, loaded, times = prepared.rgb, prepared.loaded, dict(prepared.times)
        h, w = rgb.shape[:2]
        Kp, source = self._intrinsics((w, h), K, focal_px, fov_deg, loaded.focal_35mm if loaded else None)
        net: tuple[np.ndarray, dict[str, np.ndarray] | None, np.ndarray | None] | None = None
        segments = prepared.segments
        if Kp is None and segments is not None and config.method != "lines" and config.estimate_focal:
            model = self.model
            if getattr(model, "takes_intrinsics", False) and not getattr(model, "predicts_fov", False):
                # a camera-aware network sees K: estimate the focal first, from the segments alone
                Kp = self._estimated_intrinsics(segments, (w, h), None, config.level_prior_sigma_deg)
                source = "estimated" if Kp is not None else source
        turned = 0
        probs: np.ndarray | None = None  # the turn decision's (4,) probabilities
        if config.method != "lines" or return_maps:
            net = self._network(rgb, return_maps, times, Kp, self._first_looks())
            if config.method != "lines" and config.detect_turns:
                # the classifier when there is one (with the network's own head, weighted), else
                # the network's head alone (or nothing)
                head = net[2]
                if config.orientation_model is not None:
                    # the centre square first; all the views only where that leaves doubt
                    weights = (config.classifier_turn_weight, config.head_turn_weight)
                    classifier = self.turn_probabilities(rgb, times, views=1)
                    probs = combine_turn_probabilities(classifier, head, weights, config.turn_prior)
                    if config.orientation_views > 1 and probs is not None and probs[0] < config.turn_recheck:
                        classifier = self.turn_probabilities(rgb, times, centre=classifier)
                        probs = combine_turn_probabilities(classifier, head, weights, config.turn_prior)
                else:
                    probs = combine_turn_probabilities(head, None, (1.0, 0.0), config.turn_prior)
                if probs is not None:
                    best = int(np.argmax(probs))
                    turned = best if probs[best] >= config.turn_threshold else 0
        if turned:
            est = self._turned(prepared, turned, Kp, source, return_maps, times)
        else:
            net = None if net is None else self._with_second(rgb, net, Kp, times)
            est = self._solve(prepared, Kp, source, net, times)
        if probs is not None:
            est.turn_probabilities = probs
            est.orientation_doubt = bool(probs[turned] < config.turn_doubt)
        est.pixels = prepared.rgb if return_maps else None
        return est

    def _turned(
        self,
        prepared: _Prepared,
        turned: int,
        Kp: np.ndarray | None,
        source: str,
        return_maps: bool,
        times: dict[str, float],
    ) -> Estimate:
        """The estimate of a photo found turned by ``turned`` quarter-turns: made on the photo
        turned upright, then every quantity turned back into the photo's frame."""
        h, w = prepared.rgb.shape[:2]
        eye = torch.eye(3, dtype=torch.float64)
        K_up, R, A = (
            m.numpy() for m in quarter_turn(torch.from_numpy(Kp) if Kp is not None else eye, w, h, -turned)
        )
        segments = None if prepared.segments is None else _map_segments(prepared.segments, A)
        upright = _Prepared(
            np.ascontiguousarray(np.rot90(prepared.rgb, -turned)), prepared.loaded, segments, {}
        )
        K_upright = K_up if Kp is not None else None
        net = self._network(upright.rgb, return_maps, times, K_upright, self._first_looks())
        net = self._with_second(upright.rgb, net, K_upright, times)
        est = self._solve(upright, K_upright, source, net, times)
        A_inv = np.linalg.inv(A)
        est.up = R.T @ est.up
        est.pitch, est.roll = (float(a) for a in pitch_roll_from_up(torch.from_numpy(est.up)))
        if est.network_up is not None:
            est.network_up = R.T @ est.network_up
        est.K = Kp if Kp is not None else A_inv @ est.K @ R
        if est.segments is not None:
            est.segments = _map_segments(est.segments, A_inv)
        if est.maps is not None:  # back to the photo's pixels; frame vectors into its camera frame
            maps = {k: np.ascontiguousarray(np.rot90(v, turned, axes=(1, 2))) for k, v in est.maps.items()}
            f = maps["frames"]
            maps["frames"] = np.einsum("ij,cjhw->cihw", R.T, f.reshape(3, 3, *f.shape[1:])).reshape(f.shape)
            est.maps = maps
        est.width, est.height, est.turned = w, h, turned
        return est

    def _solve(
        self,
        prepared: _Prepared,
        Kp: np.ndarray | None,
        source: str,
        net: tuple[np.ndarray, dict[str, np.ndarray] | None, np.ndarray | None] | None,
        times: dict[str, float],
    ) -> Estimate:
        """Intrinsics (estimated when unknown), the line fit with the network's prior, the result."""
        config = self.config
        rgb, loaded, segments = prepared.rgb, prepared.loaded, prepared.segments
        h, w = rgb.shape[:2]
        net_up, maps = (net[0], net[1]) if net is not None else (None, None)
        K_network = Kp  # what the network saw
        if config.method == "lines":
            prior, prior_sigma = None, config.level_prior_sigma_deg
        else:
            prior, prior_sigma = net_up, config.prior_sigma_deg
        t = time.perf_counter()
        looked = times.get("resize", 0.0) + times.get("network", 0.0)  # a second look is not the solver's
        rests_on_network = config.mirror == "weak" and config.method == "hybrid"
        if Kp is None:
            if segments is not None and config.estimate_focal:
                Kp = self._estimated_intrinsics(segments, (w, h), prior, prior_sigma)
            if Kp is not None:
                source = "estimated"
            else:
                Kp, source = intrinsics(self.default_focal(w, h), w, h), "default"
        if segments is None:
            assert net_up is not None or config.method == "network"
            if rests_on_network and net_up is not None:
                net_up = self._mirrored_mean(rgb, net_up, K_network, times)
            up = net_up if net_up is not None else np.array([0.0, -1.0, 0.0])
            sigma = (math.radians(prior_sigma),) * 2
            weak, reason = config.method != "network", "" if config.method == "network" else "image too small"
            n_vert, n_vp, used, vertical = 0, 0, None, None
        else:
            fit, used_t = fit_up(segments, Kp, (w, h), prior, prior_sigma, config.lines)
            if fit.weak and rests_on_network and net_up is not None:
                # the estimate rests on the network: ask it about the mirror image too, fit again
                net_up = prior = self._mirrored_mean(rgb, net_up, K_network, times)
                fit, used_t = fit_up(segments, Kp, (w, h), prior, prior_sigma, config.lines)
            up = fit.up.numpy()
            sigma = (float(fit.sigma[0]), float(fit.sigma[1]))
            weak, reason = fit.weak, fit.reason
            n_vert, n_vp = int(fit.vertical.sum()), len(fit.vanishing)
            used, vertical = used_t.numpy(), fit.vertical.numpy()
        looked = times.get("resize", 0.0) + times.get("network", 0.0) - looked
        times["solver"] = time.perf_counter() - t - looked
        pitch, roll = (float(a) for a in pitch_roll_from_up(torch.from_numpy(up)))
        return Estimate(
            up=up,
            pitch=pitch,
            roll=roll,
            sigma_pitch=sigma[0],
            sigma_roll=sigma[1],
            K=Kp,
            focal_source=source,
            width=w,
            height=h,
            method=config.method,
            weak=bool(weak),
            reason=reason,
            n_vertical=n_vert,
            n_vanishing=n_vp,
            network_up=net_up,
            segments=used,
            vertical=vertical,
            maps=maps,
            timings=times,
            image=loaded.path if loaded else None,
        )

    def estimate_many(self, images: Sequence[ImageLike] | torch.Tensor, **kwargs: Any) -> list[Estimate]:
        """:meth:`estimate` for each image (a ``(B, 3, H, W)`` tensor counts as ``B`` images)."""
        if isinstance(images, torch.Tensor):
            if images.ndim != 4:
                raise ValueError(f"a batch must be (B, 3, H, W), got {tuple(images.shape)}")
            images = list(images)
        return [self.estimate(im, **kwargs) for im in images]


_TURN_WORDS = ("upright", "turned 90 deg counter-clockwise", "upside down", "turned 90 deg clockwise")
"""What 0-3 counter-clockwise quarter-turns from upright look like, in words."""


def _mean_direction(ups: np.ndarray) -> np.ndarray:
    """The mean direction of ``(N, 3)`` unit vectors (the first, should they cancel out)."""
    total = ups.sum(0)
    norm = float(np.linalg.norm(total))
    return total / norm if norm > 1e-6 else ups[0]


def square_views(rgb: np.ndarray, count: int) -> list[np.ndarray]:
    """``count`` squares of side ``min(H, W)`` of an ``(H, W, C)`` image, spread evenly along its
    long side from one end to the other (one: the centre square); views, not copies."""
    h, w = rgb.shape[:2]
    s = min(h, w)
    if count == 1:
        starts = [(max(h, w) - s) // 2]
    else:
        starts = [(max(h, w) - s) * i // (count - 1) for i in range(count)]
    if w >= h:
        return [rgb[(h - s) // 2 : (h - s) // 2 + s, x : x + s] for x in starts]
    return [rgb[y : y + s, (w - s) // 2 : (w - s) // 2 + s] for y in starts]


def combine_turn_probabilities(
    p: np.ndarray | None,
    q: np.ndarray | None,
    weights: tuple[float, float] = (1.0, 1.0),
    prior: Sequence[float] | np.ndarray | None = None,
) -> np.ndarray | None:
    """``(4,)`` quarter-turn probabilities: ``p ** weights[0] * q ** weights[1] * prior``, renormalised.

    ``p``, ``q``: two experts' ``(4,)`` probabilities (either may be ``None``; both: ``None``);
    ``weights``: how far each is trusted (1: as it says; more: sharper; 0: not at all);
    ``prior``: how often each turn happens (the experts are trained on balanced turns, so their
    answers are likelihoods up to a constant); ``None``: uniform."""
    if p is None and q is None:
        return None
    logits = np.zeros(4)
    for probs, w in zip((p, q), weights, strict=True):
        if probs is not None and w != 0:
            logits = logits + w * np.log(np.clip(probs, 1e-12, 1.0))
    if prior is not None:
        logits = logits + np.log(np.clip(np.asarray(prior, dtype=np.float64), 1e-12, None))
    out = np.exp(logits - logits.max())
    return out / out.sum()  # type: ignore[no-any-return]


def _map_segments(segments: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``(N, 4)`` segments' end points through the affine pixel map ``A`` ``(3, 3)``."""
    ends = segments.reshape(-1, 2) @ A[:2, :2].T + A[:2, 2]
    return ends.reshape(-1, 4).astype(segments.dtype)


@functools.lru_cache(maxsize=4)
def _default_estimator(method: str, model: str | None, device: str) -> Estimator:
    return Estimator(EstimatorConfig(method=method, model=model, device=device))  # type: ignore[arg-type]


def estimate(
    image: ImageLike,
    K: np.ndarray | torch.Tensor | None = None,
    focal_px: float | None = None,
    fov_deg: float | None = None,
    method: Method = "hybrid",
    model: str | None = None,
    device: str = "cpu",
    return_maps: bool = False,
) -> Estimate | list[Estimate]:
    """One call: the :class:`Estimate` of a photo (a list for a ``(B, 3, H, W)`` batch).

    ``uprightnet.estimate("photo.jpg").pitch_deg``. The estimator (and its network) is cached per
    ``(method, model, device)``; use :class:`Estimator` for control over every setting.
    """
    estimator = _default_estimator(method, model, device)
    if isinstance(image, torch.Tensor) and image.ndim == 4:
        return estimator.estimate_many(
            image, K=K, focal_px=focal_px, fov_deg=fov_deg, return_maps=return_maps
        )
    return estimator.estimate(image, K=K, focal_px=focal_px, fov_deg=fov_deg, return_maps=return_maps)
