"""Our methods against ``lu-vp-detect`` (Lu et al., WACV 2017) on one set, with the same ``K``.

Run: ``python -m benchmarks.peer --data ../shared/realdata/pano_crops_dev``
(``--intrinsics none``, ``--method hybrid``). Needs the optional peer: ``pip install lu-vp-detect
opencv-contrib-python==4.14.0.94`` (lu-vp-detect 1.0.4 parses LSD's output in the OpenCV 4 way and
breaks on OpenCV 5; install it in its own virtual environment, since its OpenCV hides ours).

Both methods see the same images and the same intrinsics: the manifest's ``K``, or with
``--intrinsics none`` none at all (ours then uses EXIF or estimates the focal length; the peer,
which cannot, gets the focal length of our default field of view). The peer's up vector is its
vertical vanishing direction, signed to the level camera's side; where it fails (it raises on
images with too few lines) it is scored as a level camera, and the count is printed. Prints each
method's mean and median angular error (degrees), the share of errors over 5 degrees, seconds
per image, and the ratios peer / ours.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from benchmarks.common import header
from uprightnet.data.images import load_image
from uprightnet.data.manifest import read_manifest, resolve_image_path
from uprightnet.evaluation.metrics import errors_deg
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.lines.focal import focal_from_fov


def peer_up(rgb: np.ndarray, K: np.ndarray | None, fov_deg: float) -> np.ndarray:
    """The up vector of lu-vp-detect's vertical vanishing point (its third VP); without ``K``, the
    focal length of ``fov_deg`` across the long side (as our estimator's default)."""
    from lu_vp_detect import VPDetection

    h, w = rgb.shape[:2]
    if K is None:
        f, pp = focal_from_fov(fov_deg, w, h), np.array([w / 2, h / 2])
    else:
        f, pp = float(K[0, 0]), np.array([K[0, 2], K[1, 2]])
    detector = VPDetection(length_thresh=30, principal_point=pp, focal_length=f, seed=0)
    vps = detector.find_vps(np.ascontiguousarray(rgb[..., ::-1]))  # it expects OpenCV's BGR
    up = np.asarray(vps[2], dtype=np.float64)
    up = up / np.linalg.norm(up)
    return -up if up[1] > 0 else up


def save_predictions(folder: Path, ids: list[str], ups: list[np.ndarray]) -> None:
    """The peer's answers as a ``predictions.csv`` that ``uprightnet evaluate --score-only`` reads."""
    import csv

    from uprightnet.data.manifest import pitch_roll_deg
    from uprightnet.evaluation.run import COLUMNS

    folder.mkdir(parents=True, exist_ok=True)
    with (folder / "predictions.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        for image_id, up in zip(ids, ups, strict=True):
            pitch, roll = pitch_roll_deg(up)
            writer.writerow([image_id, f"{pitch:.6f}", f"{roll:.6f}", *(f"{v:.8f}" for v in up)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", required=True)
    parser.add_argument("--intrinsics", choices=("manifest", "none"), default="manifest")
    parser.add_argument("--method", choices=("network", "lines", "hybrid"), default="hybrid")
    parser.add_argument("--limit", type=int, default=None, help="only the first N images")
    parser.add_argument(
        "--save",
        default=None,
        metavar="DIR",
        help="write the peer's predictions.csv here (for scoring and CDFs)",
    )
    args = parser.parse_args()
    print(header(f"{args.method} vs lu-vp-detect on {Path(args.data).name}, intrinsics {args.intrinsics}"))
    _, entries = read_manifest(args.data)
    entries = entries[: args.limit]
    estimator = Estimator(EstimatorConfig(method=args.method))
    ours, theirs, truth = [], [], []
    t_ours = t_theirs = 0.0
    peer_failed = 0
    for e in entries:
        path = resolve_image_path(args.data, e)
        K = e.K if args.intrinsics == "manifest" else None
        start = time.perf_counter()
        ours.append(estimator.estimate(path, K=K).up)
        t_ours += time.perf_counter() - start
        rgb = load_image(path).rgb
        start = time.perf_counter()
        try:
            theirs.append(peer_up(rgb, K, estimator.config.default_fov_deg))
        except (ValueError, IndexError, np.linalg.LinAlgError):  # it fails on images with few lines
            theirs.append(np.array([0.0, -1.0, 0.0]))
            peer_failed += 1
        t_theirs += time.perf_counter() - start
        truth.append(e.up)
    gt = np.stack(truth)
    if args.save:
        save_predictions(Path(args.save), [e.id for e in entries], theirs)
    rows = []
    for name, pred, seconds in (("ours", ours, t_ours), ("lu-vp-detect", theirs, t_theirs)):
        err = errors_deg(np.stack(pred), gt)["angle"]
        rows.append((name, err.mean(), np.median(err), (err > 5).mean(), seconds / len(entries)))
    print("| method | n | mean | median | > 5 deg | s / image |")
    print("|---|---|---|---|---|---|")
    for name, mean, median, tail, sec in rows:
        label = f"{args.method} (ours)" if name == "ours" else name
        print(f"| {label} | {len(entries)} | {mean:.2f} | {median:.2f} | {tail:.2f} | {sec:.3f} |")
    (_, m0, d0, _, _), (_, m1, d1, _, _) = rows
    if peer_failed:
        print(f"lu-vp-detect failed (too few lines) on {peer_failed} images: scored as a level camera")
    print(f"ratio lu-vp-detect / ours: mean {m1 / m0:.2f}, median {d1 / d0:.2f}")


if __name__ == "__main__":
    main()
