"""Atomic file writes: write under a temporary name beside the target, then rename into place.

A reader (or a resumed run) therefore never sees a half-written file. The temporary name keeps the
suffix, so writers that pick a format from it (PIL, numpy) still work.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` and rename ``tmp`` to ``path``; ``tmp`` is removed if ``write`` fails."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
