"""Cues to a photo's quarter-turn that need no classifier: do they tell the upright turn?

Run: ``python -m benchmarks.turn_cues --sets data/val_crops``. Every photo of each set is turned
by 0-3 quarter-turns (``numpy.rot90``, its ``K`` turned alike) and estimated as it is (``hybrid``,
no turn detection). Per turn, three numbers that could single out the upright one: the network's
weighted residual of its own least-squares problem, ``sum_i ||W_i (F_i^T u - f_i)||^2 /
sum_i ||W_i||^2`` at its answer ``u`` (a photo unlike its training data might fit worse); the
angle between the network's up and the hybrid's (the lines agree with an upright network?); and
the hybrid's pitch standard deviation. Prints, per cue, how often the upright turn has the lowest
value of the four (chance: 0.25) and how often it is lower than a wrong turn's (chance: 0.5).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import torch

from benchmarks.common import header, turned_photo
from uprightnet.data.images import load_image
from uprightnet.data.manifest import read_manifest, resolve_image_path
from uprightnet.geometry import frame_map_to_frames
from uprightnet.inference import Estimate, Estimator, EstimatorConfig

CUES = ("network residual", "network-to-hybrid angle", "hybrid pitch sigma")


def cues(est: Estimate) -> tuple[float, float, float]:
    """The three cues of one estimate made with ``return_maps=True``."""
    assert est.maps is not None and est.network_up is not None
    frames = frame_map_to_frames(torch.from_numpy(est.maps["frames"])).double()  # (H, W, 3, 3)
    layout = torch.from_numpy(est.maps["layout"]).double().movedim(0, -1)  # (H, W, 3)
    weights = torch.from_numpy(est.maps["weights"]).double().movedim(0, -1)  # (H, W, 3)
    u = torch.from_numpy(est.network_up).double()
    residual = weights * (torch.einsum("hwck,c->hwk", frames, u) - layout)
    fit = float((residual**2).sum() / (weights**2).sum())
    angle = math.degrees(math.acos(float(np.clip(est.up @ est.network_up, -1.0, 1.0))))
    return fit, angle, est.sigma_deg[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True)
    parser.add_argument("--checkpoint", default=None, help="the network (default: the shipped model)")
    parser.add_argument("--limit", type=int, default=None, help="at most this many photos per set")
    args = parser.parse_args()
    estimator = Estimator(EstimatorConfig(method="hybrid", model=args.checkpoint, detect_turns=False))
    print(header("quarter-turn cues without a classifier, hybrid, each set's K turned with the photo"))
    print("| set | n | cue | upright lowest of 4 | upright lower than a wrong turn |")
    print("|---|---|---|---|---|")
    for data in args.sets:
        folder = Path(data)
        _, entries = read_manifest(folder)
        values = []  # (photos, 4 turns, cues)
        for entry in entries[: args.limit]:
            loaded = load_image(resolve_image_path(folder, entry))
            row = []
            for turn in range(4):
                photo, K, _ = turned_photo(loaded.rgb, entry.K, turn)
                row.append(cues(estimator.estimate(photo, K=K, return_maps=True)))
            values.append(row)
        X = np.array(values)
        for c, name in enumerate(CUES):
            lowest = float((X[:, :, c].argmin(1) == 0).mean())
            pairwise = float((X[:, :1, c] < X[:, 1:, c]).mean())
            print(f"| {folder.name} | {len(X)} | {name} | {lowest:.2f} | {pairwise:.2f} |", flush=True)


if __name__ == "__main__":
    main()
