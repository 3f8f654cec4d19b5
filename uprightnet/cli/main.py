"""``uprightnet``: the command line entry point.

Each verb lives in its own module exposing ``add_parser(subparsers)`` and a ``run(args)`` that
returns an exit code; errors a user can fix are raised as :class:`CliError` and printed as one line.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Sequence

from uprightnet import __version__
from uprightnet.cli import (
    evaluate,
    export,
    horizon,
    pano_crops,
    pano_video,
    predict,
    predict_batch,
    serve,
    straighten,
    synth,
    train,
    video,
)
from uprightnet.cli.common import CliError

VERBS = (
    predict,
    predict_batch,
    straighten,
    video,
    serve,
    export,
    horizon,
    synth,
    train,
    evaluate,
    pano_crops,
    pano_video,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uprightnet",
        description="Camera pitch and roll (the world up vector) from a single photo.",
    )
    parser.add_argument("--version", action="version", version=f"uprightnet {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    for verb in VERBS:
        verb.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s: %(message)s"
    )
    if args.verb is None:
        parser.print_help()
        return 2
    try:
        return int(args.run(args))
    except CliError as error:
        print(f"uprightnet {args.verb}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"uprightnet {args.verb}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (``| head``): stop quietly, as other tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's last flush of stdout must not fail again
        return 141


if __name__ == "__main__":
    sys.exit(main())
