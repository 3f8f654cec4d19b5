"""Geometry written once for torch tensors and numpy arrays.

The line fit (:mod:`uprightnet.lines.fit`) runs on numpy arrays: it needs no gradient, and its
operations are on a few hundred segments, where a tensor's overhead per operation (several times
numpy's) was its cost. The functions it shares with the networks' side (:mod:`.lines`,
:mod:`.uncertainty`, :func:`~uprightnet.geometry.angles.angular_error`,
:func:`~uprightnet.geometry.solver.tangent_basis`) take either and answer in kind, calling the
array module :func:`namespace` gives them by the names and arguments the two share
(``linalg.vector_norm(x, axis=-1, keepdims=True)``, ``linalg.eigh``, ``clip``, ``where``,
``concat``, ``stack``, ``asarray``, ``promote_types``, ``finfo``, ``eye(..., device=)``;
``x.swapaxes``, ``x.sum(-1, keepdims=True)``, ``x.argmin(-1)``), :func:`cross` and
:func:`clamp_min`. The solver's 3x3 steps do the same
(:func:`~uprightnet.geometry.solver.solve_unit_norm_lstsq_numpy`).

The geometry modules import torch only when a tensor reaches them (:data:`uprightnet.lazy.torch_lazy`):
an estimate whose networks run on ONNX Runtime never loads it (1.6 s of a cold start).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from uprightnet.lazy import is_tensor

if TYPE_CHECKING:
    import torch
    from torch import Tensor
    from typing_extensions import TypeIs
else:
    from uprightnet.lazy import torch_lazy as torch

__all__ = ["Array", "broadcast", "clamp_min", "cross", "is_array", "is_tensor", "namespace"]

Array = TypeVar("Array", "Tensor", np.ndarray)
"""A torch tensor or a numpy array; a function taking several answers in the kind of its first."""


def is_array(x: object) -> TypeIs[np.ndarray | np.generic]:
    """Whether ``x`` is a numpy array or a numpy scalar (what the numpy paths take)."""
    return isinstance(x, np.ndarray | np.generic)


def namespace(x: Tensor | np.ndarray) -> Any:
    """``numpy`` for a numpy array (or scalar), ``torch`` for a tensor (anything else: ``TypeError``)."""
    if is_array(x):
        return np
    if is_tensor(x):
        return torch
    raise TypeError(f"expected a torch.Tensor or a numpy array, got {type(x).__name__}")


def broadcast(a: Array, b: Array) -> tuple[Array, Array]:
    """``a`` and ``b`` broadcast to one shape (views)."""
    if isinstance(a, np.ndarray):
        return tuple(np.broadcast_arrays(a, b))  # type: ignore[return-value]
    return torch.broadcast_tensors(a, b)  # type: ignore[return-value]


def cross(a: Array, b: Array) -> Array:
    """``a x b`` along the last axis (3), broadcast: ``torch.linalg.cross`` for tensors; for numpy
    arrays the products of their components (``numpy.linalg.cross`` moves axes about first, several
    times the cost of the product itself on a few hundred vectors)."""
    if isinstance(a, np.ndarray):
        a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
        b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
        return np.stack((a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1), -1)
    return torch.linalg.cross(*broadcast(a, b))


def clamp_min(x: Array, low: float) -> Array:
    """``max(x, low)`` elementwise (``numpy.maximum``: a third of ``numpy.clip``'s cost on a few
    numbers; ``Tensor.clamp_min``)."""
    if is_tensor(x):
        return x.clamp_min(low)
    return np.maximum(x, low)  # type: ignore[return-value]  # an array, or the numpy scalar a reduction of one gives
