"""What every verb shares: the one-line error type, the parser factory, argument types, progress,
the walk over images given as files and folders and the names of their outputs."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import unicodedata
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence, Sized
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from uprightnet.inference import Estimator

T = TypeVar("T")


class CliError(Exception):
    """A problem with the user's input (a bad value, a missing file), stated in one line."""


def verb_parser(sub: Any, name: str, help: str, doc: str | None) -> argparse.ArgumentParser:
    """A sub-command parser whose description is the verb module's docstring; ``-v`` works after it too."""
    p = sub.add_parser(name, help=help, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help="log debug messages"
    )
    return p


def positive_float(text: str) -> float:
    """An argparse type: a finite number above zero."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def field_of_view(text: str) -> float:
    """An argparse type: a field of view in degrees, within
    :data:`~uprightnet.geometry.FOV_LIMITS_DEG` (1-170, as the estimator and ``synth`` take)."""
    from uprightnet.geometry import FOV_LIMITS_DEG

    value = positive_float(text)
    lo, hi = FOV_LIMITS_DEG
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"a field of view must be {lo:g}-{hi:g} degrees, got {text!r}")
    return value


def add_intrinsics_arguments(p: argparse.ArgumentParser) -> None:
    """``--focal-px`` / ``--fov-deg`` (else EXIF, else estimated)."""
    group = p.add_mutually_exclusive_group()
    group.add_argument("--focal-px", type=positive_float, default=None, help="focal length in pixels")
    group.add_argument(
        "--fov-deg", type=field_of_view, default=None, help="horizontal field of view in degrees"
    )


def add_method_arguments(p: argparse.ArgumentParser) -> None:
    """``--method`` (default ``hybrid``) and ``--checkpoint`` (the up network)."""
    from uprightnet.methods import METHODS

    p.add_argument("--method", choices=METHODS, default="hybrid", help="estimation method (default hybrid)")
    p.add_argument("--checkpoint", default=None, help="network checkpoint or model name")


def add_look_arguments(p: argparse.ArgumentParser) -> None:
    """``--no-turns`` (take the photo as upright; its EXIF orientation still applies),
    ``--mirror`` (when the network also looks at the photo's mirror image), ``--second-model``
    (a second network asked with it) and ``--precision`` (the networks')."""
    from uprightnet.methods import MIRRORS
    from uprightnet.precision import PRECISIONS

    p.add_argument(
        "--no-turns",
        action="store_true",
        help="do not look for a photo taken sideways or upside down (EXIF orientation still applies)",
    )
    p.add_argument(
        "--mirror",
        choices=MIRRORS,
        default=None,
        help="when the network also looks at the photo's mirror image (default weak: always for "
        "--method network, for hybrid where the lines leave the estimate weak)",
    )
    p.add_argument(
        "--second-model",
        default=None,
        metavar="NAME",
        help="a second network asked wherever the mirror image is, the two answers averaged "
        "(model name or checkpoint; 'none', the default: one network)",
    )
    p.add_argument(
        "--precision",
        choices=PRECISIONS,
        default=None,
        help="the networks' precision (default auto: bfloat16 on a CPU with AMX, float32 elsewhere)",
    )


def look_options(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`~uprightnet.inference.EstimatorConfig` fields that :func:`add_look_arguments`
    set (``mirror``, ``second_model`` and ``precision`` only when given: the config's defaults
    otherwise)."""
    options: dict[str, Any] = {"detect_turns": not args.no_turns}
    if args.precision is not None:
        options["precision"] = args.precision
    if args.mirror is not None:
        options["mirror"] = args.mirror
    if args.second_model is not None:
        options["second_model"] = None if args.second_model.lower() == "none" else args.second_model
    return options


def build_estimator(args: argparse.Namespace) -> Estimator:
    """The :class:`~uprightnet.inference.Estimator` of a verb's ``--method``, ``--checkpoint``, look
    options and (where the verb has them) ``--device`` and ``--max-pixels``, its networks loaded now,
    so that a bad checkpoint is one line of error before any work."""
    from dataclasses import replace

    from uprightnet.inference import Estimator, EstimatorConfig

    try:
        config = EstimatorConfig(method=args.method, model=args.checkpoint, **look_options(args))
        if getattr(args, "device", None):
            config = replace(config, device=args.device)
        if getattr(args, "max_pixels", None):
            config = replace(config, max_pixels=args.max_pixels)
        estimator = Estimator(config)
        estimator.load_networks()
    except (FileNotFoundError, ValueError, RuntimeError) as error:
        raise CliError(str(error).splitlines()[0]) from None
    return estimator


def progress(
    items: Iterable[T], enabled: bool, total: int | None = None, desc: str = ""
) -> Iterator[T] | Iterable[T]:
    """A tqdm bar over ``items`` on a terminal; elsewhere (a log) a plain line every 10 s; or nothing."""
    if not enabled:
        return items
    if sys.stderr.isatty():
        from tqdm import tqdm

        return tqdm(items, total=total, desc=desc, unit="img")
    return _plain_progress(
        items, total if total is not None else (len(items) if isinstance(items, Sized) else None), desc
    )


def progress_bar(total: int | None, enabled: bool, desc: str, unit: str) -> Any:
    """A tqdm bar to ``update(n)`` as work is done (its rate and time left), on a terminal; ``None``
    elsewhere or where not ``enabled`` (for work that reports by callback, not by iterating)."""
    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit)


def _plain_progress(items: Iterable[T], total: int | None, desc: str, every: float = 10.0) -> Iterator[T]:
    start = last = time.monotonic()
    done = 0
    for item in items:
        yield item
        done += 1
        now = time.monotonic()
        if now - last >= every:
            last = now
            of = f"/{total}" if total else ""
            print(f"{desc}: {done}{of} images, {now - start:.0f} s", file=sys.stderr, flush=True)


def _path_key(path: Path) -> str:
    """``path`` as a case-insensitive, Unicode-normalising file system tells paths apart
    (absolute, NFC, casefolded): two paths of one key may be one file somewhere."""
    return unicodedata.normalize("NFC", os.path.abspath(path)).casefold()


def output_paths(
    files: list[Path], folder: Path, filenames: Callable[[Path, str], Sequence[str]]
) -> dict[Path, tuple[Path, ...]]:
    """Every output path of a run that writes into one ``folder`` (``predict --viz``,
    ``straighten`` of many photos), the one place that decides them.

    Each input gets a name: its stem, unless another input has the same stem (case aside); then
    its path below the run's common folder, ``/`` written ``__`` (``sub__a.jpg``).
    ``filenames(path, name)`` gives the file names of its outputs (``name + ".overlay.jpg"``, ...).
    Where any of them would be another output's path or any input's, even only on a
    case-insensitive file system (``A.jpg`` and ``a.jpg``), the name takes ``-2``, ``-3``, ...
    (before its suffix) until none is. So no two outputs share a path and no output is an input.
    Where ``folder`` holds any of the inputs (outputs written among the photos), no output is any
    file already there either.
    """
    real = folder.resolve()
    inputs = {_path_key(p) for p in files} | {_path_key(p.resolve()) for p in files}
    if folder.is_dir() and any(p.resolve().is_relative_to(real) for p in files):
        present = [p for p in folder.iterdir() if p.is_file()]
        inputs |= {_path_key(p) for p in present} | {_path_key(p.resolve()) for p in present}
    stems = Counter(path.stem.casefold() for path in dict.fromkeys(files))
    try:
        common = Path(os.path.commonpath([path.parent for path in files])) if files else Path()
    except ValueError:  # absolute and relative paths mixed
        common = Path()
    taken: set[str] = set()
    planned: dict[Path, tuple[Path, ...]] = {}
    for path in dict.fromkeys(files):
        below = path.relative_to(common) if path.is_relative_to(common) else path
        flat = "__".join(part for part in below.parts if part not in ("/", "..", ""))
        base = path.stem if stems[path.stem.casefold()] == 1 else flat
        head, tail = (
            (base[: -len(path.suffix)], path.suffix)
            if path.suffix and base.endswith(path.suffix)
            else (base, "")
        )
        name, k = base, 1
        while True:
            names = list(filenames(path, name))
            outs = [_path_key(folder / n) for n in names]
            keys = set(outs) | {_path_key(real / n) for n in names}  # the folder through its links too
            if len(set(outs)) == len(outs) and not keys & taken and not keys & inputs:
                break
            k += 1
            name = f"{head}-{k}{tail}"
        taken |= keys
        planned[path] = tuple(folder / n for n in names)
    return planned
