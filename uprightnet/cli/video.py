"""``uprightnet video IN -o OUT [--csv FRAMES.csv] [--focal-px F | --fov-deg F] [--roll-only] [--smooth S]
[--no-motion]``.

A clip levelled: every ``--every``-th frame estimated (default 1: all; the rest filled in), the
camera's rotation from each frame to the next tracked in the images
(:mod:`uprightnet.video.motion`), and the one world up vector all frames see smoothed through those
rotations with each estimate's uncertainty (a robust Kalman smoother,
:mod:`uprightnet.video.smooth`; ``--smooth S``: how far, in degrees RMS over a second, the up vector
may wander beyond what the tracked rotations explain: smaller is steadier; ``--no-motion``: no
tracking, pitch and roll each a random walk, ``S`` then the RMS change of the tilt itself over a
second), each frame warped to a level camera and all of them cut by one crop
(:mod:`uprightnet.video.level`), encoded as H.264 with the input's timing and its audio. One focal
length for the clip: given, else estimated from frames spread over it. ``--csv``: one row per frame
(raw and filtered pitch and roll, sigmas, weak). The output appears under its name only once
complete (a Ctrl-C leaves nothing there); a corrupt frame is skipped and reported. Needs the
``video`` extra (``pip install "uprightnet[video]"``, PyAV).

Example: ``uprightnet video clip.mp4 -o level.mp4 --csv level.csv``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from uprightnet.cli.common import (
    CliError,
    add_intrinsics_arguments,
    add_look_arguments,
    add_method_arguments,
    build_estimator,
    progress_bar,
    verb_parser,
)


def add_parser(sub: Any) -> None:
    from uprightnet.video.config import SmoothConfig, VideoConfig

    p = verb_parser(sub, "video", "level a clip, steady from frame to frame", __doc__)
    p.add_argument("input", help="a video file")
    p.add_argument("-o", "--out", required=True, help="the levelled clip (.mp4, .mov, .mkv or .m4v)")
    p.add_argument("--csv", default=None, metavar="FRAMES.csv", help="per-frame estimates, raw and filtered")
    add_intrinsics_arguments(p)
    p.add_argument("--roll-only", action="store_true", help="remove only the roll, keep the pitch")
    p.add_argument(
        "--smooth",
        type=float,
        default=None,
        metavar="S",
        help="how far the up vector may wander over one second beyond the tracked camera motion, "
        f"degrees RMS (default {SmoothConfig.drift_deg}; with --no-motion the tilt's own change, "
        f"default {SmoothConfig.rate_deg}): smaller is steadier",
    )
    p.add_argument(
        "--no-motion",
        action="store_true",
        help="do not track the camera's rotation between frames (each frame's tilt a random walk)",
    )
    p.add_argument(
        "--every",
        type=int,
        default=VideoConfig.every,
        metavar="N",
        help=f"estimate every N-th frame, the rest filled in (default {VideoConfig.every})",
    )
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: one a core)")
    add_look_arguments(p)
    add_method_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress output")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    try:
        from uprightnet.video.config import VideoConfig
        from uprightnet.video.io import VideoError, check_output, probe
        from uprightnet.video.level import level_video, with_smoothing
    except ImportError as error:  # pragma: no cover - the extra is missing
        raise CliError(f'video needs PyAV: pip install "uprightnet[video]" ({error})') from None

    source, out = Path(args.input), Path(args.out)
    try:
        check_output(out)
        info = probe(source)
        config = VideoConfig(every=args.every, roll_only=args.roll_only, motion=not args.no_motion)
        config = with_smoothing(config, args.smooth)
        if args.workers is not None:
            config = replace(config, workers=args.workers)
    except (VideoError, ValueError) as error:
        raise CliError(str(error)) from None
    estimator = build_estimator(args)
    total = 2 * (info.frames or 0) or None
    bar = progress_bar(total, not args.no_progress, "video", "frame")
    try:
        report = level_video(
            source,
            out,
            args.csv,
            focal_px=args.focal_px,
            fov_deg=args.fov_deg,
            estimator=estimator,
            config=config,
            progress=bar.update if bar is not None else None,
        )
    except (VideoError, ValueError) as error:
        raise CliError(str(error)) from None
    finally:
        if bar is not None:
            bar.close()
    track = report.track
    estimated = sum(f.estimate is not None for f in track.frames)
    f = track.K[0, 0]
    kind = "roll only" if report.roll_only else "pitch and roll"
    print(
        f"{out}: {report.frames} frames {report.size[0]}x{report.size[1]} levelled ({kind}), "
        f"{_every(track.every)} estimated ({estimated}), crop keeps "
        f"{report.share:.0%}, focal {f:.0f} px ({track.focal_source})"
        + (f", stored turned by {90 * track.turned} deg" if track.turned else "")
    )
    for note in (report.note, track.stats.note()):
        if note:
            print(f"note: {note}", file=sys.stderr)
    if track.errors:
        print(f"note: {track.errors} frames could not be estimated (filled in)", file=sys.stderr)
    if args.csv:
        print(f"{args.csv}: {len(track.frames)} frames")
    return 0


def _every(n: int) -> str:
    """``every frame``, ``every 2nd frame``, ``every 21st frame``, ``every 13th frame``..."""
    if n == 1:
        return "every frame"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th") if n % 100 not in (11, 12, 13) else "th"
    return f"every {n}{suffix} frame"
