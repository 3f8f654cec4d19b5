"""Lazy exports: a package's public names, each imported from its module on first use (PEP 562),
so that importing the package (for its configs, or the command line's parser) loads neither
torch nor numpy; and torch itself imported on first use (:class:`LazyModule`), so that the numpy
paths of a module written for tensors and arrays alike never load it."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import torch
    from typing_extensions import TypeIs

__all__ = ["LazyModule", "is_tensor", "lazy_getattr", "torch_lazy", "torch_loaded"]


def lazy_getattr(package: str, exports: dict[str, str], namespace: dict[str, Any]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package`` that imports ``exports[name]`` (a module path)
    on first use and caches the value in ``namespace`` (the package's ``globals()``)."""

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value  # later lookups skip this function
        return value

    return __getattr__


class LazyModule:
    """A module imported on first use of one of its attributes (then each attribute kept here, so
    that later lookups cost what a plain module's do): ``torch = LazyModule("torch")`` lets a
    module written against torch run its numpy paths without loading torch (1.6 s of a cold
    start). Type checkers see the real module (import it under ``TYPE_CHECKING``)."""

    def __init__(self, name: str) -> None:
        self.__name = name

    def __getattr__(self, attr: str) -> Any:
        value = getattr(importlib.import_module(self.__name), attr)
        setattr(self, attr, value)
        return value


torch_lazy = LazyModule("torch")
"""torch, imported where a function first touches it (:class:`LazyModule`)."""


def torch_loaded() -> Any:
    """The torch module where this process has imported it, else ``None``: a value that is a
    tensor implies torch is loaded, so a type test need not load it."""
    return sys.modules.get("torch")


def is_tensor(x: object) -> TypeIs[torch.Tensor]:
    """Whether ``x`` is a ``torch.Tensor``, without importing torch."""
    torch = torch_loaded()
    return torch is not None and isinstance(x, torch.Tensor)
