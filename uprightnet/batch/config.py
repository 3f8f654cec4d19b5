"""The settings of :mod:`uprightnet.batch` (the single source of ``predict-batch``'s defaults),
importable without numpy or torch."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["ENGINES", "BatchConfig", "BatchError", "Engine"]

Engine = Literal["local", "ray"]
ENGINES = ("local", "ray")


class BatchError(Exception):
    """An input or output the batch cannot use (a one-line message)."""


@dataclass(frozen=True)
class BatchConfig:
    """How a batch runs (the single source of ``predict-batch``'s defaults)."""

    engine: Engine = "local"
    address: str | None = None
    """``ray``: the cluster to join (``ray.init(address=...)``); ``None``: a local one."""
    workers: int | None = None
    """Worker processes (local) or actors (ray); ``None``: one a core (local), or each of the
    cluster's CPUs (ray)."""
    batch_size: int = 16
    """Photos a Parquet part: what a killed worker can lose."""
    focal_px: float | None = None
    fov_deg: float | None = None

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {self.engine!r}")
        if self.batch_size < 1 or (self.workers is not None and self.workers < 1):
            raise ValueError("batch_size and workers must be at least 1")
        if self.focal_px is not None and self.fov_deg is not None:
            raise ValueError("give at most one of focal_px and fov_deg")
