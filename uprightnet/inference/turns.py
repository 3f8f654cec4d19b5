"""The quarter-turn decision's arithmetic: the squares of a photo the classifier looks at
(:func:`square_views`) and the product of the experts' answers with a prior over the turns
(:func:`combine_turn_probabilities`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["TURN_WORDS", "combine_turn_probabilities", "square_views"]

TURN_WORDS = ("upright", "turned 90 deg counter-clockwise", "upside down", "turned 90 deg clockwise")
"""What 0-3 counter-clockwise quarter-turns from upright look like, in words."""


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
