"""Small vector helpers shared by the geometry modules."""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["dot", "normalize"]


def normalize(x: Tensor, dim: int = -1, eps: float | None = None) -> Tensor:
    """Unit vectors along ``dim``; zero vectors stay zero (no NaN, finite gradients).

    Args:
        x: ``(..., D, ...)`` vectors along ``dim``.
        eps: norms below it are clamped to it; defaults to the dtype's ``tiny * 1e3``-ish floor
            (``1e-12`` for float32 and float64, ``1e-6`` for half types).
    """
    if eps is None:
        eps = 1e-6 if x.dtype in (torch.float16, torch.bfloat16) else 1e-12
    return x / torch.linalg.vector_norm(x, dim=dim, keepdim=True).clamp_min(eps)


def dot(a: Tensor, b: Tensor, keepdim: bool = False) -> Tensor:
    """Dot product over the last dimension: ``(..., D), (..., D) -> (...)``."""
    return (a * b).sum(-1, keepdim=keepdim)
