"""A quarter-turn classifier's looks at a square: its turned copies, and its answers on them combined.

Turning a square that is turned by ``t`` quarter-turns (counter-clockwise, ``numpy.rot90``'s sense)
by ``j`` more makes it turned by ``t + j``; so the classifier's log-probabilities on the copies
turned by each ``j`` of ``turns`` combine as ``log p(t) = mean_j log p_j(t + j mod 4)``
(normalised: a geometric mean of the answers, not their product, which would be as sure as
independent looks). With all four turns every turned copy of a square gets the same answer,
turned, and a classifier's preference for one turn whatever it sees cancels out.

Written once for torch tensors and numpy arrays (:mod:`uprightnet.geometry.arrays`): the torch
classifier (:func:`uprightnet.models.orientation.turn_probabilities`) and its ONNX Runtime graph
(:mod:`uprightnet.inference.graphs`) both use it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uprightnet.geometry.arrays import Array, namespace
from uprightnet.lazy import is_tensor

__all__ = ["combine_turns", "look_turns", "softmax", "turned_looks", "turns_from_logits"]


def look_turns(looks: int) -> tuple[int, ...]:
    """The extra quarter-turns of ``looks`` looks: 4 -> ``(0, 1, 2, 3)``, 2 -> ``(0, 2)``, 1 -> ``(0,)``."""
    if looks not in (1, 2, 4):
        raise ValueError(f"looks must be 1, 2 or 4, got {looks!r}")
    return tuple(range(0, 4, 4 // looks))


def turned_looks(square: Array, looks: int) -> Array:
    """``(B, C, S, S)`` squares -> ``(looks * B, C, S, S)``: the batch turned by each of
    :func:`look_turns` in turn (the first ``B`` as they are)."""
    xp = namespace(square)
    if xp.__name__ == "numpy":
        return xp.concatenate([xp.rot90(square, j, axes=(2, 3)) for j in look_turns(looks)])  # type: ignore[no-any-return]
    return xp.cat([xp.rot90(square, j, dims=(2, 3)) for j in look_turns(looks)])  # type: ignore[no-any-return]


def combine_turns(logp: Array, turns: tuple[int, ...] = (0, 1, 2, 3)) -> Array:
    """``(L, B, 4)`` log-probabilities of the quarter-turn for looks at each square turned
    ``j = turns[l]`` more -> ``(B, 4)`` their combination, ``mean_j logp_j(t + j mod 4)`` for each
    turn ``t`` (not normalised; see the module)."""
    xp = namespace(logp)
    t = xp.arange(4)
    total: Any = sum(logp[k][:, (t + j) % 4] for k, j in enumerate(turns))
    return total / len(turns)  # type: ignore[no-any-return]


def turns_from_logits(logits: Array, looks: int) -> Array:
    """The classifier's ``(looks * B, 4)`` logits on :func:`turned_looks` -> ``(B, 4)``
    probabilities of 0-3 quarter-turns in float64, combined by :func:`combine_turns`."""
    turns = look_turns(looks)
    logp = _log_softmax(logits)
    return softmax(combine_turns(logp.reshape(len(turns), -1, 4), turns))


def _log_softmax(z: Array) -> Array:
    """``log softmax`` along the last axis, in float64 (torch's own for a tensor)."""
    if is_tensor(z):
        return z.double().log_softmax(-1)
    shifted = np.asarray(z, dtype=np.float64) - np.amax(z, axis=-1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(-1, keepdims=True))  # type: ignore[return-value]


def softmax(z: Array) -> Array:
    """``softmax`` along the last axis (torch's own for a tensor)."""
    if is_tensor(z):
        return z.softmax(-1)
    e = np.exp(z - np.amax(z, axis=-1, keepdims=True))
    return e / e.sum(-1, keepdims=True)  # type: ignore[no-any-return]
