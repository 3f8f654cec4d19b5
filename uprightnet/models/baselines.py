"""The paper's learned baselines (its Tables 1 and 2), on the same encoders as UprightNet.

The encoder's deepest feature map is averaged to one vector (and, with ``ModelConfig.spatial_head``,
also reduced and resampled onto a grid of :data:`SPATIAL_GRID` cells, so that the heads know where
things are in the image), then linear heads predict:

- ``regression``: pitch and roll (radians), trained with an L1 loss; with ``ModelConfig.uncertainty``
  also the log of the Laplace scale of their errors, trained by the Laplace likelihood of the
  network's own errors (the errors detached, so that it leaves the angles' L1 training as it is);
- ``deephorizon`` (Workman et al., BMVC 2016): the horizon's slope and offset, each classified into
  :data:`BINS` bins (cross-entropy);
- ``holdgeoffroy`` (Hold-Geoffroy et al., CVPR 2018): slope, offset and the vertical field of view,
  each into bins (cross-entropy, their loss).

A classified parameter is the softmax-weighted mean of its bin centres. The horizon baselines give
an up vector through the intrinsics (:func:`uprightnet.geometry.up_from_horizon`): ``K`` when the
caller knows it, else Hold-Geoffroy's own field of view, else a 60 deg field of view across the
input's long side (the estimator's default).
Parameters are those of the network's input (its pixels and ``K``); the slope and offset are
defined in :func:`uprightnet.geometry.horizon_parameters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from uprightnet.geometry import (
    DEFAULT_FOV_DEG,
    centred_intrinsics,
    focal_for_fov,
    fov_for_focal,
    horizon_parameters,
    pitch_roll_from_up,
    up_from_horizon,
    up_from_pitch_roll,
)
from uprightnet.models.uprightnet import ENCODER_CHANNELS, ModelConfig, check_image, make_encoder

__all__ = ["BINS", "RANGES", "SPATIAL_GRID", "BaselineNet", "BaselinePrediction", "baseline_losses"]

BINS = 100
"""Bins per classified parameter."""
RANGES = {
    "slope": (-math.radians(45.0), math.radians(45.0)),
    "offset": (-2.0, 2.0),  # image heights below the centre (pitch +-60 deg at a 50 deg vertical FoV)
    "vfov": (math.radians(15.0), math.radians(110.0)),
}
"""The interval each classified parameter's bins cover (values outside go to the end bins)."""
SPATIAL_GRID = (6, 8)
"""Rows and columns of the grid the spatial head sees: the stride-32 map of a 256 x 192 input
itself; another input's map is resampled onto it (bilinearly, which ONNX exports for any size)."""
SPATIAL_DROPOUT = 0.3
"""Dropout on the spatial head's grid features while training."""


def bin_centres(name: str, device: torch.device | None = None) -> Tensor:
    lo, hi = RANGES[name]
    return lo + (torch.arange(BINS, dtype=torch.float32, device=device) + 0.5) * (hi - lo) / BINS


def bin_index(name: str, value: Tensor) -> Tensor:
    lo, hi = RANGES[name]
    return ((value - lo) / (hi - lo) * BINS).floor().clamp(0, BINS - 1).long()


@dataclass
class BaselinePrediction:
    """What a baseline predicts for a batch of network inputs."""

    up: Tensor  # (B, 3) unit up vectors, camera frame
    outputs: dict[str, Tensor] = field(default_factory=dict)
    """``angles`` ``(B, 2)`` (pitch, roll) for regression; ``slope``, ``offset`` (and ``vfov``)
    logits ``(B, BINS)`` for the horizon baselines."""
    orientation: Tensor | None = None  # no quarter-turn head
    sigma: Tensor | None = None
    """``(B, 2)`` standard deviations of the pitch and roll (radians, ``sqrt(2) b`` of the Laplace
    scale ``b``), for a regression network with ``ModelConfig.uncertainty``; else ``None``."""


LOG_SCALE_RANGE = (math.log(math.radians(0.05)), math.log(math.radians(60.0)))
"""The Laplace scale's logarithm is clamped to this (radians) wherever it is used."""
LOG_SCALE_START = math.log(math.radians(2.0))
"""A new uncertainty head starts at this scale for every photo (its weights at zero)."""


class BaselineNet(nn.Module):
    """Image ``(B, 3, H, W)`` RGB in [0, 1] (and optional ``K`` ``(B, 3, 3)`` of it) ->
    :class:`BaselinePrediction`."""

    @property
    def takes_intrinsics(self) -> bool:
        """The horizon heads read their answer through ``K``; the regression's pitch and roll do not
        (so an unknown focal length is then estimated with its answer as the line fit's prior)."""
        return self.config.head != "regression"

    @property
    def predicts_fov(self) -> bool:
        """Hold-Geoffroy's model finds its own field of view: an unknown ``K`` may stay unknown."""
        return self.config.head == "holdgeoffroy"

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        if config.head == "uprightnet":
            raise ValueError("BaselineNet is for the baseline heads; use UprightNet")
        self.config = config
        self.encoder, mean, std = make_encoder(config)
        channels = ENCODER_CHANNELS[config.encoder][-1]
        names = {"regression": {"angles": 2}, "deephorizon": {"slope": BINS, "offset": BINS}}.get(
            config.head, {"slope": BINS, "offset": BINS, "vfov": BINS}
        )
        if config.uncertainty:
            names = {**names, "log_scale": 2}
        self.heads = nn.ModuleDict({k: nn.Linear(channels, n) for k, n in names.items()})
        if config.uncertainty:  # the same scale for every photo until it is trained
            scale_head = self.heads["log_scale"]
            assert isinstance(scale_head, nn.Linear)
            nn.init.zeros_(scale_head.weight)
            nn.init.constant_(scale_head.bias, LOG_SCALE_START)
        self.spatial: nn.ModuleDict | None = None
        if config.spatial_head:
            cells = config.spatial_head * SPATIAL_GRID[0] * SPATIAL_GRID[1]
            self.reduce = nn.Sequential(
                nn.Conv2d(channels, config.spatial_head, 1), nn.ReLU(), nn.Dropout(SPATIAL_DROPOUT)
            )
            layers = {k: nn.Linear(cells, n) for k, n in names.items()}
            for layer in layers.values():  # starts as the pooled heads alone
                nn.init.zeros_(layer.weight)
                nn.init.zeros_(layer.bias)
            self.spatial = nn.ModuleDict(layers)
        self.mean: Tensor
        self.std: Tensor
        self.register_buffer("mean", torch.tensor(mean).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(std).view(1, 3, 1, 1), persistent=False)

    def forward(self, image: Tensor, K: Tensor | None = None) -> BaselinePrediction:
        image = check_image(image, self.mean.dtype)
        h, w = image.shape[-2:]
        return self.from_features(self.features(image), (w, h), K)

    def features(self, image: Tensor) -> Tensor:
        """The encoder's deepest map ``(B, C, H/32, W/32)`` (float32) of a checked ``image``."""
        return self.encoder((image - self.mean) / self.std)[-1].float()  # type: ignore[no-any-return]

    def from_features(
        self, deepest: Tensor, size: tuple[int, int], K: Tensor | None = None
    ) -> BaselinePrediction:
        """The heads on the deepest map (:meth:`features`) of an input of ``size = (W, H)``."""
        w, h = size
        deepest = deepest.float()
        feat = deepest.mean((2, 3))
        out = {k: head(feat).float() for k, head in self.heads.items()}
        if self.spatial is not None:
            grid = F.interpolate(self.reduce(deepest), SPATIAL_GRID, mode="bilinear", align_corners=False)
            grid = grid.flatten(1)
            out = {k: v + self.spatial[k](grid).float() for k, v in out.items()}
        with torch.autocast(deepest.device.type, enabled=False):
            if "angles" in out:
                up = up_from_pitch_roll(out["angles"][:, 0], out["angles"][:, 1])
                sigma = None
                if "log_scale" in out:
                    sigma = math.sqrt(2.0) * out["log_scale"].clamp(*LOG_SCALE_RANGE).exp()
                return BaselinePrediction(up, out, sigma=sigma)
            value = {k: torch.softmax(v, 1) @ bin_centres(k, v.device) for k, v in out.items()}
            if K is None:
                vfov = value.get("vfov")
                if vfov is None:  # the default field of view across the long side
                    f = focal_for_fov(math.radians(DEFAULT_FOV_DEG), max(w, h)).to(value["slope"])
                    K = centred_intrinsics(f.expand_as(value["slope"]), w, h)
                else:
                    K = centred_intrinsics(focal_for_fov(vfov, h), w, h)
            up = up_from_horizon(K.to(value["slope"]).float(), value["slope"], value["offset"], w, h)
        return BaselinePrediction(up, out)


def baseline_losses(
    pred: BaselinePrediction, up: Tensor, K: Tensor, size: tuple[int, int]
) -> dict[str, Tensor]:
    """The baseline's own loss against the true ``up`` ``(B, 3)`` and ``K`` ``(B, 3, 3)`` of
    inputs of ``size = (width, height)``: ``{"loss", ...}``."""
    w, h = size
    out = pred.outputs
    if "angles" in out:
        pitch, roll = pitch_roll_from_up(up.float())
        error = out["angles"] - torch.stack((pitch, roll), 1)
        l1 = error.abs().mean()
        if "log_scale" not in out:
            return {"loss": l1, "l1": l1}
        log_b = out["log_scale"].clamp(*LOG_SCALE_RANGE)
        nll = (error.detach().abs() / log_b.exp() + log_b).mean()  # Laplace, up to a constant
        return {"loss": l1 + nll, "l1": l1, "nll": nll}
    slope, offset = horizon_parameters(K.float(), up.float(), w, h)
    targets = {"slope": slope, "offset": offset, "vfov": fov_for_focal(K[:, 1, 1].float(), h)}
    terms = {k: F.cross_entropy(v, bin_index(k, targets[k])) for k, v in out.items()}
    return {"loss": sum(terms.values(), torch.zeros((), device=up.device)), **terms}
