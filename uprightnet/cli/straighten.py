"""``uprightnet straighten IMAGE... -o OUT``: photos rectified to a level camera.

The camera's up vector is estimated (``--method``, default ``hybrid``), then the photo is warped by
the homography ``K R K^-1`` (``R`` levels the camera; ``--roll-only`` removes only the roll) and
cropped to the largest axis-aligned rectangle of valid pixels (``--crop none`` keeps the canvas).
EXIF (with the orientation reset, since the pixels are upright) and the ICC profile are kept.
Intrinsics as for ``predict``: ``--focal-px`` / ``--fov-deg``, else EXIF, else estimated.

One photo and an ``OUT`` with an image suffix: that file. Several photos, a folder (walked as
``predict`` walks it) or an ``OUT`` without an image suffix: ``OUT`` is a folder (made if need be)
and each photo is written there in its own format, named as ``predict --viz`` names its files
(:func:`uprightnet.cli.common.output_paths`): the stem, or where two photos share it, the path
below the run's common folder with ``__`` for ``/``, with ``-2``, ``-3`` ... where that name would
be another output's or any input's (case aside). A photo that cannot be read is reported and the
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
    build_estimator,
    output_paths,
    progress,
    verb_parser,
    walk,
)

if TYPE_CHECKING:
    from uprightnet.inference import Estimator


def add_parser(sub: Any) -> None:
    from uprightnet.methods import METHODS

    p = verb_parser(sub, "straighten", "rectify photos to a level camera", __doc__)
    p.add_argument("images", nargs="+", help="photos or folders")
    p.add_argument(
        "-o", "--out", required=True, help="output image (format from the suffix), or folder for several"
    )
    add_intrinsics_arguments(p)
    p.add_argument("--roll-only", action="store_true", help="remove only the roll, keep the pitch")
    p.add_argument(
        "--crop", choices=("max", "none"), default="max", help="crop to valid pixels (default max)"
    )
    add_look_arguments(p)
    p.add_argument("--method", choices=METHODS, default="hybrid", help="estimation method (default hybrid)")
    p.add_argument("--checkpoint", default=None, help="network checkpoint or model name")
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
        print(_straighten_one(estimator, Path(args.images[0]), out, args))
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
    failed = 0
    for path in progress(files, not args.no_progress and len(files) > 3, total=len(files), desc="straighten"):
        (target,) = targets[path]
        try:
            print(_straighten_one(estimator, path, target, args), flush=True)
        except CliError as error:
            failed += 1
            print(f"{path}: error: {error}", file=sys.stderr, flush=True)
    if failed:
        print(f"uprightnet straighten: {failed} of {len(files)} images failed", file=sys.stderr)
    return 1 if failed else 0


def _straighten_one(estimator: Estimator, image: Path, out: Path, args: argparse.Namespace) -> str:
    """Estimate, warp and write one photo (atomically); the line to print. Raises :class:`CliError`."""
    from PIL import Image

    from uprightnet.data.images import DEFAULT_MAX_PIXELS, ImageError, load_image
    from uprightnet.io import atomic_write
    from uprightnet.straighten import straighten

    if out.exists() and image.exists() and out.samefile(image):
        raise CliError(f"{out} is the photo itself: give another -o (the original is kept)")
    try:
        loaded = load_image(image, max_pixels=args.max_pixels or DEFAULT_MAX_PIXELS)
        est = estimator.estimate(loaded, focal_px=args.focal_px, fov_deg=args.fov_deg)
        result = straighten(loaded.rgb, est.K, est.up, roll_only=args.roll_only, crop=args.crop)
    except (ImageError, ValueError, FileNotFoundError) as error:
        raise CliError(str(error)) from None
    picture = Image.fromarray(result.image)
    options: dict[str, Any] = {}
    if loaded.exif:
        options["exif"] = loaded.exif
    if loaded.icc_profile:
        options["icc_profile"] = loaded.icc_profile
    if out.suffix.lower() in (".jpg", ".jpeg"):
        options["quality"] = 95
    try:
        atomic_write(out, lambda tmp: picture.save(tmp, **options))
    except (OSError, ValueError) as error:
        raise CliError(f"cannot write {out}: {error}") from None
    sp, sr = est.sigma_deg
    return (
        f"{image}: pitch {est.pitch_deg:+.2f} +- {sp:.2f} deg, "
        f"roll {est.roll_deg:+.2f} +- {sr:.2f} deg, "
        f"focal {est.focal_px:.0f} px ({est.focal_source}) -> {out} ({picture.width}x{picture.height}"
        f"{', roll only' if args.roll_only else ''})"
        + (f"  note: {est.orientation_note}" if est.orientation_doubt else "")
    )
