"""A quarter-turn classifier of its own (``model.head=orientation``): is a photo sideways?

A photo taken sideways or upside down without an EXIF orientation tag has a roll near -90 k deg
(``k`` counter-clockwise quarter-turns, ``numpy.rot90``'s sense) that the up-vector networks,
trained on rolls within +-25 deg, do not see. This network tells ``k`` from the photo's centre
square: an encoder (EfficientNet-Lite0 from ImageNet, or a ResNet) whose deepest features are
averaged over a 2x2 grid (the layout of sky, ceiling and floor matters, not only what is there)
and one linear layer (dropout before it in training). It is trained on turned square crops
alone (``loss.turns``, :func:`uprightnet.training.turns.turned_squares`, mirrored and jittered),
on the same data as the up-vector networks.

:func:`turn_probabilities` asks any classifier with ``turn_logits`` (this one, or UprightNet's
own head) about all four turns of a square at once and combines the answers, so that the four
turned copies of one photo get the same answer, turned.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from uprightnet.geometry.looks import combine_turns, turned_looks, turns_from_logits
from uprightnet.models.uprightnet import (
    ENCODER_CHANNELS,
    ORIENTATION_GRID,
    ModelConfig,
    centre_square,
    check_image,
    grid_pool,
    make_encoder,
)

__all__ = ["OrientationNet", "OrientationPrediction", "combine_turns", "turn_probabilities"]


@dataclass
class OrientationPrediction:
    """What the quarter-turn classifier predicts for a batch (it has no up vector)."""

    orientation: Tensor  # (B, 4) logits of 0, 1, 2, 3 counter-clockwise quarter-turns


class OrientationNet(nn.Module):
    """Image ``(B, 3, H, W)`` RGB in [0, 1] -> :class:`OrientationPrediction` of its centre square."""

    takes_intrinsics = False

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        if config.head != "orientation":
            raise ValueError("OrientationNet is model.head=orientation")
        self.config = config
        self.encoder, mean, std = make_encoder(config)
        deepest = ENCODER_CHANNELS[config.encoder][-1]
        self.dropout = nn.Dropout(0.2)  # in training: the classifier sees ~100 scenes
        self.orientation = nn.Linear(deepest * ORIENTATION_GRID**2, 4)
        self.mean: Tensor
        self.std: Tensor
        self.register_buffer("mean", torch.tensor(mean).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(std).view(1, 3, 1, 1), persistent=False)

    def turn_logits(self, image: Tensor) -> Tensor:
        """Square crops ``(B, 3, S, S)`` -> ``(B, 4)`` logits of the quarter-turn."""
        image = check_image(image, self.mean.dtype)
        features = grid_pool(self.encoder((image - self.mean) / self.std)[-1])
        return self.orientation(self.dropout(features)).float()

    def forward(self, image: Tensor) -> OrientationPrediction:
        return OrientationPrediction(self.turn_logits(centre_square(image)))


def turn_probabilities(model: nn.Module, square: Tensor, looks: int = 4) -> Tensor:
    """``(B, 3, S, S)`` squares -> ``(B, 4)`` probabilities of 0-3 quarter-turns, from the
    classifier's answers for ``looks`` turns of each square (4: all four; 2: 0 and 2; 1: the
    square as it is, the classifier's own answer), combined as
    :mod:`uprightnet.geometry.looks` says (a geometric mean of the looks' answers, turned)."""
    turned = turned_looks(square, looks)
    logits: Tensor = model.turn_logits(turned)  # type: ignore[operator]
    return turns_from_logits(logits, looks)
