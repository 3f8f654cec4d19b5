"""The quarter-turn stage's time on upright photos: how often the classifier asks more squares.

Run: ``python -m benchmarks.orientation_speed --set ../shared/realdata/upright_photos:val
[--count 60] [--against FILE WEIGHT THRESHOLD]``. Estimates the first ``--count`` photos of the set
(strict: an upright-photos set's ambiguous ones left out; a nominal 60 deg field of view) with the
default estimator and, interleaved photo by photo, with ``--against``'s classifier at its own
weight and threshold, and prints the mean and median of the estimate's ``orientation`` timing: the
centre square's four looks, and the two more squares' eight where the centre leaves doubt.
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks.common import header, photo_set
from uprightnet.data.images import load_image
from uprightnet.inference import Estimator, EstimatorConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--set", required=True)
    parser.add_argument("--count", type=int, default=60)
    parser.add_argument("--against", nargs=3, metavar=("FILE", "WEIGHT", "THRESHOLD"), default=None)
    args = parser.parse_args()
    photos = photo_set(args.set)
    paths = [p for p, keep in zip(photos.paths, photos.strict, strict=True) if keep][: args.count]
    images = [load_image(p).rgb for p in paths]
    estimators = {"default": Estimator(EstimatorConfig())}
    if args.against:
        path, weight, threshold = args.against[0], float(args.against[1]), float(args.against[2])
        config = EstimatorConfig(
            orientation_model=path,
            classifier_turn_weight=weight,
            turn_threshold=threshold,
            turn_sure=threshold,
        )
        estimators[path] = Estimator(config)
    for estimator in estimators.values():
        estimator.estimate(images[0], fov_deg=60.0)  # warm-up: networks loaded, ONNX exported
    times: dict[str, list[float]] = {name: [] for name in estimators}
    for image in images:
        for name, estimator in estimators.items():
            times[name].append(estimator.estimate(image, fov_deg=60.0).timings["orientation"] * 1000)
    print(header(f"the quarter-turn stage on {len(images)} upright photos of {photos.name}"))
    print("| classifier | mean ms | median ms |")
    print("|---|---|---|")
    for name, values in times.items():
        print(f"| {name} | {np.mean(values):.1f} | {np.median(values):.1f} |")


if __name__ == "__main__":
    main()
