"""``uprightnet synth``: write a synthetic dataset (indoor rooms, or streets) to disk (resumable).

Example: ``uprightnet synth --out /tmp/s --count 16 --seed 0 --size 256x192 --workers 2``
(``--scene streets`` for outdoor streets lined with buildings).
Running the same command again after an interruption renders only the missing samples.
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace
from typing import Any

from uprightnet.cli.common import CliError, progress, verb_parser
from uprightnet.cli.horizon import parse_size

log = logging.getLogger(__name__)


def add_parser(sub: Any) -> None:
    p = verb_parser(sub, "synth", "render a synthetic dataset of rooms or streets", __doc__)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--count", type=int, required=True, help="number of samples")
    p.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    p.add_argument("--size", default="256x192", help="WxH (default 256x192)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--spp", type=int, default=None, help="path-traced samples per pixel (default 4)")
    p.add_argument("--format", choices=("png", "jpg"), default="png", help="image format (default png)")
    p.add_argument("--depth", action="store_true", help="also write depth maps")
    p.add_argument(
        "--scene", choices=("rooms", "streets"), default="rooms", help="furnished rooms (default) or streets"
    )
    p.add_argument("--no-effects", action="store_true", help="no exposure/white-balance/camera effects")
    p.add_argument(
        "--pitch", default=None, metavar="LO,HI", help="camera pitch range in degrees, e.g. --pitch=-30,30"
    )
    p.add_argument(
        "--roll", default=None, metavar="LO,HI", help="camera roll range in degrees, e.g. --roll=-20,20"
    )
    p.add_argument(
        "--vfov", default=None, metavar="LO,HI", help="vertical field of view range, e.g. --vfov=35,60"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--force", action="store_true", help="write into a folder that holds other files (not a synth output)"
    )
    p.set_defaults(run=run)


def parse_range(text: str, name: str) -> tuple[float, float]:
    """``"-10,10" -> (-10.0, 10.0)``; raises :class:`CliError` on anything else."""
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise CliError(f"{name} must look like LOW,HIGH (e.g. -10,10), got {text!r}") from None
    if lo > hi:
        raise CliError(f"{name} range must have LOW <= HIGH, got {text!r}")
    return lo, hi


def run(args: argparse.Namespace) -> int:
    from uprightnet.data.synthetic.config import EffectsConfig, Range, SynthConfig
    from uprightnet.data.synthetic.writer import DatasetMismatchError, write_dataset

    width, height = parse_size(args.size)
    if args.count < 0:
        raise CliError(f"count must be non-negative, got {args.count}")
    if args.workers < 1:
        raise CliError(f"workers must be at least 1, got {args.workers}")
    try:
        config = SynthConfig(
            width=width, height=height, image_format=args.format, write_depth=args.depth, scene=args.scene
        )
        if args.spp is not None:
            config = replace(config, spp=args.spp)
        if args.no_effects:
            config = replace(config, effects=EffectsConfig(enabled=False))
        ranges = {k: parse_range(getattr(args, k), k) for k in ("pitch", "roll", "vfov") if getattr(args, k)}
        if ranges:
            names = {"pitch": "pitch_deg", "roll": "roll_deg", "vfov": "vfov_deg"}
            camera = replace(config.camera, **{names[k]: Range(*v) for k, v in ranges.items()})  # type: ignore[arg-type]
            config = replace(config, camera=camera)
    except ValueError as error:
        raise CliError(str(error)) from None

    def bar(it, total):
        return progress(it, not args.no_progress, total, "synth")

    try:
        report = write_dataset(args.out, config, args.count, args.seed, args.workers, bar, force=args.force)
    except DatasetMismatchError as error:
        raise CliError(str(error)) from None
    except OSError as error:  # an --out that cannot be written, a full disk
        raise CliError(f"cannot write to {args.out}: {error.strerror or error}") from None
    print(
        f"{args.out}: {len(report.written)} written, {len(report.skipped)} already there, "
        f"{len(report.failed)} failed"
    )
    for index, message in sorted(report.failed.items()):
        print(f"  sample {index}: {message}", file=sys.stderr)
    return 1 if report.failed else 0
