"""The paper's comparisons on our data: learned baselines and ablations at one budget, side by side.

Run: ``python -m benchmarks.ablations --train --sets ../shared/realdata/{pano_crops_dev,yud_train,sunrgbd}
data/synth_test640 [--variants uprightnet regression ...] [--data.train=... overrides]``.

Every variant is ``configs/compare.yaml`` plus its overrides (:data:`VARIANTS`), trained by
``uprightnet train`` into ``runs/compare/NAME`` (``--train``; an interrupted run resumes, a finished
one is kept), then its ``best.pt`` (``last.pt`` without validation) is scored by
``uprightnet evaluate --method network`` on every set (and, for the line-refinement rows,
``--method hybrid``), with the set's ``K``. Prints one table per
set in the paper's layout (angular, pitch and roll error, mean and median, degrees) with AUC at
1/5/10 deg and seconds per image. Variants not trained yet are listed as such.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

VARIANTS: dict[str, list[str]] = {
    "uprightnet": [],
    "regression": ["model.head=regression"],
    "deephorizon": ["model.head=deephorizon"],
    "holdgeoffroy": ["model.head=holdgeoffroy"],
    "no-weights": ["model.predict_weights=false"],
    "no-orientation-loss": ["loss.pose=0"],
    "no-camera-frame-loss": ["loss.camera_frame=0"],
    "no-layout-loss": ["loss.layout=0"],
    "rep-n": ["model.representation=n"],
    "rep-t": ["model.representation=t"],
    "rep-b": ["model.representation=b"],
    "rep-nt": ["model.representation=nt"],
    "rep-nb": ["model.representation=nb"],
    "rep-tb": ["model.representation=tb"],
    "from-scratch": ["model.pretrained=false"],
    "resnet18-scratch": ["model.encoder=resnet18", "model.pretrained=false"],
    "ray-input": ["model.ray_input=true"],
    # the rooms alone, 8 times over: as many images an epoch as the mixed data (2736), so the same
    # 684 steps, learning-rate schedule and validations
    "synthetic-only": ["data.train=" + "+".join(["data/synth_train"] * 8)],
    # half rooms (4 times over), half panorama crops, 2736 images an epoch as in the base
    "half-synthetic": [
        "data.train=" + "+".join(["data/synth_train"] * 4) + "+panos:../shared/realdata/panos_train",
        "data.pano_length=1368",
    ],
    "uprightnet-seed1": ["seed=1"],
}
"""Name -> overrides of ``configs/compare.yaml`` (``uprightnet-seed1``: the UprightNet run again
with another seed, to tell a difference from seed noise). Every variant trains for the same 684
steps of 8 images (2 epochs of the mixed data)."""
REFINED = ("uprightnet", "regression", "deephorizon", "holdgeoffroy")
"""Variants also scored with the line refinement (``--method hybrid``, the network as the prior)."""


def run(argv: list[str], quiet: bool = False) -> int:
    """``uprightnet ARGV`` in a subprocess (its own table on stdout hidden when ``quiet``)."""
    out = subprocess.DEVNULL if quiet else None
    return subprocess.run(
        [sys.executable, "-m", "uprightnet.cli.main", *argv], check=False, stdout=out
    ).returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--train", action="store_true", help="train (or resume) the variants first")
    parser.add_argument("--runs", default="runs/compare", help="run folders go here")
    parser.add_argument("--out", default="eval/compare", help="evaluations go here")
    parser.add_argument("overrides", nargs="*", help="KEY=VALUE for every variant (e.g. data.train=...)")
    args = parser.parse_args()
    for name in args.variants:
        out = Path(args.runs) / name
        if args.train:
            argv = [
                "train",
                "configs/compare.yaml",
                *VARIANTS[name],
                *args.overrides,
                f"out={out}",
                "progress=false",
            ]
            if run(argv) != 0:
                print(f"# {name}: training failed", file=sys.stderr)
    for data in args.sets:
        set_name = Path(data).name
        print(f"\n### {set_name}\n")
        print(
            "| method | mean | median | pitch mean | pitch median | roll mean | roll median "
            "| AUC@1 | AUC@5 | AUC@10 | s / image |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for name in args.variants:
            checkpoint = Path(args.runs) / name / "best.pt"
            if not checkpoint.exists():  # a run without validation keeps only its last state
                checkpoint = checkpoint.with_name("last.pt")
            if not checkpoint.exists():
                print(f"| {name} | not trained | | | | | | | | | |")
                continue
            for method in ("network", "hybrid") if name in REFINED else ("network",):
                folder = Path(args.out) / set_name / f"{name}-{method}"
                if not (folder / "metrics.json").exists():
                    argv = ["evaluate", "--data", data, "--method", method, "--checkpoint", str(checkpoint)]
                    if run([*argv, "--out", str(folder), "--no-progress"], quiet=True) != 0:
                        print(f"| {name} ({method}) | failed | | | | | | | | | |")
                        continue
                m = json.loads((folder / "metrics.json").read_text())["all"]
                with (folder / "predictions.csv").open(newline="") as f:
                    times = [float(r["seconds"]) for r in csv.DictReader(f)]
                seconds = sum(times) / max(len(times), 1)
                label = name if method == "network" else f"{name} + lines"
                print(
                    f"| {label} | {m['angle_mean_deg']:.2f} | {m['angle_median_deg']:.2f} | "
                    f"{m['pitch_mean_deg']:.2f} | {m['pitch_median_deg']:.2f} | {m['roll_mean_deg']:.2f} | "
                    f"{m['roll_median_deg']:.2f} | {m['auc@1']:.3f} | {m['auc@5']:.3f} | {m['auc@10']:.3f} | "
                    f"{seconds:.3f} |"
                )


if __name__ == "__main__":
    main()
