"""Training configuration: the single source of defaults (YAML presets in ``configs/`` override)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from uprightnet.config import check_device
from uprightnet.models.uprightnet import ModelConfig


@dataclass(frozen=True)
class DataConfig:
    train: str = "synthetic"
    """``synthetic`` (rooms rendered on the fly), or a folder in the manifest format with normals
    (``uprightnet synth`` output), or ``interiornet:ROOT`` / ``scannet:ROOT``, or ``panos:ROOT``
    (random crops of real upright panoramas, e.g. ``shared/realdata/panos_train``: up vector only),
    or ``photos:ROOT`` (crops of real photos stored upright, ``shared/realdata/upright_photos``: for
    the quarter-turn classifier only, :mod:`uprightnet.data.photos`), or several joined by ``+``."""
    val: str | None = None
    """Same forms as ``train`` (``panos-val:ROOT``: crops of the held-out panorama groups;
    ``photos-val:ROOT``: the held-out upright photos);
    ``None`` skips validation."""
    synthetic_seed: int = 1
    synthetic_length: int = 20000
    width: int = 256
    height: int = 192
    fov_crop: tuple[float, float] | None = (35.0, 45.0)
    """The paper's augmentation: random crops of this vertical FoV range (degrees), or none."""
    fov_crop_centered: bool = True
    """Centre the crops on the principal point (the network does not see ``K``: an off-centre
    crop would read as another pitch, see ``transforms.fov_crop_box``); false: the paper's random
    placement."""
    mirror: float = 0.0
    """The probability that a training sample is mirrored left to right (its normals, ``K`` and up
    vector with it): twice the scenes from the same panoramas and rooms. Validation never is."""
    photometric: float = 0.0
    """The probability that a training sample's colours, tone, sharpness, noise and JPEG
    compression are jittered (:func:`uprightnet.data.photometric.photometric_jitter`; no pixel
    moves, the truth stays exact). Validation never is."""
    turn_mix: float = 0.0
    """``loss.turns``: the probability that a training square is two upright scenes side by side
    before it is turned (:func:`uprightnet.training.turns.turned_squares`' ``mix``)."""
    workers: int = 2
    val_limit: int = 200
    """Validate on at most this many samples."""
    pano_length: int = 2400
    """``panos:`` sources: crops per epoch."""
    photo_length: int | None = None
    """``photos:`` sources: crops per epoch (default one per photo)."""
    pano_val_fraction: float = 0.15
    """``panos:`` sources: share of the panoramas held out (whole groups) for ``panos-val:``."""

    def __post_init__(self) -> None:
        _at_least(self, ("width", "height"), 32)
        _at_least(self, ("synthetic_length", "val_limit"), 1)
        _at_least(self, ("workers",), 0)
        for name in ("mirror", "turn_mix", "photometric"):
            value = getattr(self, name)
            if not 0 <= value <= 1:
                raise ValueError(f"data.{name} must be a probability in [0, 1], got {value!r}")
        if self.fov_crop is not None:
            lo, hi = self.fov_crop
            if not (0 < lo <= hi < 180):
                raise ValueError(f"data.fov_crop must satisfy 0 < low <= high < 180, got {self.fov_crop}")


@dataclass(frozen=True)
class OptimConfig:
    optimizer: Literal["adam", "sgd"] = "adam"
    """The paper uses Adam; plain SGD (momentum 0.9) is there for comparisons."""
    lr: float = 4e-4
    batch_size: int = 8
    """The global batch (split across processes under torchrun)."""
    epochs: int = 20
    lr_half_every: int = 5
    """Halve the learning rate every this many epochs (the paper: 5)."""
    weight_decay: float = 0.0
    max_steps: int | None = None
    """Stop after this many steps (overrides ``epochs`` when reached first)."""

    def __post_init__(self) -> None:
        _at_least(self, ("batch_size", "epochs", "lr_half_every"), 1)
        if self.max_steps is not None:
            _at_least(self, ("max_steps",), 1)
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"optim.lr must be a positive number, got {self.lr}")
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ValueError(f"optim.weight_decay must be >= 0, got {self.weight_decay}")


@dataclass(frozen=True)
class LossConfig:
    pose: float = 1.0
    """Weight of the orientation loss (0: the "without the orientation loss" ablation)."""
    frame: float = 1.0
    """Weight of the surface-frame loss (alpha_F)."""
    gradient: float = 0.25
    """Weight of the multi-scale gradient loss (alpha_grad)."""
    scales: int = 4
    camera_frame: float = 1.0
    """Weight of the camera-frame terms inside the frame and gradient losses (0: ablation)."""
    layout: float = 1.0
    """Weight of the layout terms inside the frame and gradient losses (0: ablation)."""
    turns: float = 0.0
    """Weight of the orientation head's cross-entropy on square crops of half of each batch (all of
    it for ``model.head=orientation``), turned by random quarter-turns
    (:mod:`uprightnet.training.turns`); needs ``model.orientation_head`` or that head."""

    def __post_init__(self) -> None:
        for name in ("pose", "frame", "gradient", "camera_frame", "layout", "turns"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"loss.{name} must be >= 0, got {value}")
        _at_least(self, ("scales",), 1)


@dataclass(frozen=True)
class TrainConfig:
    model: ModelConfig = field(default_factory=ModelConfig)
    data: DataConfig = field(default_factory=DataConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    out: str = "runs/default"
    """Run folder: checkpoints, logs, the resolved config."""
    seed: int = 0
    device: str = "auto"
    """``auto`` (CUDA when there is one), ``cpu``, ``cuda``, ``cuda:1`` ..."""
    precision: Literal["auto", "fp32", "bf16", "fp16"] = "auto"
    """``auto``: bf16 autocast on a CPU that runs it natively (AMX or AVX-512 BF16) and on GPUs
    that have it (fp16 on older GPUs), fp32 on every other CPU (:mod:`uprightnet.precision`)."""
    checkpoint_every: int = 200
    """Write ``last.pt`` every this many steps (and at every epoch's end)."""
    log_every: int = 10
    progress: bool = True
    init: str | None = None
    """Start from this checkpoint's weights (a file or a registry name) when the run folder has no
    ``last.pt``; parts it lacks (a new head) keep their fresh initialisation."""

    def __post_init__(self) -> None:
        _at_least(self, ("checkpoint_every", "log_every"), 1)
        check_device(self.device, allow_auto=True)
        classifier = self.model.classifier
        if self.loss.turns > 0 and not (self.model.orientation_head or classifier):
            raise ValueError("loss.turns needs an orientation head: set model.orientation_head=true")
        if classifier and self.loss.turns <= 0:
            raise ValueError("model.head=orientation learns from loss.turns alone: set loss.turns > 0")


def _at_least(config: object, names: tuple[str, ...], low: int) -> None:
    section = {"DataConfig": "data", "OptimConfig": "optim", "LossConfig": "loss"}.get(type(config).__name__)
    for name in names:
        value = getattr(config, name)
        if value < low:
            key = f"{section}.{name}" if section else name
            raise ValueError(f"{key} must be at least {low}, got {value}")
