"""Quarter-turned squares for the orientation head: the self-supervised half of ``loss.turns``.

A square crop (side ``min(H, W)``, at a random offset) has no landscape-or-portrait shape to give
the answer away; it is turned by ``k`` counter-clockwise quarter-turns (``numpy.rot90``'s sense),
``k`` drawn uniformly from 0-3, and the head learns to tell ``k``.
"""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["turned_squares"]


def turned_squares(
    images: Tensor, turns: Tensor | None = None, generator: torch.Generator | None = None
) -> tuple[Tensor, Tensor]:
    """``(B, 3, H, W)`` -> ``(B, 3, S, S)`` turned square crops and their ``(B,)`` turns (int64).

    ``turns``: the turns to apply (default random); offsets are random unless the crop is centred
    (``generator`` given or not, ``turns`` given: the crops are centred, for validation).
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
        out.append(torch.rot90(crop, int(turns[i]), dims=(1, 2)))
    return torch.stack(out), turns.to(torch.int64)
