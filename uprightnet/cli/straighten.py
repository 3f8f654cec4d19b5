"""``uprightnet straighten IMAGE -o OUT``: the photo rectified to a level camera.

The camera's up vector is estimated (``--method``, default ``hybrid``), then the photo is warped by
the homography ``K R K^-1`` (``R`` levels the camera; ``--roll-only`` removes only the roll) and
cropped to the largest axis-aligned rectangle of valid pixels (``--crop none`` keeps the canvas).
EXIF (with the orientation reset, since the pixels are upright) and the ICC profile are kept.
Intrinsics as for ``predict``: ``--focal-px`` / ``--fov-deg``, else EXIF, else estimated.

Example: ``uprightnet straighten photo.jpg -o level.jpg``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uprightnet.cli.common import (
    CliError,
    add_intrinsics_arguments,
    add_look_arguments,
    build_estimator,
    verb_parser,
)


def add_parser(sub: Any) -> None:
    from uprightnet.methods import METHODS

    p = verb_parser(sub, "straighten", "rectify a photo to a level camera", __doc__)
    p.add_argument("image", help="the photo")
    p.add_argument("-o", "--out", required=True, help="output image (format from the suffix)")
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
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from PIL import Image

    from uprightnet.data.images import DEFAULT_MAX_PIXELS, ImageError, load_image
    from uprightnet.io import atomic_write
    from uprightnet.straighten import straighten

    out = Path(args.out)
    if out.suffix.lower() not in Image.registered_extensions():
        raise CliError(f"cannot tell the image format of {out} from its suffix (use .jpg, .png, .tif, ...)")
    if not out.parent.is_dir():
        raise CliError(f"the folder of {out} does not exist")
    if out.exists() and Path(args.image).exists() and out.samefile(args.image):
        raise CliError(f"{out} is the photo itself: give another -o (the original is kept)")
    estimator = build_estimator(args)
    try:
        loaded = load_image(args.image, max_pixels=args.max_pixels or DEFAULT_MAX_PIXELS)
        est = estimator.estimate(loaded, focal_px=args.focal_px, fov_deg=args.fov_deg)
        result = straighten(loaded.rgb, est.K, est.up, roll_only=args.roll_only, crop=args.crop)
    except (ImageError, ValueError, FileNotFoundError) as error:
        raise CliError(str(error)) from None
    image = Image.fromarray(result.image)
    options: dict[str, Any] = {}
    if loaded.exif:
        options["exif"] = loaded.exif
    if loaded.icc_profile:
        options["icc_profile"] = loaded.icc_profile
    if out.suffix.lower() in (".jpg", ".jpeg"):
        options["quality"] = 95
    try:
        atomic_write(out, lambda tmp: image.save(tmp, **options))
    except (OSError, ValueError) as error:
        raise CliError(f"cannot write {out}: {error}") from None
    sp, sr = est.sigma_deg
    print(
        f"{args.image}: pitch {est.pitch_deg:+.2f} +- {sp:.2f} deg, "
        f"roll {est.roll_deg:+.2f} +- {sr:.2f} deg, "
        f"focal {est.focal_px:.0f} px ({est.focal_source}) -> {out} ({image.width}x{image.height}"
        f"{', roll only' if args.roll_only else ''})"
        + (f"  note: {est.orientation_note}" if est.orientation_doubt else "")
    )
    return 0
