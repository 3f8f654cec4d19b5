"""``uprightnet predict-batch INPUT -o OUT_DIR [--engine local|ray] [--address ADDR] [--workers N]``.

Many photos into Parquet (:mod:`uprightnet.batch`): ``INPUT`` a folder, a glob (quoted), a text
file of paths, or a Parquet or CSV table with a ``path`` column (and optionally ``focal_px``,
``fov_deg`` or ``K`` per photo); ``OUT_DIR`` gets ``part-*.parquet`` files, one row a photo with the
fields of ``predict --json``, its ``path``, ``size``, ``mtime_ns`` and ``error`` (a photo that cannot
be read is a row with its error, never a lost row). Run it again with the same ``OUT_DIR`` and it
goes on where it stopped, skipping every photo already there unchanged (a killed run loses at most
the batch each worker had in hand). ``--engine local`` (the default) uses this machine's cores, as
``predict``; ``--engine ray`` runs Ray Data with one actor a worker holding the networks
(``pip install "uprightnet[ray]"``; ``--address`` joins a running cluster, whose nodes must all see
``OUT_DIR``). The exit code is 1 where any photo failed.

Example: ``uprightnet predict-batch photos/ -o estimates/ --engine ray``.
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
    from uprightnet.batch.config import ENGINES, BatchConfig

    p = verb_parser(sub, "predict-batch", "estimate many photos into Parquet, resumable", __doc__)
    p.add_argument(
        "input", help="a folder, a quoted glob, a .txt list of paths, or a .parquet / .csv with a path column"
    )
    p.add_argument("-o", "--out", required=True, help="output folder of Parquet parts")
    p.add_argument("--engine", choices=ENGINES, default=BatchConfig.engine, help="local (default) or ray")
    p.add_argument("--address", default=None, help="ray: the cluster to join (default: a local one)")
    p.add_argument(
        "--workers", type=int, default=None, help="worker processes or actors (default: one a CPU)"
    )
    p.add_argument(
        "--batch-size",
        type=int,
        default=BatchConfig.batch_size,
        help=f"photos a Parquet part (default {BatchConfig.batch_size})",
    )
    add_intrinsics_arguments(p)
    add_look_arguments(p)
    add_method_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress output")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from uprightnet.batch.config import BatchConfig, BatchError
    from uprightnet.batch.engine import read_jobs, run_batch

    try:
        config = BatchConfig(
            engine=args.engine,
            address=args.address,
            workers=args.workers,
            batch_size=args.batch_size,
            focal_px=args.focal_px,
            fov_deg=args.fov_deg,
        )
        jobs = read_jobs(args.input)
    except (BatchError, ValueError, OSError) as error:
        raise CliError(str(error)) from None
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise CliError(f"{args.out}: not a folder")
    estimator = build_estimator(args)
    bar = progress_bar(len(jobs), not args.no_progress, "predict-batch", "img")
    try:
        report = run_batch(jobs, args.out, estimator, config, bar.update if bar is not None else None)
    except (BatchError, ValueError, OSError) as error:
        raise CliError(str(error).splitlines()[0]) from None
    finally:
        if bar is not None:
            bar.close()
    rate = report.estimated / report.seconds if report.seconds > 0 else 0.0
    print(
        f"{args.out}: {report.estimated + report.errors} photos in {len(report.parts)} parts "
        f"({report.errors} errors), {report.skipped} already done; {report.seconds:.1f} s, "
        f"{rate:.1f} photos/s ({args.engine})"
    )
    if report.errors:
        print(f"uprightnet predict-batch: {report.errors} of {report.total} photos failed", file=sys.stderr)
    return 1 if report.errors else 0
