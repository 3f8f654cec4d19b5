"""Training configuration: the single source of defaults (YAML presets in ``configs/`` override)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from uprightnet.models.uprightnet import ModelConfig


@dataclass(frozen=True)
class DataConfig:
    train: str = "synthetic"
    """``synthetic`` (rooms rendered on the fly), or a folder in the manifest format with normals
    (``uprightnet synth`` output), or ``interiornet:ROOT`` / ``scannet:ROOT``."""
    val: str | None = None
    """Same forms as ``train``; ``None`` skips validation."""
    synthetic_seed: int = 1
    synthetic_length: int = 20000
    width: int = 256
    height: int = 192
    fov_crop: tuple[float, float] | None = (35.0, 45.0)
    """The paper's augmentation: random crops of this vertical FoV range (degrees), or none."""
    workers: int = 2
    val_limit: int = 200
    """Validate on at most this many samples."""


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


@dataclass(frozen=True)
class LossConfig:
    frame: float = 1.0
    """Weight of the surface-frame loss (alpha_F)."""
    gradient: float = 0.25
    """Weight of the multi-scale gradient loss (alpha_grad)."""
    scales: int = 4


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
    """``auto``: bf16 autocast (CPU with AMX, and GPUs that have it), fp32 elsewhere."""
    checkpoint_every: int = 200
    """Write ``last.pt`` every this many steps (and at every epoch's end)."""
    log_every: int = 10
    progress: bool = True
