"""Video: per-frame error and jitter of the filtered track against the raw estimates, and speed.

Run: ``python -m benchmarks.video --clips DIR [DIR ...] [--every 1 3] [--models linked walk]
[--drifts 0.1] [--rates 2] [--no-k] [--cache DIR] [--speed]``, on clips made by
``uprightnet pano-video`` (each folder with its ``clips.json``), e.g.

    uprightnet pano-video --panos ../shared/realdata/panos_dev --out data/video_dev
    uprightnet pano-video --panos ../shared/realdata/panos_train --split val --out data/video_val
    python -m benchmarks.video --clips data/video_dev --speed

Every frame of every clip is estimated once (``hybrid``, the clip's ``K`` unless ``--no-k``; the
focal length then estimated once for the clip, as ``uprightnet video`` does) and the camera's
rotation between frames tracked once (:mod:`uprightnet.video.motion`), both cached under
``--cache``; the track of ``uprightnet video`` is then replayed from them for each ``--every``
and smoother: ``linked`` (:func:`~uprightnet.video.smooth.smooth_linked`, the default, at each
``--drifts``) and ``walk`` (:func:`~uprightnet.video.smooth.smooth_track`, at each ``--rates``).
Prints, per camera path and over all clips: the raw and filtered per-frame angular error (median,
mean, degrees), the jitter (RMS of the frame-to-frame change of the pitch and roll error, degrees),
and the frames more than 3 deg off where the raw estimate is within 1 deg. ``--speed`` times
``level_video`` end to end (decode, track, estimate, smooth, warp, encode) on the first clip,
frames a second, with the CPU, precision and threads in the header.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from benchmarks.common import header, network_line
from uprightnet.geometry import angular_error, pitch_roll_from_up, up_from_pitch_roll
from uprightnet.inference import Estimate, Estimator
from uprightnet.video.config import MotionConfig, SmoothConfig, VideoConfig
from uprightnet.video.io import DecodeStats, read_frames
from uprightnet.video.level import level_video, track_video
from uprightnet.video.motion import RotationTracker, stack_links
from uprightnet.video.smooth import smooth_linked, smooth_track
from uprightnet.video.synthetic import read_truth


def clips_of(folders: list[str]) -> list[dict]:
    out = []
    for folder in folders:
        index = json.loads((Path(folder) / "clips.json").read_text())
        for clip in index["clips"]:
            out.append({**clip, "root": Path(folder)})
    return out


def raw_estimates(clip: dict, estimator: Estimator, no_k: bool, cache: Path | None) -> dict[str, np.ndarray]:
    """Every frame's raw pitch, roll, sigmas (radians) and time, cached as ``.npz``."""
    key = f"{clip['root'].name}-{clip['id']}-{'nok' if no_k else 'k'}.npz"
    if cache is not None and (cache / key).exists():
        return dict(np.load(cache / key))
    K = None if no_k else np.asarray(clip["K"])
    track = track_video(clip["root"] / clip["clip"], K=K, estimator=estimator, config=VideoConfig(every=1))
    raw = np.full((len(track.frames), 4), np.nan)
    for f in track.frames:
        e: Estimate | None = f.estimate
        if e is not None:
            raw[f.index] = (e.pitch, e.roll, e.sigma_pitch, e.sigma_roll)
    out = {"raw": raw, "times": np.array([f.time for f in track.frames]), "K": track.K}
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
        np.savez(cache / key, raw=out["raw"], times=out["times"], K=out["K"])
    return out


def tracked_rotations(clip: dict, K: np.ndarray, cache: Path | None, config: MotionConfig) -> np.ndarray:
    """``(T, 3, 3)``: the rotation into each frame from the one before (NaN: not measured), cached."""
    tag = hashlib.sha256(repr((config, np.round(K, 6).tolist())).encode()).hexdigest()[:10]
    key = f"{clip['root'].name}-{clip['id']}-rot-{tag}.npz"
    if cache is not None and (cache / key).exists():
        return np.load(cache / key)["rotations"]  # type: ignore[no-any-return]
    tracker: RotationTracker | None = None
    links = []
    for frame in read_frames(clip["root"] / clip["clip"], DecodeStats()):
        h, w = frame.rgb.shape[:2]
        tracker = tracker or RotationTracker(K, (w, h), config)
        links.append(tracker.add(frame.rgb))
    rotations = stack_links(links)
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
        np.savez(cache / key, rotations=rotations)
    return rotations


def link_errors(rotations: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``(T - 1,)`` degrees: how far each measured link carries the previous frame's true up vector
    from this frame's (NaN: not measured)."""
    carried = np.einsum("kij,kj->ki", rotations[1:], truth[:-1])
    return np.degrees(angular_error(carried, truth[1:]))  # type: ignore[no-any-return]


def errors(pitch_roll: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angular error (degrees) of each frame and its ``(T, 2)`` pitch and roll error (degrees)."""
    t = torch.from_numpy(pitch_roll)
    ups = up_from_pitch_roll(t[:, 0], t[:, 1])
    truth_t = torch.from_numpy(truth)
    angle = np.degrees(angular_error(ups, truth_t).numpy())
    true_pitch, true_roll = pitch_roll_from_up(truth_t)
    d = pitch_roll - torch.stack((true_pitch, true_roll), -1).numpy()
    d[:, 1] = (d[:, 1] + math.pi) % (2 * math.pi) - math.pi
    return angle, np.degrees(d)


def jitter(component_error: np.ndarray) -> float:
    """RMS of the frame-to-frame change of the ``(T, 2)`` pitch and roll error (degrees)."""
    step = np.diff(component_error, axis=0)
    return float(np.sqrt(np.mean(np.sum(step * step, -1))))


def summarise(rows: list[dict]) -> dict[str, float]:
    raw = np.concatenate([r["raw_err"] for r in rows])
    flt = np.concatenate([r["flt_err"] for r in rows])
    bad = sum(int(np.sum((r["raw_err"] <= 1.0) & (r["flt_err"] > 3.0))) for r in rows)
    return {
        "clips": len(rows),
        "frames": len(flt),
        "raw_median": float(np.median(raw)),
        "raw_mean": float(np.mean(raw)),
        "flt_median": float(np.median(flt)),
        "flt_mean": float(np.mean(flt)),
        "raw_jitter": float(np.mean([r["raw_jitter"] for r in rows])),
        "flt_jitter": float(np.mean([r["flt_jitter"] for r in rows])),
        "bad": bad,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--clips", nargs="+", required=True, help="folders made by uprightnet pano-video")
    parser.add_argument("--every", type=int, nargs="+", default=[1, VideoConfig.every])
    parser.add_argument("--models", nargs="+", default=["linked", "walk"], choices=("linked", "walk"))
    parser.add_argument("--drifts", type=float, nargs="+", default=[SmoothConfig.drift_deg])
    parser.add_argument("--rates", type=float, nargs="+", default=[SmoothConfig.rate_deg])
    parser.add_argument("--min-points", type=int, default=MotionConfig.min_points, help="the tracker's")
    parser.add_argument("--no-k", action="store_true", help="hide K: one focal length estimated a clip")
    parser.add_argument("--cache", default=None, help="folder for the raw estimates (reused)")
    parser.add_argument("--speed", action="store_true", help="time uprightnet video on the first clip")
    args = parser.parse_args()
    estimator = Estimator()
    estimator.load_networks()
    print(header(f"video: hybrid, {'no K' if args.no_k else 'with K'}, raw against filtered"))
    print(network_line(estimator))
    clips = clips_of(args.clips)
    cache = Path(args.cache) if args.cache else None
    tracker = replace(MotionConfig(), min_points=args.min_points)
    cached = []
    for clip in clips:
        truth = read_truth(clip["root"] / clip["truth"])
        found = raw_estimates(clip, estimator, args.no_k, cache)
        K = found["K"] if "K" in found else np.asarray(clip["K"])  # (an earlier cache: with K only)
        found["rotations"] = tracked_rotations(clip, K, cache, tracker)
        cached.append((clip, found, truth))
    links = np.concatenate([link_errors(est["rotations"], truth) for _, est, truth in cached])
    measured = links[np.isfinite(links)]
    print(
        f"# the tracked rotations (min_points {tracker.min_points}): {len(measured)} of {len(links)} links "
        f"measured; the next frame's true up carried to {np.median(measured):.4f} deg (median), "
        f"{np.percentile(measured, 99):.4f} (99th percentile), {measured.max():.3f} (largest)"
    )
    smoothers = [("linked", d) for d in args.drifts if "linked" in args.models]
    smoothers += [("walk", r) for r in args.rates if "walk" in args.models]
    print("| every | smoother | path | clips | frames | raw median / mean | filtered median / mean "
          "| raw jitter | filtered jitter | ratio | > 3 deg where raw <= 1 |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for every in args.every:
        for model, value in smoothers:
            rows = []
            for clip, est, truth in cached:
                raw = est["raw"]
                keep = np.zeros(len(raw), dtype=bool)
                keep[::every] = True
                angles = np.where(keep[:, None], raw[:, :2], np.nan)
                sigma = np.where(keep[:, None], raw[:, 2:], np.inf)
                if model == "linked":
                    config = replace(SmoothConfig(), drift_deg=value)
                    track = smooth_linked(est["times"], angles, sigma, est["rotations"], config)
                else:
                    track = smooth_track(est["times"], angles, sigma, replace(SmoothConfig(), rate_deg=value))
                ok = np.isfinite(raw[:, 0])
                raw_err, raw_c = errors(np.nan_to_num(raw[:, :2]), truth)
                flt_err, flt_c = errors(track.angles, truth)
                rows.append(
                    {
                        "path": clip["path"],
                        "raw_err": raw_err[ok],
                        "flt_err": flt_err[ok],
                        "raw_jitter": jitter(raw_c[ok]),
                        "flt_jitter": jitter(flt_c),
                    }
                )
            name = f"linked, drift {value:g}" if model == "linked" else f"walk, rate {value:g}"
            for path in [*sorted({r["path"] for r in rows}), "all"]:
                s = summarise([r for r in rows if path in ("all", r["path"])])
                ratio = s["flt_jitter"] / s["raw_jitter"] if s["raw_jitter"] > 0 else float("nan")
                print(
                    f"| {every} | {name} | {path} | {s['clips']} | {s['frames']} | {s['raw_median']:.2f} / "
                    f"{s['raw_mean']:.2f} | {s['flt_median']:.2f} / {s['flt_mean']:.2f} | "
                    f"{s['raw_jitter']:.3f} | {s['flt_jitter']:.3f} | {ratio:.2f} | {s['bad']} |"
                )
    if args.speed:
        clip = clips[0]
        source = clip["root"] / clip["clip"]
        out = Path("/tmp") / f"benchmark-video-{clip['id']}.mp4"
        given = None if args.no_k else np.asarray(clip["K"])
        start = time.perf_counter()
        report = level_video(source, out, K=given, estimator=estimator)
        seconds = time.perf_counter() - start
        out.unlink(missing_ok=True)
        w, h = report.size
        print(
            f"\nuprightnet video end to end on {clip['id']} ({report.frames} frames {w}x{h}, every "
            f"{report.track.every}, networks loaded): {seconds:.1f} s, {report.frames / seconds:.1f} frames/s"
        )


if __name__ == "__main__":
    main()
