"""Small vector helpers shared by the geometry modules."""

from __future__ import annotations

from typing import TYPE_CHECKING

from uprightnet.geometry.arrays import Array, clamp_min, namespace

if TYPE_CHECKING:
    from torch import Tensor

__all__ = ["dot", "normalize"]


def normalize(x: Array, dim: int = -1, eps: float | None = None) -> Array:
    """Unit vectors along ``dim``; zero vectors stay zero (no NaN, finite gradients).

    Args:
        x: ``(..., D, ...)`` vectors along ``dim`` (a tensor, or a numpy array: the answer in kind).
        eps: norms below it are clamped to it; defaults to the dtype's ``tiny * 1e3``-ish floor
            (``1e-12`` for float32 and float64, ``1e-6`` for half types).
    """
    xp = namespace(x)
    if eps is None:
        eps = 1e-6 if x.dtype.itemsize == 2 else 1e-12  # float16 or bfloat16
    return x / clamp_min(xp.linalg.vector_norm(x, axis=dim, keepdims=True), eps)  # type: ignore[no-any-return]


def dot(a: Tensor, b: Tensor, keepdim: bool = False) -> Tensor:
    """Dot product over the last dimension: ``(..., D), (..., D) -> (...)``."""
    return (a * b).sum(-1, keepdim=keepdim)
