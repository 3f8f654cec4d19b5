"""float32 against bfloat16: the same estimates on the dev sets, and what each costs.

Run: ``python -m benchmarks.precision --sets ../shared/realdata/{pano_crops_dev,yud_train,sunrgbd}
--out eval/precision [--methods network hybrid] [--intrinsics manifest]``. For each set, method and
precision (``fp32``, ``bf16``) it runs ``uprightnet evaluate --precision P`` (resumable; a finished
run is kept unless ``--force``), then prints the median error of each and the angle between the two
precisions' up vectors photo by photo (median, 95th percentile, largest), with the CPU beside the
seconds a photo. bfloat16 on a CPU without native bfloat16 is emulated: about ten times slower.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import evaluated, header, seconds_per_photo
from uprightnet.evaluation.run import read_predictions

PRECISIONS = ("fp32", "bf16")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True)
    parser.add_argument("--out", default="eval/precision")
    parser.add_argument("--methods", nargs="+", default=["network", "hybrid"], choices=("network", "hybrid"))
    parser.add_argument("--intrinsics", nargs="+", default=["manifest"], choices=("manifest", "none"))
    parser.add_argument("--force", action="store_true", help="re-run finished evaluations")
    args = parser.parse_args()
    print(header("float32 against bfloat16 on the dev sets"))
    lines = [
        "| set | method | intrinsics | n | median fp32 | median bf16 | fp32 vs bf16: median | p95 | max "
        "| s / photo fp32 | s / photo bf16 |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for data in args.sets:
        name = Path(data).name
        for method in args.methods:
            for intrinsics in args.intrinsics:
                folders = {
                    precision: evaluated(
                        data,
                        Path(args.out) / name / f"{method}-{intrinsics}-{precision}",
                        ["--method", method, "--intrinsics", intrinsics, "--precision", precision],
                        args.force,
                    )
                    for precision in PRECISIONS
                }
                ups = {p: read_predictions(f / "predictions.csv") for p, f in folders.items()}
                common = sorted(set(ups["fp32"]) & set(ups["bf16"]))
                a = np.stack([ups["fp32"][k] for k in common])
                b = np.stack([ups["bf16"][k] for k in common])
                diff = np.degrees(np.arccos(np.clip((a * b).sum(-1), -1.0, 1.0)))
                medians = [
                    json.loads((folders[p] / "metrics.json").read_text())["all"]["angle_median_deg"]
                    for p in PRECISIONS
                ]
                lines.append(
                    f"| {name} | {method} | {intrinsics} | {len(common)} "
                    f"| {medians[0]:.3f} | {medians[1]:.3f} | {np.median(diff):.3f} "
                    f"| {np.percentile(diff, 95):.3f} | {diff.max():.3f} "
                    f"| {seconds_per_photo(folders['fp32']):.3f} | {seconds_per_photo(folders['bf16']):.3f} |"
                )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
