"""Quarter-turned squares for the orientation head: the self-supervised half of ``loss.turns``.

A square crop (side ``min(H, W)``, at a random offset) has no landscape-or-portrait shape to give
the answer away; it is turned by ``k`` counter-clockwise quarter-turns (``numpy.rot90``'s sense),
``k`` drawn uniformly from 0-3, and the head learns to tell ``k``. With ``augment`` (the
quarter-turn classifier's training) each crop is also mirrored left-right at random (a mirrored
upright photo is still upright) and its brightness and contrast jittered, since the classifier
sees far fewer scenes than crops of them. With ``mix`` a crop is, that often, two upright scenes
side by side before it is turned (its columns left of a random cut from another crop of the
batch): the gravity cue holds on both sides, and no one scene fills the square.
"""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["turned_squares"]


def turned_squares(
    images: Tensor,
    turns: Tensor | None = None,
    generator: torch.Generator | None = None,
    augment: bool = False,
    mix: float = 0.0,
) -> tuple[Tensor, Tensor]:
    """``(B, 3, H, W)`` RGB in [0, 1] -> ``(B, 3, S, S)`` turned square crops and their ``(B,)``
    turns (int64).

    ``turns``: the turns to apply (default random); offsets are random unless the crop is centred
    (``generator`` given or not, ``turns`` given: the crops are centred, for validation).
    ``augment``: random mirroring and brightness / contrast jitter (x0.7-1.3 each) before turning.
    ``mix``: the probability that a crop's columns left of a cut (30-70% of the way across) are
    another crop's of the batch (augmented alike; before turning, so both halves stand upright).
    """
    b, _, h, w = images.shape
    s = min(h, w)
    random_turns = turns is None
    if turns is None:
        turns = torch.randint(0, 4, (b,), generator=generator)
    crops = []
    for i in range(b):
        if random_turns:
            top = int(torch.randint(0, h - s + 1, (1,), generator=generator))
            left = int(torch.randint(0, w - s + 1, (1,), generator=generator))
        else:
            top, left = (h - s) // 2, (w - s) // 2
        crop = images[i, :, top : top + s, left : left + s]
        if augment:
            if float(torch.rand((), generator=generator)) < 0.5:
                crop = crop.flip(2)
            gain, contrast = (0.7 + 0.6 * torch.rand(2, generator=generator)).tolist()
            mean = crop.mean()
            crop = ((crop - mean) * contrast + mean * gain).clamp(0, 1)
        crops.append(crop)
    out = []
    for i, crop in enumerate(crops):
        if mix > 0 and b > 1 and float(torch.rand((), generator=generator)) < mix:
            other = (i + 1 + int(torch.randint(0, b - 1, (1,), generator=generator))) % b
            cut = int(s * (0.3 + 0.4 * float(torch.rand((), generator=generator))))
            crop = torch.cat((crops[other][:, :, :cut], crop[:, :, cut:]), 2)
        out.append(torch.rot90(crop, int(turns[i]), dims=(1, 2)))
    return torch.stack(out), turns.to(torch.int64)
