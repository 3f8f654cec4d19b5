"""How estimates are made: :class:`EstimatorConfig`, the single source of the defaults of the API
and the CLI."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, get_args

from uprightnet.data.images import DEFAULT_MAX_PIXELS
from uprightnet.geometry import DEFAULT_FOV_DEG
from uprightnet.lines.fit import LineConfig
from uprightnet.lines.focal import FocalSearch
from uprightnet.methods import METHODS, MIRRORS, Method, Mirror
from uprightnet.precision import PRECISIONS, Precision
from uprightnet.registry import DEFAULT_MAPS_MODEL, DEFAULT_ORIENTATION_MODEL

__all__ = ["RUNTIMES", "EstimatorConfig", "Runtime"]

Runtime = Literal["auto", "torch", "onnx"]
RUNTIMES: tuple[str, ...] = get_args(Runtime)
FocalPitch = Literal["off", "sigma", "fuse"]
FOCAL_PITCHES: tuple[str, ...] = get_args(FocalPitch)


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
    precision: Precision = "auto"
    """The networks' precision: ``auto`` (bfloat16 autocast on a CPU with AMX; float32 on every
    other CPU: one without native bfloat16 would emulate it ten times slower, and on AVX-512 BF16
    without AMX the float32 graphs are twice as fast; float32 on CUDA), ``fp32`` or ``bf16``
    (:mod:`uprightnet.precision`). The solver always runs in float32 or better."""
    runtime: Runtime = "auto"
    """What runs the networks: ``onnx`` (ONNX Runtime, the same numbers in float32: the default
    networks as whole graphs, so that torch is never imported, :mod:`uprightnet.inference.graphs`;
    any other network's encoder, :mod:`uprightnet.inference.runtime`), ``torch``, or ``auto``
    (ONNX Runtime where it is installed and the networks run in float32 on the CPU, else torch)."""
    threads: int = 1
    """Intra-op threads of torch (while an estimate runs; set back afterwards) and of each ONNX
    Runtime session: one, so that a machine busy with other work does not stall the networks (two
    threads on a loaded 2-core host took 20 times as long, and one thread is as fast on an idle
    one: the line segments are found in a second thread meanwhile); several photos use one
    worker process a core instead (:meth:`Estimator.estimate_iter`)."""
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
    """Standard deviation given to the network's up vector as the hybrid's prior (where
    ``network_prior_scale`` does not set it from the network's own)."""
    network_prior_scale: float | None = None
    """Where the network says how sure it is (:attr:`Estimate.network_sigma`): the prior's standard
    deviation is this many times the RMS of the network's pitch and roll sigmas, within
    ``network_prior_range_deg``, photo by photo; ``None``: ``prior_sigma_deg`` for every photo
    (where ``network_prior_scale_estimated`` does not say otherwise)."""
    network_prior_scale_estimated: float | None = 2.0
    """``network_prior_scale`` where ``K`` is unknown (no ``K``, focal length, field of view or EXIF
    focal length: the focal length is estimated from the lines), for the focal search and the
    fit: there the network's pitch is what weighs a wrong focal length, which moves the lines'
    pitch and not their roll.
    2: without ``K`` the held-out panorama crops' mean 2.63 -> 2.16 deg, `pano_crops_dev`'s 2.36
    -> 2.04 (docs/experiments/2026-12-24-the-networks-sigma-without-k.md); with ``K`` the same
    width cost `pano_crops_dev`'s median 0.05 deg, so there it stays ``network_prior_scale``'s.
    ``None``: ``network_prior_scale`` everywhere."""
    network_prior_range_deg: tuple[float, float] = (2.0, 20.0)
    """The range of the prior's standard deviation set from the network's (degrees)."""
    network_range_scale: float | None = None
    """Where the network says how sure it is: the line fit's reach around its answer (the RANSAC
    hypotheses' ``max_from_prior_deg`` and the wide gate ``gate_deg``) is this many times the RMS of
    the network's pitch and roll sigmas, within ``network_range_deg``, photo by photo; ``None``:
    the line fit's own (15 deg)."""
    network_range_deg: tuple[float, float] = (8.0, 30.0)
    """The range of that reach (degrees)."""
    focal_pitch: FocalPitch = "sigma"
    """Where the focal length is not given (estimated from the lines, or the default assumed), how
    its uncertainty (``Estimate.focal_sigma_log``) enters a line-based answer's pitch, which moves with it
    (:func:`~uprightnet.geometry.pitch_focal_sensitivity`; the roll does not): ``off``, not at
    all; ``sigma``, added in quadrature to the pitch's standard deviation; ``fuse``, that and the
    pitch then combined with the network's by their standard deviations (the network's own,
    ``Estimate.network_sigma``), the roll the lines'. ``sigma`` (the default): without ``K``, the
    held-out panorama crops' pitch errors within two sigmas 0.73 -> 0.90, `pano_crops_dev`'s 0.85
    -> 0.94; ``fuse`` lowers the mean and raises the median (same page as
    ``network_prior_scale_estimated``)."""
    sure_network_deg: float | None = None
    """``hybrid``: where the answer is weak and the network is surer than it (the RMS of the
    network's pitch and roll sigmas, ``Estimate.network_sigma``, below this many degrees and below
    the RMS of the answer's own), the estimate is the network's answer, still weak, its sigmas the
    network's grown to cover the lines' answer. ``None``: the hybrid's answer always
    (docs/experiments/2026-12-24-a-sure-network-over-a-weak-answer.md)."""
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
    lines_max_pixels: int | None = 1280 * 960
    """A photo of more pixels is shrunk to this many before LSD, its segments put back into its
    own pixels and their end-point noise (:attr:`LineConfig.sigma_px`) scaled alike: a
    12-megapixel phone photo's lines stage takes about 0.1 s instead of 1.3 s. Four times
    the pixels of the 640x480 photos every figure was measured on, which stay at full resolution.
    ``None``: always full resolution."""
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
    trust_exif_orientation: bool = True
    """A photo file whose EXIF orientation tag says it was stored turned or mirrored (2-8) was
    turned upright by that tag, which the camera set from its own sensor: turns are not looked
    for (``Estimate.exif_orientation``). With the tag 1 or none they are."""
    orientation_model: str | None = DEFAULT_ORIENTATION_MODEL
    """The quarter-turn classifier (registry name or checkpoint of a ``model.head=orientation``
    network), asked about the centre square as it is (``turn_glance``), then where that leaves
    doubt about all four turns of squares of the photo (``orientation_views``);
    ``None``: the network's own orientation head, when it has one."""
    orientation_side: int = 224
    """The side, in pixels, each square is resized to for the classifier: 224, the side
    ``orientation-lite1`` learnt on (docs/experiments/2026-12-24-a-deeper-classifier.md)."""
    orientation_views: int = 3
    """How many squares along the photo's long side the classifier looks at (1: the centre one)."""
    orientation_mirror: bool = False
    """The four looks at each square also at it mirrored left to right (its 90 and 270 deg
    answers swapped back: the mirror image of a photo turned by ``k`` quarter-turns is turned by
    ``-k``), all eight in one geometric mean; twice the four looks' cost, the glance's one look
    unchanged (docs/experiments/2026-12-24-mirrored-looks.md)."""
    turn_recheck: float = 0.8
    """Where the glance leaves doubt the classifier looks at the centre square's four turns, and
    at all ``orientation_views`` only when that decision gives an upright photo less than this
    probability. 0.8, the lowest tried (0.99 before), asks the other squares of 0-13% of the upright
    photos of the held-out and dev sets instead of 0-24%, with the same turns found and none made
    wrongly (docs/experiments/2026-12-24-fewer-rechecks.md)."""
    turn_glance: float | None = 0.98
    """The classifier first looks once at the centre square as it is (a quarter of its four
    looks' cost); where that answer, weighted and times ``turn_prior`` as in the decision, gives
    upright at least this probability, the photo is upright without the four looks
    (:func:`~uprightnet.inference.turns.glance_decision`): a glance never turns a photo, it can
    only miss a turned one. 0.98, the lowest bar within the glance rule's drops for
    ``orientation-lite1`` (``python -m benchmarks.turn_glance``), settles 66-98% of the upright
    photos of the held-out and dev sets and misses 2 of the 834 turned held-out photos that the
    four looks find (0.7 for the classifier before it, at which this one misses 10;
    docs/experiments/2026-12-24-a-glance-first.md, 2026-12-24-a-lower-glance-bar.md,
    2026-12-24-a-deeper-classifier.md). Above ``turn_doubt``, so a photo settled at a glance is
    never in doubt. ``None``: always the four looks."""
    turn_glance_side: int | None = None
    """The side, in pixels, of the glance's square (``None``: ``orientation_side``, as the four looks')."""
    turn_threshold: float = 0.95
    """The probability of one non-zero quarter-turn needed to turn the photo (with
    ``classifier_turn_weight``: the setting among weights 1-4 and thresholds 0.9-0.995 that finds
    the most turned photos of the held-out upright photos, ``upright_photos:val``, where no
    upright photo of it, of the held-out panorama crops or of a dev set is turned;
    docs/experiments/2026-12-24-a-deeper-classifier.md)."""
    turn_sure: float = 0.98
    """A turn found with a probability below this is marked ``Estimate.orientation_doubt``: 0.98,
    above ``turn_threshold``, so that the turns the grid's lowest threshold makes (where one of the
    held-out photos too ambiguous to count was turned) are made but flagged (results.md, "Photos
    stored sideways")."""
    turn_doubt: float = 0.5
    """An estimate whose orientation as reported (upright, or the turn found) has a probability
    below this is marked ``Estimate.orientation_doubt``: the photo may be turned by a quarter-turn
    or two that was not sure enough to act on (its answer then 90 or 180 degrees off)."""
    turn_line_support: tuple[float, float] | None = None
    """``(strength, probability)``: where the decision leaves a photo as stored, a quarter-turn is
    made anyway at this probability if the photo's segments run at least ``strength`` diagonals
    along its rows and twice as much as along its columns (the verticals of a man-made scene
    stored sideways; :func:`~uprightnet.inference.turns.line_supported_turn`), marked in doubt
    (below ``turn_sure``). ``None`` (the default): the classifier alone. ``(0.6, 0.7)`` finds
    0.01-0.03 more turned photos with no false turn, but turns about as many more the wrong way
    (90 for 270) on the held-out crops: not kept
    (docs/experiments/2026-12-24-lines-that-say-a-quarter-turn.md)."""
    turn_prior: tuple[float, float, float, float] = (0.85, 0.07, 0.01, 0.07)
    """How often a photo without EXIF orientation comes turned by 0, 1, 2, 3 quarter-turns: the
    quarter-turn answers are multiplied by it (their classifiers learnt from balanced turns), so an
    upside-down answer needs far stronger evidence than a sideways one."""
    classifier_turn_weight: float = 2.0
    """The weight of the classifier's answer in the turn decision (see ``head_turn_weight`` and
    ``turn_threshold``)."""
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
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if self.runtime not in RUNTIMES:
            raise ValueError(f"runtime must be one of {', '.join(RUNTIMES)}, got {self.runtime!r}")
        if self.threads < 1:
            raise ValueError(f"threads must be at least 1, got {self.threads!r}")
        if self.mirror not in MIRRORS:
            raise ValueError(f"mirror must be one of {', '.join(MIRRORS)}, got {self.mirror!r}")
        if self.focal_pitch not in FOCAL_PITCHES:
            raise ValueError(
                f"focal_pitch must be one of {', '.join(FOCAL_PITCHES)}, got {self.focal_pitch!r}"
            )
        for name in ("prior_sigma_deg", "level_prior_sigma_deg", "default_fov_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        for name in (
            "network_prior_scale",
            "network_prior_scale_estimated",
            "network_range_scale",
            "sure_network_deg",
        ):
            scale = getattr(self, name)
            if scale is not None and not (math.isfinite(scale) and scale > 0):
                raise ValueError(f"{name} must be a positive number or None, got {scale!r}")
        for name in ("network_prior_range_deg", "network_range_deg"):
            bounds = getattr(self, name)
            lo, hi = (float(x) for x in bounds)
            if not (0 < lo <= hi and math.isfinite(hi)):
                raise ValueError(f"{name} must be (low, high) with 0 < low <= high, got {bounds!r}")
        if self.lines_max_pixels is not None and self.lines_max_pixels < 64 * 64:
            raise ValueError(f"lines_max_pixels must be at least 4096 or None, got {self.lines_max_pixels!r}")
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
        if self.turn_glance is not None and not 0 < self.turn_glance <= 1:
            raise ValueError(f"turn_glance must be in (0, 1] or None, got {self.turn_glance!r}")
        if self.turn_glance_side is not None and self.turn_glance_side < 32:
            raise ValueError(f"turn_glance_side must be at least 32 or None, got {self.turn_glance_side!r}")
        if self.turn_line_support is not None and not (
            self.turn_line_support[0] >= 0 and 0 < self.turn_line_support[1] <= 1
        ):
            raise ValueError(
                f"turn_line_support must be (>= 0, (0, 1]) or None, got {self.turn_line_support!r}"
            )
        if not 0 < self.turn_threshold <= 1:
            raise ValueError(f"turn_threshold must be in (0, 1], got {self.turn_threshold!r}")
        if not 0 <= self.turn_sure <= 1:
            raise ValueError(f"turn_sure must be in [0, 1], got {self.turn_sure!r}")
        if not 0 <= self.turn_doubt <= 1:
            raise ValueError(f"turn_doubt must be in [0, 1], got {self.turn_doubt!r}")
        if not 0 < self.default_fov_deg < 180:
            raise ValueError(f"default_fov_deg must be in (0, 180), got {self.default_fov_deg}")
        if self.network_aspect is not None and not (
            math.isfinite(self.network_aspect) and self.network_aspect > 0
        ):
            raise ValueError(f"network_aspect must be a positive number or None, got {self.network_aspect!r}")
