"""The run folder's bookkeeping: its CSV logs (appended, and cut back to a checkpoint's step on
resume), TensorBoard scalars when the package is there, and the lock that keeps a second run out."""

from __future__ import annotations

import csv
import logging
from pathlib import Path
from typing import Any

__all__ = ["RunLock", "RunLockedError", "TensorBoard", "append_csv", "truncate_csv"]

log = logging.getLogger(__name__)


def truncate_csv(path: Path, step: int) -> None:
    """Drop the rows of ``path`` logged after ``step`` (atomically)."""
    if not path.exists():
        return
    from uprightnet.io import atomic_write

    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 2 or "step" not in rows[0]:
        return
    col = rows[0].index("step")
    keep = [rows[0]] + [r for r in rows[1:] if len(r) > col and r[col].isdigit() and int(r[col]) <= step]
    if len(keep) == len(rows):
        return

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as f:
            csv.writer(f).writerows(keep)

    atomic_write(path, write)


class RunLock:
    """An exclusive lock on the run folder: a second run in the same folder is an error."""

    def __init__(self, out: Path, enabled: bool = True) -> None:
        self.path, self.enabled = out / ".lock", enabled
        self.file: Any = None

    def __enter__(self) -> RunLock:
        if not self.enabled:
            return self
        import fcntl

        self.file = self.path.open("a")
        try:
            fcntl.flock(self.file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.file.close()
            raise RunLockedError(
                f"another run is using {self.path.parent} (stop it, or use another out=)"
            ) from None
        return self

    def __exit__(self, *exc: object) -> None:
        if self.file is not None:
            self.file.close()


class RunLockedError(RuntimeError):
    """Two runs in one folder."""


def append_csv(path: Path, row: dict[str, Any]) -> None:
    new = not path.exists()
    with path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(row))
        if new:
            w.writeheader()
        w.writerow(row)


class TensorBoard:
    """TensorBoard scalars when the ``tensorboard`` package is there; nothing otherwise."""

    def __init__(self, out: Path, purge_step: int | None = None) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter

            self.writer: Any = SummaryWriter(str(out / "tb"), purge_step=purge_step)
        except ImportError:
            log.info("tensorboard is not installed: logging to CSV only")
            self.writer = None

    def scalars(self, group: str, row: dict[str, Any], step: int) -> None:
        if self.writer is None:
            return
        for key, value in row.items():
            if isinstance(value, int | float) and key not in ("step",):
                self.writer.add_scalar(f"{group}/{key}", value, step)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
