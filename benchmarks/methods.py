"""Every method on every set, with and without ``K``: one command for the results tables.

Run: ``python -m benchmarks.methods --sets ../shared/realdata/{pano_crops_dev,yud_train,sunrgbd}
data/synth_test640 --out eval/methods``. For each set, method (``network``, ``lines``,
``hybrid``) and intrinsics (``manifest``, ``none``) it runs ``uprightnet evaluate`` (which resumes
an interrupted run and skips a finished one unless ``--force``), then prints one table: mean and
median angular error, AUC at 1/5/10 degrees, the share of answers flagged weak, the calibration
(errors within one and two predicted sigmas) and seconds per image.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from benchmarks.common import evaluated, seconds_per_photo
from uprightnet.methods import METHODS


def row(set_name: str, method: str, intrinsics: str, folder: Path) -> list[str]:
    metrics = json.loads((folder / "metrics.json").read_text())
    with (folder / "predictions.csv").open(newline="") as f:
        preds = list(csv.DictReader(f))
    weak = sum(p["weak"] == "1" for p in preds) / max(len(preds), 1)
    seconds = seconds_per_photo(folder)
    sources = sorted({p["focal_source"] for p in preds})
    out = []
    groups = ["all"] + [g for g in ("indoor", "outdoor") if g in metrics]
    for group in groups:
        m = metrics[group]
        cal = metrics.get("calibration") or {}
        nan = float("nan")
        within1 = f"{cal.get('pitch_within_1sigma', nan):.2f} / {cal.get('roll_within_1sigma', nan):.2f}"
        within2 = f"{cal.get('pitch_within_2sigma', nan):.2f} / {cal.get('roll_within_2sigma', nan):.2f}"
        name = set_name if group == "all" else f"{set_name} ({group})"
        out.append(
            f"| {name} | {method} | {intrinsics} ({'/'.join(sources)}) | {m['count']} | "
            f"{m['angle_mean_deg']:.2f} | {m['angle_median_deg']:.2f} | {m['auc@1']:.3f} | "
            f"{m['auc@5']:.3f} | {m['auc@10']:.3f} | {weak:.2f} | "
            f"{within1} | {within2} | "
            f"{seconds:.3f} |"
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True)
    parser.add_argument("--out", default="eval/methods")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    parser.add_argument("--intrinsics", nargs="+", default=["manifest", "none"], choices=("manifest", "none"))
    parser.add_argument("--force", action="store_true", help="re-run finished evaluations")
    parser.add_argument("--checkpoint", default=None, help="the network (default: the shipped model)")
    parser.add_argument(
        "--second-model", default=None, help="the second network ('none': one network; default: shipped)"
    )
    args = parser.parse_args()
    lines = [
        "| set | method | intrinsics (focal sources) | n | mean | median | AUC@1 | AUC@5 | AUC@10 | weak "
        "| within 1 sigma (pitch / roll) | within 2 sigma | s / image |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for data in args.sets:
        name = Path(data).name
        for method in args.methods:
            for intrinsics in args.intrinsics:
                options = ["--method", method, "--intrinsics", intrinsics]
                if args.checkpoint:
                    options += ["--checkpoint", args.checkpoint]
                if args.second_model:
                    options += ["--second-model", args.second_model]
                folder = evaluated(
                    data, Path(args.out) / name / f"{method}-{intrinsics}", options, args.force
                )
                lines += row(name, method, intrinsics, folder)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
