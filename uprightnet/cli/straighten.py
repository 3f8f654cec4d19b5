"""``uprightnet straighten IMAGE... -o OUT``: photos rectified to a level camera.

The camera's up vector is estimated (``--method``, default ``hybrid``), then the photo is warped by
the homography ``K R K^-1`` (``R`` levels the camera; ``--roll-only`` removes only the roll) and
cropped to the largest axis-aligned rectangle of valid pixels (``--crop none`` keeps the canvas;
the default ``--crop auto`` removes the roll only, with a note, where removing the pitch too would
keep less than 40% of the photo or a strip longer than 3:1; ``--crop max`` always removes both).
A weak estimate (too few lines, or lines and network that disagree) is not applied: the photo is
written unchanged, with a note on its line and a count at the end, so that a folder's output holds
every photo and none is turned or tilted on a guess; ``--force`` applies it.
EXIF (with the orientation reset, since the pixels are upright) and the ICC profile are kept.
Intrinsics as for ``predict``: ``--focal-px`` / ``--fov-deg``, else EXIF, else estimated.

One photo and an ``OUT`` with an image suffix: that file. Several photos, a folder (walked as
``predict`` walks it) or an ``OUT`` without an image suffix: ``OUT`` is a folder (made if need be)
and each photo is written there in its own format, named as ``predict --viz`` names its files
(:func:`uprightnet.cli.common.output_paths`): the stem, or where two photos share it, the path
below the run's common folder with ``__`` for ``/``, with ``-2``, ``-3`` ... where that name would
be another output's or any input's (case aside), or, written among the photos, any file already
there. A photo that cannot be read is reported and the
rest go on; the exit code is then 1. No photo it reads is ever written over.

Examples: ``uprightnet straighten photo.jpg -o level.jpg``; ``uprightnet straighten photos/ -o level/``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uprightnet.cli.common import (
    CliError,
    add_intrinsics_arguments,
    add_look_arguments,
    add_method_arguments,
    build_estimator,
    output_paths,
    progress,
    verb_parser,
)
from uprightnet.io import image_files as walk

if TYPE_CHECKING:
    from uprightnet.inference import Estimator


def add_parser(sub: Any) -> None:

    p = verb_parser(sub, "straighten", "rectify photos to a level camera", __doc__)
    p.add_argument("images", nargs="+", help="photos or folders")
    p.add_argument(
        "-o", "--out", required=True, help="output image (format from the suffix), or folder for several"
    )
    add_intrinsics_arguments(p)
    p.add_argument("--roll-only", action="store_true", help="remove only the roll, keep the pitch")
    p.add_argument(
        "--crop",
        choices=("auto", "max", "none"),
        default="auto",
        help="crop to valid pixels; auto (default): the roll only where removing the pitch leaves a "
        "thin strip",
    )
    p.add_argument(
        "--force", action="store_true", help="apply weak estimates too (default: written unchanged)"
    )
    add_look_arguments(p)
    add_method_arguments(p)
    p.add_argument(
        "--max-pixels", type=int, default=None, help="refuse larger images (default Pillow's limit)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress output")
    p.set_defaults(run=run)


def _writable_suffix(path: Path) -> bool:
    from PIL import Image

    return path.suffix.lower() in Image.registered_extensions()


def _output_name(path: Path, name: str) -> tuple[str]:
    """The straightened photo's file name: ``name`` with the photo's suffix (``.jpg`` where Pillow
    cannot write that format)."""
    suffix = path.suffix if _writable_suffix(path) else ".jpg"
    return (name if name.endswith(suffix) else name + suffix,)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix and not _writable_suffix(out) and not out.is_dir():
        raise CliError(f"cannot tell the image format of {out} from its suffix (use .jpg, .png, .tif, ...)")
    one = len(args.images) == 1 and not Path(args.images[0]).is_dir() and _writable_suffix(out)
    if one:
        if not out.parent.is_dir():
            raise CliError(f"the folder of {out} does not exist")
        estimator = build_estimator(args)
        line, _ = _straighten_one(estimator, Path(args.images[0]), out, args)
        print(line)
        return 0
    if _writable_suffix(out) and not out.is_dir():
        raise CliError(f"{out} is one image: give a folder as -o for several photos")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CliError(f"cannot create the folder {out}: {error.strerror or error}") from None
    files = list(dict.fromkeys(walk(args.images)))
    if not files:
        raise CliError("no images found in " + ", ".join(args.images))
    targets = output_paths(files, out, _output_name)
    estimator = build_estimator(args)
    failed = unchanged = 0
    for path in progress(files, not args.no_progress and len(files) > 3, total=len(files), desc="straighten"):
        (target,) = targets[path]
        try:
            line, applied = _straighten_one(estimator, path, target, args)
            print(line, flush=True)
            unchanged += not applied
        except CliError as error:
            failed += 1
            print(f"{path}: error: {error}", file=sys.stderr, flush=True)
    if unchanged:
        print(
            f"uprightnet straighten: {unchanged} of {len(files)} photos written unchanged (weak "
            "estimates; --force applies them)",
            file=sys.stderr,
        )
    if failed:
        print(f"uprightnet straighten: {failed} of {len(files)} images failed", file=sys.stderr)
    return 1 if failed else 0


def _straighten_one(
    estimator: Estimator, image: Path, out: Path, args: argparse.Namespace
) -> tuple[str, bool]:
    """Estimate, warp and write one photo (atomically); the line to print and whether the estimate
    was applied (not where it is weak, without ``--force``: the photo is written unchanged).
    Raises :class:`CliError`."""
    from PIL import Image

    from uprightnet.data.images import DEFAULT_MAX_PIXELS, ImageError, load_image
    from uprightnet.io import atomic_write
    from uprightnet.straighten import save_options, straighten

    if out.exists() and image.exists() and out.samefile(image):
        raise CliError(f"{out} is the photo itself: give another -o (the original is kept)")
    try:
        loaded = load_image(image, max_pixels=args.max_pixels or DEFAULT_MAX_PIXELS)
        est = estimator.estimate(loaded, focal_px=args.focal_px, fov_deg=args.fov_deg)
        applied = args.force or not est.weak
        result = None
        if applied:
            result = straighten(loaded.rgb, est.K, est.up, roll_only=args.roll_only, crop=args.crop)
    except (ImageError, ValueError, FileNotFoundError) as error:
        raise CliError(str(error)) from None
    picture = Image.fromarray(result.image if result is not None else loaded.rgb)
    options = save_options(loaded, out.suffix)
    try:
        atomic_write(out, lambda tmp: picture.save(tmp, **options))
    except (OSError, ValueError) as error:
        raise CliError(f"cannot write {out}: {error}") from None
    sp, sr = est.sigma_deg
    notes = []
    if result is None:
        notes.append(f"weak estimate ({est.reason or 'weak'}): written unchanged; --force applies it")
    elif result.note:
        notes.append(result.note)
    if est.orientation_doubt:
        notes.append(est.orientation_note)
    roll_only = result is not None and result.roll_only
    line = (
        f"{image}: pitch {est.pitch_deg:+.2f} +- {sp:.2f} deg, "
        f"roll {est.roll_deg:+.2f} +- {sr:.2f} deg, "
        f"focal {est.focal_px:.0f} px ({est.focal_source}) -> {out} ({picture.width}x{picture.height}"
        f"{', unchanged' if result is None else ', roll only' if roll_only else ''})"
        + "".join(f"  note: {n}" for n in notes)
    )
    return line, result is not None
