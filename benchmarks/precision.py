"""float32 against bfloat16, or this CPU against an AVX2-only one: the same estimates on the dev
sets, and what each costs.

Run: ``python -m benchmarks.precision --sets ../shared/realdata/{pano_crops_dev,yud_train,sunrgbd}
--out eval/precision [--methods network hybrid] [--intrinsics manifest] [--variants fp32 bf16]``.
For each set, method and variant it runs ``uprightnet evaluate --precision P`` (resumable; a
finished run is kept unless ``--force``), then prints the median error of each and the angle
between the first variant's up vectors and the second's, photo by photo (median, 95th percentile,
largest), with the CPU beside the seconds a photo. The variants: ``fp32``, ``bf16`` (on a CPU
without native bfloat16 emulated: about ten times slower) and ``fp32-avx2``, float32 with every
library held to its AVX2 kernels (:mod:`benchmarks.avx2_only`, ONNX Runtime included), so
``--variants fp32 fp32-avx2`` tells whether an AVX2-only CPU gives the same answers.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from benchmarks.common import evaluate_args, evaluated, header, seconds_per_photo
from uprightnet.evaluation.run import read_predictions
from uprightnet.geometry.angles import angular_error

VARIANTS = ("fp32", "bf16", "fp32-avx2")


def evaluated_as(variant: str, data: str, folder: Path, options: list[str], force: bool) -> Path:
    """``folder`` holding ``uprightnet evaluate`` of ``variant`` (see the module)."""
    precision, _, isa = variant.partition("-")
    options = [*options, "--precision", precision]
    if not isa:
        return evaluated(data, folder, options, force)
    if force or not (folder / "metrics.json").exists():
        cli = "import sys; from uprightnet.cli.main import main; sys.exit(main(sys.argv[1:]))"
        evaluate = evaluate_args(data, folder, options)
        command = [sys.executable, "-m", "benchmarks.avx2_only", sys.executable, "-c", cli, *evaluate]
        subprocess.run(command, check=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True)
    parser.add_argument("--out", default="eval/precision")
    parser.add_argument("--methods", nargs="+", default=["network", "hybrid"], choices=("network", "hybrid"))
    parser.add_argument("--intrinsics", nargs="+", default=["manifest"], choices=("manifest", "none"))
    parser.add_argument(
        "--variants",
        nargs=2,
        default=["fp32", "bf16"],
        choices=VARIANTS,
        help="the two to compare (default fp32 bf16)",
    )
    parser.add_argument("--force", action="store_true", help="re-run finished evaluations")
    args = parser.parse_args()
    first, second = args.variants
    print(header(f"{first} against {second} on the dev sets"))
    lines = [
        f"| set | method | intrinsics | n | median {first} | median {second} | {first} vs {second}: median "
        f"| p95 | max | s / photo {first} | s / photo {second} |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for data in args.sets:
        name = Path(data).name
        for method in args.methods:
            for intrinsics in args.intrinsics:
                folders = {
                    variant: evaluated_as(
                        variant,
                        data,
                        Path(args.out) / name / f"{method}-{intrinsics}-{variant}",
                        ["--method", method, "--intrinsics", intrinsics],
                        args.force,
                    )
                    for variant in (first, second)
                }
                ups = {p: read_predictions(f / "predictions.csv") for p, f in folders.items()}
                common = sorted(set(ups[first]) & set(ups[second]))
                a = np.stack([ups[first][k] for k in common])
                b = np.stack([ups[second][k] for k in common])
                diff = np.degrees(angular_error(a, b))
                medians = [
                    json.loads((folders[p] / "metrics.json").read_text())["all"]["angle_median_deg"]
                    for p in (first, second)
                ]
                lines.append(
                    f"| {name} | {method} | {intrinsics} | {len(common)} "
                    f"| {medians[0]:.3f} | {medians[1]:.3f} | {np.median(diff):.3f} "
                    f"| {np.percentile(diff, 95):.3f} | {diff.max():.3f} "
                    f"| {seconds_per_photo(folders[first]):.3f} | {seconds_per_photo(folders[second]):.3f} |"
                )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
