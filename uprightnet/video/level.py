"""A clip's tilt, frame by frame and steady, and the clip levelled.

Steps (:func:`track_video`, :func:`level_video`):

1. **One camera**: a few frames spread over the clip (:attr:`VideoConfig.sample_frames`) are
   estimated as photos are (the same :class:`~uprightnet.inference.Estimator`). Their
   quarter-turns vote on the clip's orientation (a clip is stored one way; the frames are turned
   upright by the majority's turn where at least half of them agree on it, else kept), and, where
   no ``K``, focal length or field of view is given, their estimated focal lengths are averaged in
   log space, each weighted by its ``1 / sigma_log^2``: one focal length for the whole clip. With
   no focal estimate at all the estimator's default field of view is taken.
2. **Per frame**: every :attr:`VideoConfig.every`-th frame is estimated with that ``K`` and the
   orientation already settled (``detect_turns`` off), through
   :meth:`~uprightnet.inference.Estimator.estimate_iter` (worker processes, as ``predict``).
3. **Over time**: the camera's rotation from each frame to the next is tracked in the images
   (:mod:`uprightnet.video.motion`, every frame, estimated or not), and
   :func:`~uprightnet.video.smooth.smooth_linked` smooths the one world up vector that all
   frames see, each estimate weighted by its standard deviations and carried through the
   tracked rotations (a link that could not be measured bridged), filling the frames in
   between (with ``VideoConfig(motion=False)``: :func:`~uprightnet.video.smooth.smooth_track`, pitch and roll
   each a random walk).
4. **Levelled**: each frame is warped by the homography of :mod:`uprightnet.straighten`
   (``K R_t K^-1``, both pitch and roll removed, or the roll only), then cut by **one crop for the
   whole clip**, the largest box of the frame's aspect, centred, that holds only pixels of every
   warped frame (a warped frame's valid region is convex, so the box's four corners decide), and
   scaled back to the frame's size: the frame does not breathe. Where removing the pitch would keep
   less than :data:`uprightnet.straighten.MIN_SHARE` of the frame, the roll alone is removed and
   the report says so, as ``straighten`` does for a photo.

Angles are radians in the API, degrees in the CSV (the project's convention).
"""

from __future__ import annotations

import contextlib
import csv
import math
from collections.abc import Callable, Generator, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from uprightnet.geometry import quarter_turn, straighten_homography, up_from_pitch_roll
from uprightnet.inference import Estimate, Estimator
from uprightnet.inference.images import given_intrinsics
from uprightnet.io import atomic_write
from uprightnet.lines.focal import intrinsics
from uprightnet.straighten import MIN_SHARE
from uprightnet.video.config import VideoConfig
from uprightnet.video.io import DecodeStats, Frame, VideoError, check_output, probe, read_frames, write_clip
from uprightnet.video.motion import RotationTracker, stack_links
from uprightnet.video.smooth import Track, smooth_linked, smooth_track

__all__ = [
    "FrameEstimate",
    "LevelReport",
    "VideoConfig",
    "VideoTrack",
    "estimate_video",
    "level_video",
    "track_video",
]

CSV_FIELDS = (
    "frame",
    "time_s",
    "estimated",
    "raw_pitch_deg",
    "raw_roll_deg",
    "raw_sigma_pitch_deg",
    "raw_sigma_roll_deg",
    "weak",
    "outlier",
    "linked",
    "pitch_deg",
    "roll_deg",
    "sigma_pitch_deg",
    "sigma_roll_deg",
)


@dataclass
class FrameEstimate:
    """One frame: its own estimate (on estimated frames) and the smoothed tilt (on every frame)."""

    index: int
    time: float  # seconds
    pitch: float  # smoothed, radians
    roll: float
    sigma_pitch: float
    sigma_roll: float
    estimate: Estimate | None = None  # the frame's own estimate; None where it was not estimated
    outlier: bool = False  # its estimate was down-weighted by the smoother
    linked: bool = False  # the camera's rotation from the previous frame was measured (VideoConfig.motion)

    @property
    def up(self) -> np.ndarray:
        """``(3,)`` the smoothed up vector (camera frame of the frame as estimated: upright)."""
        return up_from_pitch_roll(np.float64(self.pitch), np.float64(self.roll))

    def csv_row(self) -> dict[str, object]:
        e = self.estimate

        def deg(x: float | None, digits: int = 3) -> object:
            return "" if x is None or not math.isfinite(x) else round(math.degrees(x), digits)

        return {
            "frame": self.index,
            "time_s": round(self.time, 4),
            "estimated": int(e is not None),
            "raw_pitch_deg": deg(e.pitch if e else None),
            "raw_roll_deg": deg(e.roll if e else None),
            "raw_sigma_pitch_deg": deg(e.sigma_pitch if e else None),
            "raw_sigma_roll_deg": deg(e.sigma_roll if e else None),
            "weak": "" if e is None else int(e.weak),
            "outlier": int(self.outlier),
            "linked": int(self.linked),
            "pitch_deg": deg(self.pitch),
            "roll_deg": deg(self.roll),
            "sigma_pitch_deg": deg(self.sigma_pitch),
            "sigma_roll_deg": deg(self.sigma_roll),
        }


@dataclass
class VideoTrack:
    """Every frame of a clip (:class:`FrameEstimate`) and the camera they share."""

    frames: list[FrameEstimate]
    K: np.ndarray  # (3, 3) of the frames as estimated (turned upright where the clip was stored turned)
    focal_source: str  # given | estimated | default
    turned: int  # quarter-turns (counter-clockwise) the clip was stored turned by
    every: int
    size: tuple[int, int]  # (width, height) of the frames as estimated
    stats: DecodeStats = field(default_factory=DecodeStats)
    errors: int = 0  # frames whose estimate failed (filled in by the smoother)


@dataclass
class LevelReport:
    """What :func:`level_video` wrote."""

    track: VideoTrack
    frames: int
    size: tuple[int, int]
    share: float  # the crop's share of the frame's area
    roll_only: bool
    note: str = ""


Progress = Callable[[int], None]
"""Called with the number of frames just done (for a progress bar)."""


def _frames_of(
    source: str | Path | Iterable[np.ndarray], fps: float, stats: DecodeStats
) -> Generator[Frame, None, None]:
    if isinstance(source, (str, Path)):
        yield from read_frames(source, stats)
        return
    for i, rgb in enumerate(source):
        yield Frame(i, i / fps, np.asarray(rgb))


def _count(source: str | Path | Iterable[np.ndarray]) -> int | None:
    if isinstance(source, (str, Path)):
        return probe(source).frames
    return len(source) if hasattr(source, "__len__") else None  # type: ignore[arg-type]


def _upright(rgb: np.ndarray, turned: int) -> np.ndarray:
    return np.ascontiguousarray(np.rot90(rgb, -turned)) if turned else rgb


def _camera(
    estimator: Estimator, samples: list[np.ndarray], K: np.ndarray | None, workers: int = 1
) -> tuple[int, np.ndarray, str]:
    """The clip's orientation (quarter-turns) and ``K`` of its stored frames, from ``samples``."""
    h, w = samples[0].shape[:2]
    found = estimator.estimate_iter(samples, K=K, workers=min(workers, len(samples)))
    estimates = [e for e in found if not isinstance(e, Exception)]
    turns = [e.turned for e in estimates if not e.orientation_doubt]
    turned = 0
    if turns:
        values, counts = np.unique(turns, return_counts=True)
        best = int(np.argmax(counts))
        if counts[best] * 2 >= len(estimates):
            turned = int(values[best])
    if K is not None:
        return turned, K, "given"
    focal: list[tuple[float, float]] = [
        (e.focal_px, e.focal_sigma_log)
        for e in estimates
        if e.focal_source == "estimated"
        and e.focal_sigma_log is not None
        and e.focal_sigma_log > 0
        and math.isfinite(e.focal_px)
    ]
    if not focal:
        f = estimator.default_focal(w, h)
        source = "default"
    else:
        weights = np.array([1 / (s * s) for _, s in focal])
        f = float(np.exp(np.sum(weights * np.log([f for f, _ in focal])) / weights.sum()))
        source = "estimated"
    return turned, intrinsics(f, w, h), source


def track_video(
    source: str | Path | Iterable[np.ndarray],
    K: np.ndarray | None = None,
    focal_px: float | None = None,
    fov_deg: float | None = None,
    estimator: Estimator | None = None,
    config: VideoConfig | None = None,
    fps: float = 30.0,
    progress: Progress | None = None,
) -> VideoTrack:
    """The tilt of every frame of a clip (the module's steps 1-3).

    Args:
        source: a video file, or frames (``(H, W, 3)`` uint8 arrays) at ``fps`` frames a second.
        K: ``(3, 3)`` intrinsics of the stored frames, or ``focal_px`` / ``fov_deg`` (horizontal),
            for every frame; none: estimated once from the clip.
        estimator: the :class:`~uprightnet.inference.Estimator` (default: the shipped hybrid).
        config: :class:`VideoConfig`.
        progress: called with the frames done, as they are.

    Raises:
        VideoError: the clip cannot be read, or no frame of it could be estimated.
    """
    config = config or VideoConfig()
    estimator = estimator or Estimator()
    if not isinstance(source, (str, Path)):
        source = list(source)
        if not source:
            raise VideoError("no frames")
    stats = DecodeStats()
    total = _count(source)
    step = max(1, (total or config.sample_frames) // config.sample_frames)
    samples: list[np.ndarray] = []
    size: tuple[int, ...] | None = None
    with contextlib.closing(_frames_of(source, fps, DecodeStats())) as decoded:
        for frame in decoded:
            size = size or frame.rgb.shape[:2]
            if frame.index % step == 0:
                samples.append(frame.rgb)
                if len(samples) == config.sample_frames:
                    break  # the rest of the clip need not be decoded for them
    if not samples or size is None:
        raise VideoError(f"{source}: no frame could be decoded")
    h, w = size
    try:
        K_given = given_intrinsics((w, h), K, focal_px, fov_deg, None)[0]
    except ValueError as error:
        raise VideoError(str(error)) from None
    workers = config.workers or _cores()
    turned, K_stored, focal_source = _camera(estimator, samples, K_given, workers)
    K_up = quarter_turn(K_stored, w, h, -turned)[0] if turned else K_stored
    frame_estimator = estimator.sharing(detect_turns=False)
    times: list[float] = []
    wanted: list[int] = []  # the indices of the frames estimated, in order
    links: list[np.ndarray | None] = []  # the rotation from the previous frame, frame by frame
    up_size = (h, w) if turned % 2 else (w, h)
    tracker = RotationTracker(K_up, up_size, config.tracker) if config.motion else None

    def estimated_frames() -> Iterator[np.ndarray]:
        for frame in _frames_of(source, fps, stats):
            times.append(frame.time)
            rgb = _upright(frame.rgb, turned)
            if tracker is not None:
                links.append(tracker.add(rgb))
            if frame.index % config.every == 0:
                wanted.append(frame.index)
                yield rgb
            elif progress is not None:
                progress(1)

    results: dict[int, Estimate] = {}
    errors = 0
    for i, result in enumerate(frame_estimator.estimate_iter(estimated_frames(), K=K_up, workers=workers)):
        if isinstance(result, Estimate):
            result.pixels = None
            results[wanted[i]] = result
        else:
            errors += 1
        if progress is not None:
            progress(1)
    if not results:
        raise VideoError(f"{source}: no frame could be estimated")
    n = len(times)
    angles = np.full((n, 2), np.nan)
    sigma = np.full((n, 2), np.inf)
    for index, e in results.items():
        angles[index] = (e.pitch, e.roll)
        sigma[index] = (e.sigma_pitch, e.sigma_roll)
    clock = np.maximum.accumulate(np.asarray(times))
    linked = np.zeros(n, dtype=bool)
    if tracker is not None:
        rotations = stack_links(links[:n])
        linked = np.isfinite(rotations).all((-1, -2))
        track: Track = smooth_linked(clock, angles, sigma, rotations, config.smooth)
    else:
        track = smooth_track(clock, angles, sigma, config.smooth)
    frames = [
        FrameEstimate(
            i,
            times[i],
            float(track.angles[i, 0]),
            float(track.angles[i, 1]),
            float(track.sigma[i, 0]),
            float(track.sigma[i, 1]),
            results.get(i),
            bool(track.outlier[i]) and i in results,
            bool(linked[i]),
        )
        for i in range(n)
    ]
    return VideoTrack(frames, K_up, focal_source, turned, config.every, up_size, stats, errors)


def estimate_video(
    source: str | Path | Iterable[np.ndarray],
    K: np.ndarray | None = None,
    focal_px: float | None = None,
    fov_deg: float | None = None,
    estimator: Estimator | None = None,
    config: VideoConfig | None = None,
    fps: float = 30.0,
) -> Iterator[FrameEstimate]:
    """Per-frame estimates of a clip, smoothed over time, in order (:func:`track_video`'s frames;
    the smoother looks both ways in time, so the first comes once the clip is estimated).

    ``uprightnet.estimate_video("clip.mp4", fov_deg=70)`` -> :class:`FrameEstimate` per frame.
    """
    yield from track_video(source, K, focal_px, fov_deg, estimator, config, fps).frames


def _cores() -> int:
    from uprightnet.inference.parallel import usable_cores

    return usable_cores()


def clip_homographies(track: VideoTrack, roll_only: bool) -> np.ndarray:
    """``(T, 3, 3)``: each frame's homography from its (upright) pixels to the level view."""
    angles = np.array([(f.pitch, f.roll) for f in track.frames], dtype=np.float64).reshape(-1, 2)
    ups = up_from_pitch_roll(angles[:, 0], angles[:, 1])  # FrameEstimate.up, all frames at once
    K = np.broadcast_to(track.K, (len(ups), 3, 3))
    return straighten_homography(K, ups, remove_pitch=not roll_only)


def clip_crop(H: np.ndarray, size: tuple[int, int], steps: int = 40) -> float:
    """The largest scale ``s`` (0-1] of a centred box of the frame's aspect, ``s`` times its size,
    that every warped frame covers (module docstring, step 4); 0 where none does."""
    w, h = size
    centre = np.array([(w - 1) / 2, (h - 1) / 2])
    half = np.array([(w - 1) / 2, (h - 1) / 2])
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    H_inv = np.linalg.inv(H)  # (T, 3, 3) level view -> frame pixels

    def covered(s: float) -> bool:
        corners = centre + s * signs * half  # (4, 2)
        pts = np.concatenate((corners, np.ones((4, 1))), -1)  # (4, 3)
        back = np.einsum("tij,kj->tki", H_inv, pts)  # (T, 4, 3)
        z = back[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = back[..., 0] / z, back[..., 1] / z
        return bool(np.all((z > 0) & (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)))

    if not covered(1e-3):
        return 0.0
    lo, hi = 1e-3, 1.0
    if covered(hi):
        return 1.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if covered(mid) else (lo, mid)
    return lo


def _box_to_frame(s: float, size: tuple[int, int]) -> np.ndarray:
    """``(3, 3)``: the centred box of scale ``s`` onto the whole frame (scaled about the centre)."""
    w, h = size
    cx, cy = (w - 1) / 2, (h - 1) / 2
    return np.array([[1 / s, 0, cx - cx / s], [0, 1 / s, cy - cy / s], [0, 0, 1.0]])


def level_video(
    source: str | Path,
    out: str | Path,
    csv_path: str | Path | None = None,
    K: np.ndarray | None = None,
    focal_px: float | None = None,
    fov_deg: float | None = None,
    estimator: Estimator | None = None,
    config: VideoConfig | None = None,
    progress: Progress | None = None,
) -> LevelReport:
    """Write ``source`` levelled to ``out`` (H.264, the audio kept) and, with ``csv_path``, the
    per-frame CSV (:data:`CSV_FIELDS`); the module's steps 1-4. ``progress`` gets each frame
    estimated or skipped, then each frame written (twice the frames in all).

    Raises:
        VideoError: the clip cannot be read or written, or no crop suits every frame.
    """
    import cv2

    config = config or VideoConfig()
    source, out = Path(source), Path(out)
    check_output(out)  # before any work
    if out.resolve() == source.resolve():
        raise VideoError(f"{out}: the output would overwrite the input")
    if csv_path is not None and Path(csv_path).resolve() in (source.resolve(), out.resolve()):
        raise VideoError(f"{csv_path}: the CSV would overwrite the clip")
    track = track_video(source, K, focal_px, fov_deg, estimator, config, progress=progress)
    roll_only, note = config.roll_only, ""
    w, h = track.size
    H = clip_homographies(track, roll_only)
    s = clip_crop(H, (w, h))
    if not roll_only and s * s < MIN_SHARE:
        note = (
            f"removing the pitch would keep {s * s:.0%} of the frame: removed the roll only "
            "(--roll-only to ask for it)"
        )
        roll_only, H = True, clip_homographies(track, True)
        s = clip_crop(H, (w, h))
    if s < 0.2:
        raise VideoError(f"{source}: the tilt changes too much over the clip for one crop ({s * s:.1%} kept)")
    out_size = (w - w % 2, h - h % 2)  # H.264 in 4:2:0 needs even sides
    M = _box_to_frame(s, (w, h))[None] @ H

    def levelled(frame: Frame) -> np.ndarray:
        i = min(frame.index, len(M) - 1)
        rgb = _upright(frame.rgb, track.turned)
        image = cv2.warpPerspective(
            rgb, M[i], out_size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
        if progress is not None:
            progress(1)
        return image  # type: ignore[no-any-return]

    written = write_clip(source, out, levelled, out_size)
    if csv_path is not None:
        _write_csv(Path(csv_path), track)
    return LevelReport(track, written, out_size, s * s, roll_only, note)


def _write_csv(path: Path, track: VideoTrack) -> None:
    """The per-frame CSV, written atomically (never half a file)."""

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
            writer.writeheader()
            for frame in track.frames:
                writer.writerow(frame.csv_row())

    atomic_write(path, write)


def with_smoothing(config: VideoConfig, rate_deg: float | None) -> VideoConfig:
    """``config`` with the smoother's ``--smooth`` set: the drift of the up vector where the camera's
    motion is tracked (:attr:`SmoothConfig.drift_deg`), else the tilt's own rate
    (:attr:`SmoothConfig.rate_deg`); unchanged for ``None``."""
    if rate_deg is None:
        return config
    if config.motion:
        return replace(config, smooth=replace(config.smooth, drift_deg=rate_deg))
    return replace(config, smooth=replace(config.smooth, rate_deg=rate_deg))
