"""``uprightnet pano-crops --panos DIR --out DIR [--per-pano N] [--seed S] [--split S]``: perspective crops.

Cuts random crops (yaw over the full circle, pitch, roll and horizontal FoV from the given ranges)
of every equirectangular panorama of a ``panos_dev``-style folder, with exact ground truth, into a
set in the manifest format that ``uprightnet evaluate`` reads (the paper's SUN360 protocol).
``--split val`` keeps the panoramas that training holds out for validation (a held-out set of a
``panos_train``-style folder, never a dev set).
"""

from __future__ import annotations

import argparse
from typing import Any

from uprightnet.cli.common import CliError, verb_parser


def add_parser(sub: Any) -> None:
    p = verb_parser(sub, "pano-crops", "cut perspective crops of panoramas", __doc__)
    p.add_argument("--panos", required=True, help="folder with manifest.json (entries with up_pano)")
    p.add_argument("--out", required=True, help="output folder (manifest format)")
    p.add_argument("--per-pano", type=int, default=12, help="crops per panorama (default 12)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the crops (default 0)")
    p.add_argument("--size", default="640x480", help="WxH of the crops")
    p.add_argument("--pitch", default="-30,30", metavar="LO,HI", help="degrees, e.g. --pitch=-30,30")
    p.add_argument("--roll", default="-20,20", metavar="LO,HI", help="degrees, e.g. --roll=-20,20")
    p.add_argument("--hfov", default="50,90", metavar="LO,HI", help="horizontal FoV in degrees")
    p.add_argument(
        "--split",
        default="all",
        choices=("all", "train", "val"),
        help="all panoramas, or those of the split training uses (val: the held-out groups)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from uprightnet.cli.horizon import parse_size
    from uprightnet.cli.synth import parse_range
    from uprightnet.data.manifest import ManifestError
    from uprightnet.data.panorama import CropConfig, write_crops
    from uprightnet.data.synthetic.config import Range

    width, height = parse_size(args.size)
    if args.per_pano < 1:
        raise CliError(f"per-pano must be at least 1, got {args.per_pano}")
    try:
        config = CropConfig(
            pitch_deg=Range(*parse_range(args.pitch, "pitch")),
            roll_deg=Range(*parse_range(args.roll, "roll")),
            hfov_deg=Range(*parse_range(args.hfov, "hfov")),
            width=width,
            height=height,
        )
    except ValueError as error:
        raise CliError(str(error)) from None
    try:
        count = write_crops(args.panos, args.out, args.per_pano, args.seed, config, args.split)
    except (ManifestError, KeyError, OSError, ValueError) as error:
        raise CliError(f"{args.panos}: {error}") from None
    print(f"{args.out}: {count} crops")
    return 0
