"""Files: atomic writes, and the image files of a list of paths.

:func:`atomic_write` writes under a temporary name beside the target, then renames into place, so
a reader (or a resumed run) never sees a half-written file. The temporary name (``.STEM.tmpPID
SUFFIX``) keeps the suffix, so writers that pick a format from it (PIL, numpy, FFmpeg) still work.
:func:`image_files` is how every verb walks its inputs.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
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


IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".webp", ".gif"}
"""The suffixes a folder is walked for (:func:`image_files`)."""


def image_files(paths: Iterable[str | Path]) -> Iterator[Path]:
    """Files as given; folders walked (sorted) for files with an image suffix."""
    for text in paths:
        path = Path(text)
        if path.is_dir():
            for child in sorted(path.rglob("*")):
                if child.is_file() and child.suffix.lower() in IMAGE_SUFFIXES:
                    yield child
        else:
            yield path
