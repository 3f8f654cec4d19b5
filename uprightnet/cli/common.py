"""What every verb shares: the one-line error type, the parser factory, the progress bar."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")


class CliError(Exception):
    """A problem with the user's input (a bad value, a missing file), stated in one line."""


def verb_parser(sub: Any, name: str, help: str, doc: str | None) -> argparse.ArgumentParser:
    """A sub-command parser whose description is the verb module's docstring."""
    return sub.add_parser(
        name, help=help, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter
    )


def progress(
    items: Iterable[T], enabled: bool, total: int | None = None, desc: str = ""
) -> Iterator[T] | Iterable[T]:
    """A tqdm bar over ``items`` when ``enabled`` and stderr is a terminal; the items otherwise."""
    if not enabled or not sys.stderr.isatty():
        return items
    from tqdm import tqdm

    return tqdm(items, total=total, desc=desc, unit="img")
