"""``uprightnet evaluate --data SET [--method M] [--intrinsics manifest|none] --out DIR``: predict, score.

SET is any folder in the manifest format (``shared/realdata/*``, or ``uprightnet synth`` output).
Methods: ``hybrid`` (default: line segments with the network as the prior), ``network`` (UprightNet
alone), ``lines`` (vanishing points, no network). ``--intrinsics none`` hides the manifest's ``K``
from the method, as for a photo off the internet (the focal length is then estimated).

Writes ``DIR/predictions.csv`` (``id, pitch_deg, roll_deg, up_x, up_y, up_z``, then the estimate's
standard deviations, weak flag, focal length and its source) as it goes, so an interrupted run
resumes where it stopped; then ``DIR/metrics.json`` (mean and median angular, pitch and roll
errors, AUC at 1, 5 and 10 degrees, the fraction within one and two standard deviations; indoor
and outdoor apart where the manifest says which) and ``DIR/cdf.png``, and prints the paper's table.
``--score-only`` re-scores an existing ``predictions.csv`` without running anything.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from uprightnet.cli.common import CliError, add_look_arguments, build_estimator, progress, verb_parser


def add_parser(sub: Any) -> None:
    from uprightnet.methods import METHODS

    p = verb_parser(sub, "evaluate", "evaluate a method on a dataset folder", __doc__)
    p.add_argument("--data", required=True, help="dataset folder with manifest.json")
    p.add_argument("--method", choices=METHODS, default="hybrid", help="estimation method (default hybrid)")
    p.add_argument(
        "--intrinsics",
        choices=("manifest", "none"),
        default="manifest",
        help="give the method the manifest's K, or hide it (default manifest)",
    )
    p.add_argument(
        "--checkpoint", default=None, help="checkpoint file or model name (default: the shipped model)"
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--device", default="cpu", help="torch device of the network (default cpu)")
    p.add_argument(
        "--max-pixels", type=int, default=None, help="refuse larger images (default Pillow's limit)"
    )
    add_look_arguments(p)
    p.add_argument("--score-only", action="store_true", help="score DIR/predictions.csv again")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise CliError(f"cannot write to --out {out}: {error.strerror or error}") from None


def run(args: argparse.Namespace) -> int:
    from uprightnet.data.manifest import ManifestError, read_manifest, write_json_atomic
    from uprightnet.evaluation.run import (
        calibration,
        error_table,
        matched_errors,
        plot_cdf,
        predict_set,
        score_errors,
    )
    from uprightnet.registry import resolve

    out = Path(args.out)
    preds = out / "predictions.csv"
    try:
        _, entries = read_manifest(args.data)
    except ManifestError as error:
        raise CliError(str(error)) from None
    if not entries:
        raise CliError(f"{args.data}: the set has no entries")
    failed: dict[str, str] = {}
    checkpoint = None
    _writable(out)
    if not args.score_only:
        estimator = build_estimator(args)
        if args.method != "lines":
            checkpoint = str(resolve(args.checkpoint))

        def bar(items):
            return progress(items, not args.no_progress, desc="evaluate")

        report = predict_set(estimator, args.data, preds, args.intrinsics, progress=bar)
        failed = report.failed
    elif not preds.exists():
        raise CliError(f"--score-only needs {preds}")
    try:
        scored, total, errors = matched_errors(preds, args.data)
    except (ValueError, KeyError) as error:
        raise CliError(f"{preds}: {error}") from None
    if not scored:
        for image_id, message in failed.items():
            print(f"  {image_id}: {message}", file=sys.stderr)
        raise CliError(f"{preds} has no prediction for any image of {args.data}")
    metrics = score_errors(Path(args.data).name, scored, total, errors)
    metrics["calibration"] = calibration(preds, scored, errors)
    metrics["method"] = None if args.score_only else args.method
    metrics["intrinsics"] = None if args.score_only else args.intrinsics
    metrics["checkpoint"] = checkpoint
    metrics["detect_turns"] = None if args.score_only else not args.no_turns
    metrics["mirror"] = None if args.score_only else estimator.config.mirror
    metrics["failed"] = failed
    write_json_atomic(out / "metrics.json", metrics)
    plot_cdf(errors, Path(args.data).name, out / "cdf.png")
    print(error_table(metrics))
    for image_id, message in failed.items():
        print(f"  {image_id}: {message}", file=sys.stderr)
    return 1 if failed else 0
