"""The hybrid with parts of its line fit switched off, side by side (an ablation of the line fit).

Run: ``python -m benchmarks.line_fit --sets data/val_crops ../shared/realdata/pano_crops_dev``.
Every photo of each set (with its ``K``) is estimated by the default hybrid and by variants of it
(:data:`VARIANTS`: ``LineConfig`` overrides) through the same :class:`~uprightnet.inference.Estimator`
path; prints the angular error's mean / median per set and variant, and how many photos each
variant makes better or worse than the default by more than 0.05 deg.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import header
from uprightnet.data.manifest import read_manifest, resolve_image_path
from uprightnet.geometry import angular_error
from uprightnet.inference import Estimator, EstimatorConfig

VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "no far search": {"far_from_prior_deg": None},
    "no vanishing-point check": {"vanishing_check_sigmas": None},
    "neither": {"far_from_prior_deg": None, "vanishing_check_sigmas": None},
}


def errors(folder: Path, overrides: dict[str, Any]) -> list[float]:
    """Angular errors (degrees) of the hybrid with ``LineConfig`` ``overrides`` on one set, in order."""
    _, entries = read_manifest(folder)
    entries = [e for e in entries if e.K is not None and e.up is not None]
    base = EstimatorConfig()
    estimator = Estimator(replace(base, lines=replace(base.lines, **overrides)))
    out = []
    for entry in entries:
        est = estimator.estimate(resolve_image_path(folder, entry), K=np.asarray(entry.K, dtype=np.float64))
        truth = torch.tensor(entry.up, dtype=torch.float64)
        out.append(math.degrees(float(angular_error(torch.from_numpy(est.up), truth))))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True, help="manifest folders with K and the true up")
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    args = parser.parse_args()
    names = ["default"] + [v for v in args.variants if v != "default"]
    print(header("the hybrid's line fit, parts switched off (with K)"))
    print("| set | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for folder in map(Path, args.sets):
        runs = {name: np.array(errors(folder, VARIANTS[name])) for name in names}
        cells = []
        for name in names:
            e = runs[name]
            cell = f"{e.mean():.2f} / {np.median(e):.2f}"
            if name != "default":
                d = e - runs["default"]
                cell += f" ({int((d < -0.05).sum())} better, {int((d > 0.05).sum())} worse)"
            cells.append(cell)
        print(f"| {folder.name} ({len(runs['default'])}) | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
