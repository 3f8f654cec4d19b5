"""Does the ground truth fit the photo's vertical lines? A check of a set's truth, not of a method.

Run: ``python -m benchmarks.truth_residuals --set ../shared/realdata/sunrgbd``.
For every photo the hybrid (with the set's ``K``) picks its vertical segments; this prints how far
their interpretation planes miss the truth's up vector and the estimate's (``asin |m . up|``,
degrees: the median, the length-weighted mean and the share within 0.5 deg). Segments of true
vertical 3D lines miss the true up by their detection noise alone (a few tenths of a degree at
this resolution), so a truth that misses most of them by degrees, where two angles fitted to
dozens of segments do not, is itself that far off.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from benchmarks.common import header
from uprightnet.data.manifest import read_manifest, resolve_image_path
from uprightnet.geometry import angular_error
from uprightnet.geometry.lines import segment_normals, segment_residuals
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.lines.detect import segment_lengths


def residuals_deg(segments: np.ndarray, K: np.ndarray, up: np.ndarray) -> np.ndarray:
    """``(N,)`` angles, degrees, between ``up`` and the interpretation planes of ``(N, 4)`` segments."""
    m = segment_normals(torch.from_numpy(segments).double(), torch.from_numpy(K).double())
    u = torch.from_numpy(up / np.linalg.norm(up)).double()
    sines = segment_residuals(m, u).abs().clamp(max=1.0).numpy()
    return np.degrees(np.arcsin(sines))  # type: ignore[no-any-return]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--set", required=True, help="a manifest folder with K and the true up")
    parser.add_argument("--limit", type=int, default=None)
    args = parser.parse_args()
    folder = Path(args.set)
    _, entries = read_manifest(folder)
    estimator = Estimator(EstimatorConfig(detect_turns=False))
    print(header(f"vertical segments against the truth and the hybrid's estimate, {folder.name}"))
    print("| photo | segments | error (deg) | truth: median / weighted mean / within 0.5 | estimate: same |")
    print("|---|---|---|---|---|")
    for entry in entries[: args.limit]:
        if entry.K is None or entry.up is None:
            continue
        K = np.asarray(entry.K, dtype=np.float64)
        est = estimator.estimate(resolve_image_path(folder, entry), K=K)
        segments = np.asarray(est.segments, dtype=np.float64)[np.asarray(est.vertical, dtype=bool)]
        if len(segments) == 0:
            print(f"| {entry.id} | 0 | | | |")
            continue
        lengths = segment_lengths(segments)
        cells = []
        for up in (np.asarray(entry.up, dtype=np.float64), est.up):
            r = residuals_deg(segments, K, up)
            cells.append(
                f"{np.median(r):.2f} / {np.sum(r * lengths) / lengths.sum():.2f} / {np.mean(r < 0.5):.2f}"
            )
        error = float(angular_error(torch.from_numpy(est.up), torch.tensor(entry.up, dtype=torch.float64)))
        print(f"| {entry.id} | {len(segments)} | {np.degrees(error):.2f} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
