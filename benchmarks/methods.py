"""Every method on every set, with and without ``K``: one command for the results tables.

Run: ``python -m benchmarks.methods --sets ../shared/realdata/{pano_crops_dev,yud_train,sunrgbd}
data/synth_test640 --out eval/methods``. For each set, method (``network``, ``lines``,
``hybrid``) and intrinsics (``manifest``, ``none``) it runs ``uprightnet evaluate`` (which resumes
an interrupted run and skips a finished one unless ``--force``), then prints one table: mean and
median angular error, the share of photos more than 5 degrees off, AUC at 1/5/10 degrees, the
share of answers flagged weak, the calibration (errors within one and two predicted sigmas) and
seconds per image. Where both ``network`` and ``hybrid`` ran, a second table counts the photos on
which the hybrid is more than 3 degrees further from the truth than the network alone. With
``--evidence``, a third splits each method's errors by how much line evidence a photo has: the
total length of its line segments (found as the estimator finds them) in image diagonals, below
or at least ``--few-lines``. With ``--oracle``, a fourth takes per photo the answer of whichever
method ran is nearest the truth: a bound that no rule choosing among those answers can pass.
With ``--by-flag``, a fifth splits each method's errors into its strong and its weak answers
(the ``weak`` flag a user sees).
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from benchmarks.common import errors_by_id, evaluated, photo_segments, seconds_per_photo, worse_than
from uprightnet.methods import METHODS


def line_evidence(data: str) -> dict[str, float]:
    """Each photo's total segment length in image diagonals, by id (:func:`photo_segments`)."""
    from uprightnet.data.manifest import read_manifest, resolve_image_path

    out = {}
    for entry in read_manifest(data)[1]:
        seg, w, h = photo_segments(resolve_image_path(data, entry))
        length = float(np.linalg.norm(seg[:, 2:4] - seg[:, :2], axis=-1).sum()) if len(seg) else 0.0
        out[entry.id] = length / float(np.hypot(w, h))
    return out


def summary(errs: list[float]) -> str:
    """``n``, mean, median and share over 5 degrees of a list of errors, as table cells."""
    if not errs:
        return "0 | - | - | -"
    a = np.array(errs)
    return f"{len(a)} | {a.mean():.2f} | {np.median(a):.2f} | {(a > 5).mean():.3f}"


def weak_ids(predictions: Path) -> set[str]:
    """The ids of the answers flagged weak in a ``predictions.csv``."""
    with predictions.open(newline="") as f:
        return {p["id"] for p in csv.DictReader(f) if p["weak"] == "1"}


def oracle(errors: list[dict[str, float]]) -> list[float]:
    """Per photo (by id, those every method answered), the least of the methods' errors."""
    ids = set.intersection(*(set(e) for e in errors))
    return [min(e[k] for e in errors) for k in sorted(ids)]


def row(
    set_name: str, method: str, intrinsics: str, folder: Path, errs: dict[str, float], weak: set[str]
) -> list[str]:
    metrics = json.loads((folder / "metrics.json").read_text())
    with (folder / "predictions.csv").open(newline="") as f:
        preds = list(csv.DictReader(f))
    weak_share = len(weak) / max(len(preds), 1)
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
        over5 = f"{np.mean(np.array(list(errs.values())) > 5):.3f}" if group == "all" and errs else "-"
        out.append(
            f"| {name} | {method} | {intrinsics} ({'/'.join(sources)}) | {m['count']} | "
            f"{m['angle_mean_deg']:.2f} | {m['angle_median_deg']:.2f} | {over5} | {m['auc@1']:.3f} | "
            f"{m['auc@5']:.3f} | {m['auc@10']:.3f} | {weak_share:.2f} | "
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
    parser.add_argument("--evidence", action="store_true", help="also split the errors by line evidence")
    parser.add_argument(
        "--few-lines",
        type=float,
        default=3.0,
        help="photos with less segment length (diagonals) have few lines",
    )
    parser.add_argument(
        "--oracle", action="store_true", help="also the best of the methods' answers, photo by photo"
    )
    parser.add_argument("--by-flag", action="store_true", help="also the strong and weak answers apart")
    args = parser.parse_args()
    lines = [
        "| set | method | intrinsics (focal sources) | n | mean | median | > 5 deg | AUC@1 | AUC@5 | AUC@10 "
        "| weak | within 1 sigma (pitch / roll) | within 2 sigma | s / image |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    errors: dict[tuple[str, str, str], dict[str, float]] = {}
    flagged: dict[tuple[str, str, str], set[str]] = {}  # the ids of the weak answers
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
                errors[data, method, intrinsics] = errs = errors_by_id(folder / "predictions.csv", data)
                flagged[data, method, intrinsics] = weak = weak_ids(folder / "predictions.csv")
                lines += row(name, method, intrinsics, folder, errs, weak)
    print("\n".join(lines))
    pairs = [(d, i) for d in args.sets for i in args.intrinsics if {"network", "hybrid"} <= set(args.methods)]
    if pairs:
        print("\n| set | intrinsics | n | hybrid more than 3 deg further from the truth than the network |")
        print("|---|---|---|---|")
        for data, intrinsics in pairs:
            hybrid, network = errors[data, "hybrid", intrinsics], errors[data, "network", intrinsics]
            worse = worse_than(hybrid, network)
            share = len(worse) / max(len(hybrid), 1)
            counted = f"{len(worse)} ({share:.3f}) {' '.join(worse)}"
            print(f"| {Path(data).name} | {intrinsics} | {len(hybrid)} | {counted} |")
    if args.evidence:
        print(
            f"\n| set | method | intrinsics | few lines (< {args.few_lines:g} diagonals): n | mean | median "
            "| > 5 deg | the rest: n | mean | median | > 5 deg |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for data in args.sets:
            evidence = line_evidence(data)
            for (d, method, intrinsics), errs in errors.items():
                if d != data:
                    continue
                few = [e for k, e in errs.items() if evidence[k] < args.few_lines]
                rest = [e for k, e in errs.items() if evidence[k] >= args.few_lines]
                print(f"| {Path(data).name} | {method} | {intrinsics} | {summary(few)} | {summary(rest)} |")
    if args.by_flag:
        print(
            "\n| set | method | intrinsics | strong: n | mean | median | > 5 deg "
            "| weak: n | mean | median | > 5 deg |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for (data, method, intrinsics), errs in errors.items():
            weak = flagged[data, method, intrinsics]
            strong = [e for k, e in errs.items() if k not in weak]
            weak_errs = [e for k, e in errs.items() if k in weak]
            print(
                f"| {Path(data).name} | {method} | {intrinsics} | {summary(strong)} | {summary(weak_errs)} |"
            )
    if args.oracle:
        print(
            f"\n| set | intrinsics | the nearest of ({', '.join(args.methods)}) per photo: n | mean | median "
            "| > 5 deg |"
        )
        print("|---|---|---|---|---|---|")
        for data in args.sets:
            for intrinsics in args.intrinsics:
                best = oracle([errors[data, method, intrinsics] for method in args.methods])
                print(f"| {Path(data).name} | {intrinsics} | {summary(best)} |")


if __name__ == "__main__":
    main()
