"""Quarter-turned squares for the orientation head: the self-supervised half of ``loss.turns``.

A square crop (side ``min(H, W)``, at a random offset) has no landscape-or-portrait shape to give
the answer away; it is turned by ``k`` counter-clockwise quarter-turns (``numpy.rot90``'s sense),
``k`` drawn uniformly from 0-3, and the head learns to tell ``k``. With ``augment`` (the
quarter-turn classifier's training) each crop is also mirrored left-right at random (a mirrored
upright photo is still upright) and its brightness and contrast jittered, since the classifier
sees far fewer scenes than crops of them.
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
) -> tuple[Tensor, Tensor]:
    """``(B, 3, H, W)`` RGB in [0, 1] -> ``(B, 3, S, S)`` turned square crops and their ``(B,)``
    turns (int64).

    ``turns``: the turns to apply (default random); offsets are random unless the crop is centred
    (``generator`` given or not, ``turns`` given: the crops are centred, for validation).
    ``augment``: random mirroring and brightness / contrast jitter (x0.7-1.3 each) before turning.
    """
    b, _, h, w = images.shape
    s = min(h, w)
    random_turns = turns is None
    if turns is None:
        turns = torch.randint(0, 4, (b,), generator=generator)
    out = []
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
        out.append(torch.rot90(crop, int(turns[i]), dims=(1, 2)))
    return torch.stack(out), turns.to(torch.int64)
