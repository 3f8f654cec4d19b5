"""The default estimate beside settings tried in its place, scored on sets with and without ``K``.

Run: ``python -m benchmarks.settings --sets data/val_crops --try lsd_scale=0.7 lsd_scale=0.6
[--intrinsics manifest none] --out eval/settings``. Each ``--try`` is one
:class:`~uprightnet.inference.EstimatorConfig` field set to a value (a number, ``true``/``false`` or
``none``; a dotted name sets a field of a nested config, ``focal.steps=8``; several comma-separated
fields make one candidate: ``lsd_scale=0.6,lines_max_pixels=none``).
Every candidate and the default are run by :func:`uprightnet.evaluation.run.predict_set` (the
predictions kept under ``OUT/NAME/SET-INTRINSICS``, so a run resumes) and scored; prints, per set and
``K`` given or hidden, the mean and median angular error (degrees), with ``K`` hidden the median
error of the focal length used (``|log f / f_true|``), the share of photos more than 5 deg off,
the calibration (pitch / roll errors within one and two predicted sigmas), and the seconds per photo
(the evaluation's own timing, one process, one thread). Where ``method=network`` is one of the
candidates, the last column counts the photos on which each setting is more than 3 deg further
from the truth than the network alone (issue 39's measure).
"""

from __future__ import annotations

import argparse
import csv
import math
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import angles_by_id, errors_by_id, header, seconds_per_photo, worse_than
from uprightnet.data.manifest import read_manifest
from uprightnet.evaluation.run import calibration, matched_errors, predict_set, score_errors
from uprightnet.inference import Estimator, EstimatorConfig


def _value(text: str) -> Any:
    lowered = text.lower()
    if lowered in ("none", "null"):
        return None
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return int(text) if text.lstrip("-").isdigit() else float(text)
    except ValueError:
        return text


def parse_candidate(text: str) -> EstimatorConfig:
    """``"a=1,b=none,focal.steps=8"`` -> the default :class:`EstimatorConfig` with those fields
    set (a dotted name: a field of one of its nested configs, ``lines`` or ``focal``)."""
    config = EstimatorConfig()
    names = {f.name for f in fields(EstimatorConfig)}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        outer, _, inner = name.partition(".")
        nested: Any = getattr(config, outer, None) if inner else None
        known = outer in names and (not inner or inner in {f.name for f in fields(nested)})
        if not sep or not known:
            raise SystemExit(f"--try {text!r}: expected FIELD=VALUE with a field of EstimatorConfig")
        changes: dict[str, Any] = {
            outer: replace(nested, **{inner: _value(value)}) if inner else _value(value)
        }
        config = replace(config, **changes)
    return config


def median_focal_error(predictions: Path, folder: Path) -> float:
    """The median of ``|log(f / f_true)|`` over a predictions file's photos (their manifest's ``K``)."""
    _, entries = read_manifest(folder)
    truth = {e.id: float(e.K[0][0]) for e in entries}
    with predictions.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return float(np.median([abs(math.log(float(r["focal_px"]) / truth[r["id"]])) for r in rows]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True, help="folders in the manifest format")
    parser.add_argument("--try", dest="tries", nargs="+", required=True, help="FIELD=VALUE[,FIELD=VALUE]")
    parser.add_argument("--intrinsics", nargs="+", choices=("manifest", "none"), default=["manifest", "none"])
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    candidates = {"default": EstimatorConfig()} | {t: parse_candidate(t) for t in args.tries}
    print(header("the default beside other settings"))
    print(
        "| setting | set | K | mean | median | > 5 deg | within 1 sigma | within 2 sigma "
        "| focal error (median abs log) | s / photo | > network + 3 deg |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    outputs: dict[tuple[str, str, str], Path] = {}
    for name, config in candidates.items():
        estimator = Estimator(config)
        for folder in map(Path, args.sets):
            for intrinsics in args.intrinsics:
                out = args.out / name.replace("/", "_") / f"{folder.name}-{intrinsics}" / "predictions.csv"
                if not out.exists():
                    predict_set(estimator, folder, out, intrinsics=intrinsics)  # type: ignore[arg-type]
                outputs[name, folder.name, intrinsics] = out
    for folder in map(Path, args.sets):
        for intrinsics in args.intrinsics:
            reference = outputs.get(("method=network", folder.name, intrinsics))
            ref = None if reference is None else errors_by_id(reference, folder)
            for name in candidates:
                out = outputs[name, folder.name, intrinsics]
                scored, total, errors = matched_errors(out, folder)
                m = score_errors(folder.name, scored, total, errors)["all"]
                cal = calibration(out, scored, errors) or {}
                nan = float("nan")
                within = [
                    " / ".join(f"{cal.get(f'{a}_within_{n}sigma', nan):.2f}" for a in ("pitch", "roll"))
                    for n in (1, 2)
                ]
                over = float(np.mean(errors["angle"] > 5.0)) if len(scored) else nan
                worse = "-"
                if ref is not None:
                    worse = str(len(worse_than(angles_by_id(scored, errors), ref)))
                k = "given" if intrinsics == "manifest" else "hidden"
                focal = "-" if intrinsics == "manifest" else f"{median_focal_error(out, folder):.4f}"
                seconds = seconds_per_photo(out.parent)
                print(
                    f"| {name} | {folder.name} | {k} | {m['angle_mean_deg']:.3f} "
                    f"| {m['angle_median_deg']:.3f} | {over:.3f} | {within[0]} | {within[1]} | {focal} "
                    f"| {seconds:.3f} | {worse} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
