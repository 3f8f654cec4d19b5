"""``uprightnet evaluate --data SET [--checkpoint CKPT] --out DIR``: predict, write, score.

SET is any folder in the manifest format (``shared/realdata/*``, or ``uprightnet synth`` output).
Writes ``DIR/predictions.csv`` (``id, pitch_deg, roll_deg, up_x, up_y, up_z``), ``DIR/metrics.json``
(mean and median angular, pitch and roll errors, AUC at 1, 5 and 10 degrees; indoor and outdoor
apart where the manifest says which) and ``DIR/cdf.png``, and prints the paper's table.
``--score-only`` re-scores an existing ``predictions.csv`` without running the model.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from uprightnet.cli.common import CliError, progress, verb_parser


def add_parser(sub: Any) -> None:
    p = verb_parser(sub, "evaluate", "evaluate a model on a dataset folder", __doc__)
    p.add_argument("--data", required=True, help="dataset folder with manifest.json")
    p.add_argument(
        "--checkpoint", default=None, help="checkpoint file or model name (default: the shipped model)"
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--device", default="cpu")
    p.add_argument("--score-only", action="store_true", help="score DIR/predictions.csv again")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from uprightnet.data.manifest import ManifestError, read_manifest
    from uprightnet.evaluation.run import error_table, matched_errors, plot_cdf, predict_set, score_errors
    from uprightnet.registry import load_model, resolve

    out = Path(args.out)
    preds = out / "predictions.csv"
    try:
        read_manifest(args.data)
    except ManifestError as error:
        raise CliError(str(error)) from None
    failed: dict[str, str] = {}
    checkpoint = None
    if not args.score_only:
        try:
            checkpoint = str(resolve(args.checkpoint))
            model = load_model(args.checkpoint, args.device)
        except (FileNotFoundError, ValueError) as error:
            raise CliError(str(error)) from None

        def bar(items):
            return progress(items, not args.no_progress, desc="evaluate")

        report = predict_set(model, args.data, preds, args.device, progress=bar)
        failed = report.failed
    elif not preds.exists():
        raise CliError(f"--score-only needs {preds}")
    scored, total, errors = matched_errors(preds, args.data)
    metrics = score_errors(Path(args.data).name, scored, total, errors)
    metrics["checkpoint"] = checkpoint
    metrics["failed"] = failed
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    plot_cdf(errors, Path(args.data).name, out / "cdf.png")
    print(error_table(metrics))
    for image_id, message in failed.items():
        print(f"  {image_id}: {message}", file=sys.stderr)
    return 1 if failed else 0
