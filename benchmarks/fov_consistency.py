"""Does the network's answer depend on the field of view? The same view cut at several FoVs.

Run: ``python -m benchmarks.fov_consistency --panos ../shared/realdata/panos_dev [--checkpoint C]``.
For ``--views`` random rotations of each panorama (pitch within 30, roll within 20 degrees) it cuts
640x480 crops at horizontal FoVs of 50, 70 and 90 degrees (same rotation, so the same up vector),
runs the network alone on each and prints the median spread (max - min) of the predicted pitch
and roll across the FoVs, and the mean error at each FoV. A camera-aware network has no spread.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from benchmarks.common import header
from uprightnet.data.manifest import read_manifest_raw
from uprightnet.data.panorama import crop_panorama, crop_rotation
from uprightnet.evaluation.metrics import errors_deg
from uprightnet.geometry import centred_intrinsics, focal_for_fov
from uprightnet.inference import Estimator, EstimatorConfig

FOVS = (50.0, 70.0, 90.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--panos", required=True)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--views", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(header(f"FoV consistency of {args.checkpoint or 'the shipped model'}"))
    from pathlib import Path

    from PIL import Image

    folder = Path(args.panos)
    panos = read_manifest_raw(folder)["entries"]
    est = Estimator(EstimatorConfig(method="network", model=args.checkpoint))
    rng = np.random.default_rng(args.seed)
    spreads: list[np.ndarray] = []
    errors: dict[float, list[float]] = {f: [] for f in FOVS}
    for p in panos:
        pano = np.asarray(Image.open(folder / p["image"]).convert("RGB"))
        up_pano = np.asarray(p["up_pano"], dtype=np.float64)
        for _ in range(args.views):
            yaw = rng.uniform(-math.pi, math.pi)
            pitch, roll = math.radians(rng.uniform(-30, 30)), math.radians(rng.uniform(-20, 20))
            R = crop_rotation(yaw, pitch, roll)
            truth = R.T @ (up_pano / np.linalg.norm(up_pano))
            angles = []
            for fov in FOVS:
                K = centred_intrinsics(focal_for_fov(math.radians(fov), 640), 640, 480).numpy()
                e = est.estimate(crop_panorama(pano, K, R, (640, 480)))
                angles.append((e.pitch_deg, e.roll_deg))
                errors[fov].append(float(errors_deg(e.up[None], truth[None])["angle"][0]))
            a = np.array(angles)
            spreads.append(a.max(0) - a.min(0))
    s = np.array(spreads)
    print(
        f"median spread across FoVs {FOVS}: "
        f"pitch {np.median(s[:, 0]):.2f} deg, roll {np.median(s[:, 1]):.2f} deg"
    )
    for fov in FOVS:
        print(f"hfov {fov:.0f}: mean angular error {np.mean(errors[fov]):.2f} deg (n={len(errors[fov])})")


if __name__ == "__main__":
    main()
