"""The quarter-turn decision's arithmetic: the squares of a photo the classifier looks at
(:func:`square_views`), the product of the experts' answers with a prior over the turns
(:func:`combine_turn_probabilities`) and the decisions made from them (:func:`glance_decision`,
:func:`turn_decision`, and :func:`line_supported_turn` with the photo's segments,
:func:`axis_line_strength`), apart from any network, so that a benchmark can replay it on saved
answers."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from uprightnet.inference.config import EstimatorConfig

__all__ = [
    "TURN_WORDS",
    "axis_line_strength",
    "combine_turn_probabilities",
    "glance_decision",
    "line_supported_turn",
    "square_views",
    "turn_decision",
]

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


def glance_decision(
    glance: np.ndarray, head: np.ndarray | None, config: EstimatorConfig
) -> np.ndarray | None:
    """The ``(4,)`` probabilities of an upright decision settled at a glance, or ``None`` (the
    four looks are to be asked, :func:`turn_decision`).

    ``glance``: the classifier's ``(4,)`` answer for the photo's centre square as it is (one look,
    a quarter of the four looks' cost); ``head``: as for :func:`turn_decision`. Weighted and times
    the prior as there, an upright probability of at least ``config.turn_glance`` settles it: the
    photo is upright. A glance can only keep a photo upright, never turn one."""
    if config.turn_glance is None:
        return None
    weights = (config.classifier_turn_weight, config.head_turn_weight)
    probs = combine_turn_probabilities(glance, head, weights, config.turn_prior)
    return probs if probs is not None and probs[0] >= config.turn_glance else None


def turn_decision(
    classifier: np.ndarray | None,
    head: np.ndarray | None,
    config: EstimatorConfig,
    views: Callable[[], np.ndarray] | None = None,
) -> tuple[int, np.ndarray | None]:
    """The quarter-turns to undo (0: none) and the decision's ``(4,)`` probabilities (``None``:
    nothing to decide with).

    ``classifier``: the quarter-turn classifier's ``(4,)`` answer for the photo's centre square
    (``None``: no classifier, the network's ``head`` decides alone); ``head``: the network's own
    orientation head's ``(4,)`` answer, or ``None``; ``views``: where the centre leaves an upright
    photo below ``config.turn_recheck``, the classifier's answer over all its views (called only
    then). The answers are weighted and multiplied by ``config.turn_prior``
    (:func:`combine_turn_probabilities`); a turn is undone where it gets ``config.turn_threshold``.
    """
    if classifier is not None:
        weights = (config.classifier_turn_weight, config.head_turn_weight)
        probs = combine_turn_probabilities(classifier, head, weights, config.turn_prior)
        if views is not None and probs is not None and probs[0] < config.turn_recheck:
            probs = combine_turn_probabilities(views(), head, weights, config.turn_prior)
    else:
        probs = combine_turn_probabilities(head, None, (1.0, 0.0), config.turn_prior)
    if probs is None:
        return 0, None
    best = int(np.argmax(probs))
    return (best if probs[best] >= config.turn_threshold else 0), probs


def axis_line_strength(segments: np.ndarray, width: int, height: int, within_deg: float = 10.0) -> np.ndarray:
    """``(2,)`` how much of a photo's ``(N, 4)`` segments ``(x1, y1, x2, y2)`` runs along its
    columns and along its rows: the summed lengths of the segments within ``within_deg`` of the
    image's vertical and of its horizontal, in photo diagonals. An upright man-made scene has a
    strong first one (its verticals stay near vertical at small pitch, its horizontals converge);
    a quarter-turn swaps the two, a half-turn keeps them."""
    if len(segments) == 0:
        return np.zeros(2)
    dx, dy = segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1]
    lengths = np.hypot(dx, dy)
    from_vertical = np.degrees(np.arctan2(np.abs(dx), np.abs(dy)))  # 0: along a column
    diagonal = float(np.hypot(width, height))
    vertical = lengths[from_vertical <= within_deg].sum() / diagonal
    horizontal = lengths[from_vertical >= 90 - within_deg].sum() / diagonal
    return np.array([vertical, horizontal])


def line_supported_turn(probs: np.ndarray, strength: np.ndarray, config: EstimatorConfig) -> int:
    """A quarter-turn (1 or 3) the decision left undone, made where the photo's lines support it:
    its probability in ``probs`` ``(4,)`` at least ``config.turn_line_support[1]`` and the photo's
    segments as stored (:func:`axis_line_strength`, ``strength`` ``(2,)``: along its columns, its
    rows) at least ``config.turn_line_support[0]`` diagonals along its rows and twice those along
    its columns, as a man-made scene stored sideways has; else 0. ``turn_line_support`` ``None``:
    always 0."""
    if config.turn_line_support is None:
        return 0
    least, needed = config.turn_line_support
    columns, rows = (float(x) for x in strength)
    if rows < least or rows < 2 * columns:
        return 0
    best = 1 if probs[1] >= probs[3] else 3
    return best if probs[best] >= needed else 0
