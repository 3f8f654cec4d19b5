"""The default estimate beside settings tried in its place, scored on sets with and without ``K``.

Run: ``python -m benchmarks.settings --sets data/val_crops --try lsd_scale=0.7 lsd_scale=0.6
[--intrinsics manifest none] --out eval/settings``. Each ``--try`` is one
:class:`~uprightnet.inference.EstimatorConfig` field set to a value (a number, ``true``/``false`` or
``none``; several comma-separated fields make one candidate: ``lsd_scale=0.6,lines_max_pixels=none``).
Every candidate and the default are run by :func:`uprightnet.evaluation.run.predict_set` (the
predictions kept under ``OUT/NAME/SET-INTRINSICS``, so a run resumes) and scored; prints, per set and
``K`` given or hidden, the mean and median angular error (degrees) and the seconds per photo (the
evaluation's own timing, one process, one thread).
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import torch

from benchmarks.common import header
from uprightnet.evaluation.run import predict_set, score_predictions
from uprightnet.inference import Estimator, EstimatorConfig


def parse_candidate(text: str) -> dict[str, Any]:
    """``"a=1,b=none"`` -> ``{"a": 1, "b": None}``, each name a field of :class:`EstimatorConfig`."""
    names = {f.name for f in fields(EstimatorConfig)}
    out: dict[str, Any] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        if not sep or name not in names:
            raise SystemExit(f"--try {text!r}: expected FIELD=VALUE with a field of EstimatorConfig")
        lowered = value.lower()
        if lowered in ("none", "null"):
            out[name] = None
        elif lowered in ("true", "false"):
            out[name] = lowered == "true"
        else:
            try:
                out[name] = int(value) if value.lstrip("-").isdigit() else float(value)
            except ValueError:
                out[name] = value
    return out


def seconds_per_photo(predictions: Path) -> float:
    """The mean of the ``seconds`` column of a predictions file."""
    with predictions.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return sum(float(r["seconds"]) for r in rows) / max(len(rows), 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True, help="folders in the manifest format")
    parser.add_argument("--try", dest="tries", nargs="+", required=True, help="FIELD=VALUE[,FIELD=VALUE]")
    parser.add_argument("--intrinsics", nargs="+", choices=("manifest", "none"), default=["manifest", "none"])
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    candidates: dict[str, dict[str, Any]] = {"default": {}} | {t: parse_candidate(t) for t in args.tries}
    print(header("the default beside other settings"))
    print("| setting | set | K | mean | median | s / photo |")
    print("|---|---|---|---|---|---|")
    for name, overrides in candidates.items():
        estimator = Estimator(replace(EstimatorConfig(), **overrides))
        for folder in map(Path, args.sets):
            for intrinsics in args.intrinsics:
                out = args.out / name.replace("/", "_") / f"{folder.name}-{intrinsics}" / "predictions.csv"
                if not out.exists():
                    predict_set(estimator, folder, out, intrinsics=intrinsics)  # type: ignore[arg-type]
                scored = score_predictions(out, folder)["all"]
                k = "given" if intrinsics == "manifest" else "hidden"
                print(
                    f"| {name} | {folder.name} | {k} | {scored['angle_mean_deg']:.3f} "
                    f"| {scored['angle_median_deg']:.3f} | {seconds_per_photo(out):.3f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
