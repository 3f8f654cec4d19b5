"""How far off may the network be? The line fit with a prior a known angle from the truth.

Run: ``python -m benchmarks.prior_error --sets ../shared/realdata/yud_train data/synth_test640``.
For every photo of each set (with its ``K``), the segments the hybrid finds are fitted with a prior
that is the true up vector turned by ``--offsets`` degrees about a random axis (seeded per photo
and offset), once as the hybrid does (with the far search, ``LineConfig.far_from_prior_deg``) and
once without it, so the gates alone decide. Prints the error's mean / median and the shares over 5
and 30 degrees: how the estimate degrades as its prior does, without a network in the loop.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from benchmarks.common import header
from uprightnet.data.images import load_image
from uprightnet.data.manifest import read_manifest, resolve_image_path
from uprightnet.geometry import angular_error
from uprightnet.inference import EstimatorConfig
from uprightnet.lines.detect import detect_segments
from uprightnet.lines.fit import fit_up


def turned(up: np.ndarray, degrees: float, rng: np.random.Generator) -> np.ndarray:
    """``up`` turned by ``degrees`` about a random axis orthogonal to it."""
    axis = rng.normal(size=3)
    axis -= (axis @ up) * up
    axis /= np.linalg.norm(axis)
    t = math.radians(degrees)
    return math.cos(t) * up + math.sin(t) * axis  # type: ignore[no-any-return]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True, help="manifest folders with K and the true up")
    parser.add_argument("--offsets", nargs="+", type=float, default=[5.0, 15.0, 25.0, 35.0, 45.0])
    parser.add_argument("--limit", type=int, default=None)
    args = parser.parse_args()
    estimator = EstimatorConfig()
    configs = {"hybrid": estimator.lines, "gates only": replace(estimator.lines, far_from_prior_deg=None)}
    print(header("the line fit against the prior's error"))
    print("| set | prior off (deg) | " + " | ".join(f"{n}: mean / median / >5 / >30" for n in configs) + " |")
    print("|---|---|" + "---|" * len(configs))
    for folder in map(Path, args.sets):
        _, entries = read_manifest(folder)
        photos = []
        for entry in entries[: args.limit]:
            if entry.K is None or entry.up is None:
                continue
            rgb = load_image(resolve_image_path(folder, entry)).rgb
            segments = detect_segments(rgb, scale=estimator.lsd_scale, strips=estimator.lsd_strips)
            up = np.asarray(entry.up, dtype=np.float64)
            photos.append(
                (segments, np.asarray(entry.K, dtype=np.float64), rgb.shape[1::-1], up / np.linalg.norm(up))
            )
        for offset in args.offsets:
            cells = []
            for config in configs.values():
                errors = []
                for i, (segments, K, size, up) in enumerate(photos):
                    prior = turned(up, offset, np.random.default_rng([i, int(offset * 10)]))
                    fit, _ = fit_up(segments, K, size, prior, estimator.prior_sigma_deg, config)
                    errors.append(math.degrees(float(angular_error(fit.up, torch.from_numpy(up)))))
                e = np.array(errors)
                cells.append(
                    f"{e.mean():.2f} / {np.median(e):.2f} / {np.mean(e > 5):.0%} / {np.mean(e > 30):.0%}"
                )
            print(f"| {folder.name} ({len(photos)}) | {offset:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
