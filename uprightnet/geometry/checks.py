"""Cheap shape checks for the public boundaries of the geometry functions."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from uprightnet.lazy import is_tensor

if TYPE_CHECKING:
    from torch import Tensor

__all__ = ["check_last_dim", "check_matrix"]


def check_last_dim(x: Tensor | np.ndarray, size: int, name: str) -> None:
    """Raise ``ValueError`` unless ``x`` is a tensor (or, where a function says so, a numpy
    array) of shape ``(..., size)``."""
    if not (isinstance(x, np.ndarray) or is_tensor(x)):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(x).__name__}")
    if x.ndim < 1 or x.shape[-1] != size:
        raise ValueError(f"{name} must have shape (..., {size}), got {tuple(x.shape)}")


def check_matrix(x: Tensor | np.ndarray, rows: int, cols: int, name: str) -> None:
    """Raise ``ValueError`` unless ``x`` is a tensor (or a numpy array) of shape ``(..., rows, cols)``."""
    if not (isinstance(x, np.ndarray) or is_tensor(x)):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(x).__name__}")
    if x.ndim < 2 or x.shape[-2:] != (rows, cols):
        raise ValueError(f"{name} must have shape (..., {rows}, {cols}), got {tuple(x.shape)}")
