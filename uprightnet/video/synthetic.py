"""Test clips with per-frame truth: views of real panoramas along smooth camera paths.

Each clip is a perspective view of one equirectangular panorama (the crops' renderer,
:func:`uprightnet.data.panorama.crop_panorama`, with their convention and truth: ``up = R_pc^T
up_pano``) whose yaw, pitch and roll follow one of
:data:`PATHS` over time (degrees, ``t`` in seconds; ``p0``, ``r0``, ``y0``, the field of view and
the shake's frequencies drawn per clip from its seed):

- ``pan``: yaw at 25 deg/s, pitch and roll drifting slowly (2 and 1.5 deg);
- ``tilt``: pitch swinging 15 deg over 6 s, a slow pan;
- ``roll``: roll drifting 12 deg over 8 s, a slow pan;
- ``shake``: a handheld camera: three sinusoids each in pitch, roll and yaw at 2-10 Hz, 0.3-0.8 deg;
- ``fast``: still, then a fast pan (120 deg/s for 1.5 s) mid-clip, with mild shake.

``uprightnet pano-video --panos DIR --out DIR`` writes ``clips/ID-PATH.mp4`` and, beside each, its
truth ``clips/ID-PATH.csv`` (frame, time, pitch, roll, yaw in degrees, up vector), and a
``clips.json`` index (each clip's file, truth, ``K`` and path). Nothing rendered is committed.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image

from uprightnet.data.panorama import crop_panorama, crop_rotation, select_split
from uprightnet.geometry import centred_intrinsics, focal_for_fov, pitch_roll_from_up
from uprightnet.io import atomic_write
from uprightnet.video.io import write_frames

__all__ = ["PATHS", "ClipSpec", "camera_path", "read_truth", "render_clip", "write_pano_videos"]

PATHS = ("pan", "tilt", "roll", "shake", "fast")


@dataclass(frozen=True)
class ClipSpec:
    """One clip's settings."""

    path: str = "pan"
    seconds: float = 10.0
    fps: float = 30.0
    width: int = 640
    height: int = 480
    seed: int = 0

    def __post_init__(self) -> None:
        if self.path not in PATHS:
            raise ValueError(f"path must be one of {', '.join(PATHS)}, got {self.path!r}")
        if not (self.seconds > 0 and self.fps > 0 and self.width >= 16 and self.height >= 16):
            raise ValueError("seconds and fps must be positive and the size at least 16x16")
        if self.width % 2 or self.height % 2:
            raise ValueError(f"the clip's sides must be even (H.264), got {self.width}x{self.height}")


def _shake(t: np.ndarray, rng: np.random.Generator, amplitude: tuple[float, float]) -> np.ndarray:
    """Three sinusoids at 2-10 Hz with random phases and amplitudes in ``amplitude`` (degrees)."""
    out = np.zeros_like(t)
    for _ in range(3):
        f = rng.uniform(2.0, 10.0)
        out += rng.uniform(*amplitude) * np.sin(2 * math.pi * f * t + rng.uniform(0, 2 * math.pi))
    return out


def camera_path(spec: ClipSpec) -> tuple[np.ndarray, np.ndarray, float]:
    """``(times (T,), angles (T, 3) yaw, pitch, roll in degrees, hfov in degrees)`` of a clip."""
    rng = np.random.default_rng([spec.seed, PATHS.index(spec.path)])
    n = max(1, round(spec.seconds * spec.fps))
    t = np.arange(n) / spec.fps
    y0, p0, r0 = rng.uniform(-180, 180), rng.uniform(-10, 10), rng.uniform(-8, 8)
    hfov = float(rng.uniform(55, 75))
    zero = np.zeros_like(t)
    phase = rng.uniform(0, 2 * math.pi, 3)
    if spec.path == "pan":
        yaw = y0 + 25 * t
        pitch = p0 + 2 * np.sin(2 * math.pi * t / 7 + phase[0])
        roll = r0 + 1.5 * np.sin(2 * math.pi * t / 9 + phase[1])
    elif spec.path == "tilt":
        yaw, pitch, roll = y0 + 5 * t, 15 * np.sin(2 * math.pi * t / 6 + phase[0]), r0 + zero
    elif spec.path == "roll":
        yaw, pitch, roll = y0 + 8 * t, p0 + zero, 12 * np.sin(2 * math.pi * t / 8 + phase[1])
    elif spec.path == "shake":
        yaw = y0 + 3 * t + _shake(t, rng, (0.3, 0.8))
        pitch = p0 + _shake(t, rng, (0.3, 0.8))
        roll = r0 + _shake(t, rng, (0.3, 0.8))
    else:  # fast
        start, length = spec.seconds / 2 - 0.75, 1.5
        yaw = y0 + 120 * np.clip(t - start, 0, length)
        pitch = p0 + _shake(t, rng, (0.1, 0.3))
        roll = r0 + _shake(t, rng, (0.1, 0.3))
    return t, np.stack((yaw, pitch, roll), -1), hfov


def render_clip(
    pano: np.ndarray, up_pano: np.ndarray, spec: ClipSpec
) -> tuple[Iterator[np.ndarray], np.ndarray, list[dict[str, float]]]:
    """The clip's frames (lazily), its ``K`` ``(3, 3)`` and its truth, one row a frame."""
    t, angles, hfov = camera_path(spec)
    K = centred_intrinsics(focal_for_fov(math.radians(hfov), spec.width), spec.width, spec.height).numpy()
    up_p = np.asarray(up_pano, dtype=np.float64) / np.linalg.norm(up_pano)
    rotations = [crop_rotation(*np.radians(a)) for a in angles]
    ups = np.stack([R.T @ up_p for R in rotations])
    pitch, roll = (np.degrees(v.numpy()) for v in pitch_roll_from_up(torch.from_numpy(ups)))
    rows = [
        {
            "frame": i,
            "time_s": float(t[i]),
            "pitch_deg": float(pitch[i]),
            "roll_deg": float(roll[i]),
            "yaw_deg": float(angles[i, 0]),
            "up_x": float(ups[i, 0]),
            "up_y": float(ups[i, 1]),
            "up_z": float(ups[i, 2]),
        }
        for i in range(len(t))
    ]

    def frames() -> Iterator[np.ndarray]:
        for R in rotations:
            yield crop_panorama(pano, K, R, (spec.width, spec.height))

    return frames(), K, rows


TRUTH_FIELDS = ("frame", "time_s", "pitch_deg", "roll_deg", "yaw_deg", "up_x", "up_y", "up_z")


def read_truth(path: str | Path) -> np.ndarray:
    """``(T, 3)`` the up vectors of a clip's truth CSV."""
    with open(path, newline="", encoding="utf-8") as handle:
        return np.array(
            [[float(r["up_x"]), float(r["up_y"]), float(r["up_z"])] for r in csv.DictReader(handle)]
        )


def write_pano_videos(
    panos: str | Path,
    out: str | Path,
    split: str = "all",
    paths: tuple[str, ...] | None = None,
    per_pano: int = 1,
    seconds: float = 10.0,
    fps: float = 30.0,
    size: tuple[int, int] = (640, 480),
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Clips of every panorama of ``panos`` (a ``panos_dev``-style folder; ``split`` as
    :func:`~uprightnet.data.panorama.select_split`): ``per_pano`` each, their paths taken in turn
    from ``paths`` (all of :data:`PATHS` by default) across the clips. Returns the index written to
    ``out/clips.json``."""
    folder, out = Path(panos), Path(out)
    paths = paths or PATHS
    (out / "clips").mkdir(parents=True, exist_ok=True)
    index: list[dict[str, Any]] = []
    k = 0
    for p, entry in enumerate(select_split(folder, split)):
        pano = np.asarray(Image.open(folder / entry["image"]).convert("RGB"))
        for j in range(per_pano):
            spec = ClipSpec(
                paths[k % len(paths)], seconds, fps, size[0], size[1], seed=seed * 100003 + p * 101 + j
            )
            k += 1
            name = f"{entry['id']}-{spec.path}" + (f"-{j}" if per_pano > 1 else "")
            frames, K, rows = render_clip(pano, np.asarray(entry["up_pano"]), spec)
            write_frames(out / "clips" / f"{name}.mp4", frames, fps)
            _write_rows(out / "clips" / f"{name}.csv", rows)
            index.append(
                {
                    "id": name,
                    "clip": f"clips/{name}.mp4",
                    "truth": f"clips/{name}.csv",
                    "path": spec.path,
                    "panorama": entry["id"],
                    "fps": fps,
                    "K": K.tolist(),
                    "frames": len(rows),
                }
            )
    header = {"source": f"views of the panoramas in {folder.name} ({split})", "license": "as the panoramas'"}
    atomic_write(
        out / "clips.json", lambda tmp: tmp.write_text(json.dumps({**header, "clips": index}, indent=1))
    )
    return index


def _write_rows(path: Path, rows: list[dict[str, float]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=TRUTH_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
