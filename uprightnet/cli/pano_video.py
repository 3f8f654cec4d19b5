"""``uprightnet pano-video --panos DIR --out DIR [--split S] [--paths P,...] [--seconds 10] [--fps 30]``.

Test clips with per-frame truth: views of every equirectangular panorama of a ``panos_dev``-style
folder along smooth camera paths (pan, tilt, roll drift, handheld shake at 2-10 Hz, a fast pan;
:mod:`uprightnet.video.synthetic`), written as H.264 clips with a truth CSV beside each and a
``clips.json`` index; ``python -m benchmarks.video`` scores ``uprightnet video`` on them.
``--split val`` keeps the panoramas training holds out (of a ``panos_train``-style folder).
Needs the ``video`` extra (PyAV).
"""

from __future__ import annotations

import argparse
from typing import Any

from uprightnet.cli.common import CliError, verb_parser


def add_parser(sub: Any) -> None:
    p = verb_parser(sub, "pano-video", "render test clips with truth from panoramas", __doc__)
    p.add_argument("--panos", required=True, help="folder with manifest.json (entries with up_pano)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--split", default="all", choices=("all", "train", "val"), help="which panoramas")
    p.add_argument(
        "--paths", default=None, help="camera paths taken in turn (default: pan,tilt,roll,shake,fast)"
    )
    p.add_argument("--per-pano", type=int, default=1, help="clips per panorama (default 1)")
    p.add_argument("--seconds", type=float, default=10.0, help="length of each clip (default 10)")
    p.add_argument("--fps", type=float, default=30.0, help="frames a second (default 30)")
    p.add_argument("--size", default="640x480", help="WxH (even sides; default 640x480)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the paths (default 0)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from uprightnet.cli.horizon import parse_size
    from uprightnet.data.manifest import ManifestError

    try:
        from uprightnet.video.io import VideoError
        from uprightnet.video.synthetic import PATHS, write_pano_videos
    except ImportError as error:  # pragma: no cover - the extra is missing
        raise CliError(f'pano-video needs PyAV: pip install "uprightnet[video]" ({error})') from None
    width, height = parse_size(args.size)
    paths = tuple(args.paths.split(",")) if args.paths else PATHS
    unknown = [p for p in paths if p not in PATHS]
    if unknown:
        raise CliError(f"unknown camera path {unknown[0]!r} (known: {', '.join(PATHS)})")
    if args.per_pano < 1:
        raise CliError(f"per-pano must be at least 1, got {args.per_pano}")
    try:
        index = write_pano_videos(
            args.panos,
            args.out,
            args.split,
            paths,
            args.per_pano,
            args.seconds,
            args.fps,
            (width, height),
            args.seed,
        )
    except (ManifestError, KeyError, OSError, ValueError, VideoError) as error:
        raise CliError(f"{args.panos}: {error}") from None
    print(f"{args.out}: {len(index)} clips")
    return 0
