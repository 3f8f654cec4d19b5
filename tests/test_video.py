"""Video: the smoother over time, clips read and written, the levelled clip, bad input."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

av = pytest.importorskip("av")

from tests.helpers import cube_room_panorama  # noqa: E402
from uprightnet.inference import Estimator  # noqa: E402
from uprightnet.lines.focal import intrinsics  # noqa: E402
from uprightnet.video import (  # noqa: E402
    SmoothConfig,
    VideoConfig,
    VideoError,
    level_video,
    probe,
    read_frames,
    smooth_linked,
    smooth_track,
)
from uprightnet.video.io import write_clip, write_frames  # noqa: E402
from uprightnet.video.synthetic import ClipSpec, camera_path, read_truth, render_clip  # noqa: E402

RNG = np.random.default_rng(0)


# ---------------------------------------------------------------------------------------------- smoother


def test_smoothing_a_steady_tilt_removes_most_of_the_noise_and_fills_the_gaps():
    t = np.arange(300) / 30
    truth = np.radians(np.stack((4 + 0 * t, -3 + 0 * t), -1))
    z = truth + np.radians(1.0) * RNG.standard_normal(truth.shape)
    z[1::3] = np.nan  # two frames in three not estimated
    z[2::3] = np.nan
    sigma = np.full(truth.shape, np.radians(1.0))
    track = smooth_track(t, z, sigma, SmoothConfig(rate_deg=0.5))
    raw = np.degrees(np.abs(z - truth))
    err = np.degrees(np.abs(track.angles - truth))
    assert np.isfinite(track.angles).all()
    assert np.median(err) < 0.4 * np.nanmedian(raw)
    assert (track.sigma < np.radians(1.0)).all()  # many estimates together are surer than one


def test_one_wild_estimate_is_an_outlier_and_does_not_move_its_neighbours():
    t = np.arange(90) / 30
    truth = np.radians(np.stack((2 + 0 * t, 1 + 0 * t), -1))
    z = truth + np.radians(0.2) * RNG.standard_normal(truth.shape)
    z[45] = np.radians((25.0, -30.0))  # a false line family, say
    sigma = np.full(truth.shape, np.radians(0.5))
    track = smooth_track(t, z, sigma)
    assert track.outlier[45] and track.outlier.sum() <= 3
    assert np.degrees(np.abs(track.angles - truth)).max() < 1.0
    plain = smooth_track(t, z, sigma, SmoothConfig(robust_steps=0))
    assert np.degrees(np.abs(plain.angles[45] - truth[45])).max() > 2.0  # what the re-weighting removes


def test_the_track_follows_a_tilt_that_changes_and_a_weak_estimate_counts_little():
    t = np.arange(300) / 30
    truth = np.radians(np.stack((10 * np.sin(2 * np.pi * t / 6), 0 * t), -1))
    z = truth + np.radians(0.5) * RNG.standard_normal(truth.shape)
    sigma = np.full(truth.shape, np.radians(0.5))
    z[150] += np.radians(6.0)
    sigma[150] = np.radians(20.0)  # weak: its sigma says so
    track = smooth_track(t, z, sigma, SmoothConfig(rate_deg=5.0))
    assert np.degrees(np.abs(track.angles - truth)).max() < 1.5
    assert not track.outlier[150]  # not down-weighted: its own sigma already was


def test_before_the_first_estimate_the_track_holds_it_and_grows_less_sure_across_a_gap():
    t = np.array([0.0, 0.1, 0.2, 0.3, 5.0, 5.1])  # a variable frame rate: a long gap
    z = np.full((6, 2), np.nan)
    z[2], z[5] = np.radians((1.0, 2.0)), np.radians((1.5, 2.5))
    sigma = np.full((6, 2), np.radians(0.5))
    track = smooth_track(t, z, sigma)
    np.testing.assert_allclose(track.angles[0], track.angles[2])
    assert track.sigma[4, 0] > track.sigma[2, 0]
    assert track.sigma[0, 0] > track.sigma[2, 0]
    with pytest.raises(ValueError, match="must not decrease"):
        smooth_track(t[::-1], z, sigma)
    with pytest.raises(ValueError, match="no frame"):
        smooth_track(t, np.full((6, 2), np.nan), sigma)


def _turning_camera(n: int = 300, fps: float = 30.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, true up vectors and the rotations between frames of a camera panning, tilting and
    rolling at once (several degrees a second, a shake on top)."""
    from uprightnet.geometry.angles import up_from_pitch_roll

    t = np.arange(n) / fps
    pitch = np.radians(8 * np.sin(2 * np.pi * t / 4) + 0.7 * np.sin(2 * np.pi * 5 * t))
    roll = np.radians(6 * np.cos(2 * np.pi * t / 3) + 0.5 * np.sin(2 * np.pi * 7 * t))
    yaw = np.radians(30 * t)
    cp, sp, cr, sr, cy, sy = (
        np.cos(pitch),
        np.sin(pitch),
        np.cos(roll),
        np.sin(roll),
        np.cos(yaw),
        np.sin(yaw),
    )
    zero, one = np.zeros(n), np.ones(n)
    # world -> camera: yaw about the world's up, then pitch about x, then roll about z
    Ry = np.stack([np.stack(r, -1) for r in ((cy, zero, -sy), (zero, one, zero), (sy, zero, cy))], -2)
    Rx = np.stack([np.stack(r, -1) for r in ((one, zero, zero), (zero, cp, sp), (zero, -sp, cp))], -2)
    Rz = np.stack([np.stack(r, -1) for r in ((cr, sr, zero), (-sr, cr, zero), (zero, zero, one))], -2)
    W = Rz @ Rx @ Ry
    up = W @ np.array([0.0, -1.0, 0.0])
    rotations = np.full((n, 3, 3), np.nan)
    rotations[1:] = W[1:] @ np.swapaxes(W[:-1], -1, -2)
    np.testing.assert_allclose(
        up[5], up_from_pitch_roll(np.arcsin(up[5, 2]), np.arctan2(up[5, 0], -up[5, 1]))
    )
    return t, up, rotations


def _angles(up: np.ndarray) -> np.ndarray:
    return np.stack((np.arcsin(up[:, 2]), np.arctan2(up[:, 0], -up[:, 1])), -1)


def _off_deg(angles: np.ndarray, up: np.ndarray) -> np.ndarray:
    from uprightnet.geometry.angles import up_from_pitch_roll

    found = up_from_pitch_roll(angles[:, 0], angles[:, 1])
    return np.degrees(np.arccos(np.clip(np.sum(found * up, -1), -1.0, 1.0)))


def test_through_the_tracked_rotations_every_estimate_informs_every_frame():
    t, up, rotations = _turning_camera()
    truth = _angles(up)
    z = truth + np.radians(1.0) * RNG.standard_normal(truth.shape)
    sigma = np.full(truth.shape, np.radians(1.0))
    linked = smooth_linked(t, z, sigma, rotations)
    walk = smooth_track(t, z, sigma)
    raw = _off_deg(z, up)
    assert np.median(_off_deg(linked.angles, up)) < 0.25 * np.median(raw)
    assert np.median(_off_deg(linked.angles, up)) < 0.5 * np.median(_off_deg(walk.angles, up))
    assert (linked.sigma < np.radians(1.0)).all()


def test_a_run_of_confidently_wrong_frames_is_outvoted_by_the_rest_of_the_clip():
    t, up, rotations = _turning_camera()
    truth = _angles(up)
    z = truth + np.radians(0.5) * RNG.standard_normal(truth.shape)
    z[100:140, 0] += np.radians(6.0)  # a false line family for 40 frames in a row
    sigma = np.full(truth.shape, np.radians(0.8))
    linked = smooth_linked(t, z, sigma, rotations)
    walk = smooth_track(t, z, sigma)
    assert _off_deg(linked.angles, up)[100:140].max() < 1.0
    assert linked.outlier[100:140].mean() > 0.8 and linked.outlier.sum() < 60
    assert _off_deg(walk.angles, up)[110:130].min() > 2.0  # the random walk follows them


def test_a_lost_link_is_bridged_so_sure_frames_before_it_still_hold_weak_ones_after_it():
    t, up, rotations = _turning_camera(200)
    truth = _angles(up)
    z = truth + np.radians(0.3) * RNG.standard_normal(truth.shape)
    sigma = np.full(truth.shape, np.radians(0.8))
    rotations[100] = np.nan  # a textureless moment: the tracker finds no link
    z[100:, 0] += np.radians(6.0)  # and after it the estimates go wrong, but say they are unsure
    sigma[100:] = np.radians(20.0)
    bridged = smooth_linked(t, z, sigma, rotations)
    assert _off_deg(bridged.angles, up)[100:].max() < 1.5
    cut = smooth_linked(t, z, sigma, rotations, SmoothConfig(gap_deg=90.0))  # as good as no link
    assert np.median(_off_deg(cut.angles, up)[100:]) > 4.0


def test_across_a_cut_each_side_follows_its_own_estimates():
    t, up, rotations = _turning_camera(120)
    tilt = np.array([[1.0, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    up[60:] = up[60:] @ tilt.T  # another scene, its camera 17 deg more tilted
    rotations[61:] = tilt @ rotations[61:] @ tilt.T  # (its turns, as that camera makes them)
    rotations[60] = np.nan  # the tracker finds no link across the cut
    truth = _angles(up)
    z = truth + np.radians(0.3) * RNG.standard_normal(truth.shape)
    sigma = np.full(truth.shape, np.radians(0.5))
    track = smooth_linked(t, z, sigma, rotations)
    off = _off_deg(track.angles, up)
    assert off[:58].max() < 0.5 and off[62:].max() < 0.5
    with pytest.raises(ValueError, match="no frame"):
        smooth_linked(t, np.full_like(z, np.nan), sigma, rotations)
    with pytest.raises(ValueError, match="must not decrease"):
        smooth_linked(t[::-1], z, sigma, rotations)


# ---------------------------------------------------------------------------------------------- clips


@pytest.fixture(scope="module")
def room() -> np.ndarray:
    return cube_room_panorama(1024, 512, seed=3)


@pytest.fixture(scope="module")
def clip(tmp_path_factory, room) -> tuple[Path, np.ndarray, np.ndarray]:
    """A 320x240 clip of 18 frames at 12 fps, drifting in roll, with its truth and ``K``."""
    spec = ClipSpec("roll", seconds=1.5, fps=12, width=320, height=240, seed=1)
    frames, K, rows = render_clip(room, np.array([0.0, 1.0, 0.0]), spec)
    path = tmp_path_factory.mktemp("clip") / "clip.mp4"
    assert write_frames(path, frames, spec.fps) == 18
    truth = np.array([[r["up_x"], r["up_y"], r["up_z"]] for r in rows])
    return path, K, truth


def test_a_camera_path_is_smooth_and_its_truth_is_the_view_of_a_level_panorama(room):
    spec = ClipSpec("shake", seconds=2, fps=30, width=64, height=48)
    t, angles, hfov = camera_path(spec)
    assert len(t) == 60 and 55 <= hfov <= 75
    step = np.abs(np.diff(angles[:, 1:], axis=0)).max()
    assert 0.05 < step < 2.0  # shaking, but no jump between frames
    _, _, rows = render_clip(room, np.array([0.0, 1.0, 0.0]), spec)
    pitch = np.array([r["pitch_deg"] for r in rows])
    roll = np.array([r["roll_deg"] for r in rows])
    np.testing.assert_allclose(pitch, angles[:, 1], atol=1e-9)
    np.testing.assert_allclose(roll, angles[:, 2], atol=1e-9)
    with pytest.raises(ValueError, match="even"):
        ClipSpec(width=63)


def test_frames_read_back_with_their_count_size_and_times(clip):
    path, _, _ = clip
    info = probe(path)
    assert (info.width, info.height) == (320, 240) and abs(info.fps - 12) < 1e-6
    frames = list(read_frames(path))
    assert len(frames) == 18 and frames[0].rgb.shape == (240, 320, 3)
    np.testing.assert_allclose([f.time for f in frames], np.arange(18) / 12, atol=1e-3)


def test_the_tracker_measures_the_camera_rotation_between_frames(clip):
    from uprightnet.video.motion import RotationTracker

    path, K, truth = clip
    frames = [f.rgb for f in read_frames(path)]
    tracker = RotationTracker(K, (320, 240))
    links = [tracker.add(rgb) for rgb in frames]
    assert links[0] is None and all(R is not None for R in links[1:])
    carried = np.stack([R @ truth[k] for k, R in enumerate(links[1:])])
    off = np.degrees(np.arccos(np.clip(np.sum(carried * truth[1:], -1), -1.0, 1.0)))
    steps = np.degrees(np.arccos(np.clip(np.sum(truth[:-1] * truth[1:], -1), -1.0, 1.0)))
    assert off.max() < 0.1 and steps.mean() > 3 * off.mean()  # the link knows more than "no change"
    assert tracker.add(np.full_like(frames[0], 128)) is None  # a blank frame: nothing to track


def test_a_cut_to_another_scene_is_not_taken_for_a_turn(clip):
    from uprightnet.video.motion import RotationTracker

    path, K, _ = clip
    first = next(iter(read_frames(path))).rgb
    other = cube_room_panorama(1024, 512, seed=11)
    spec = ClipSpec("pan", seconds=1 / 12, fps=12, width=320, height=240, seed=5)
    elsewhere = next(iter(render_clip(other, np.array([0.0, 1.0, 0.0]), spec)[0]))
    tracker = RotationTracker(K, (320, 240))
    assert tracker.add(first) is None and tracker.add(elsewhere) is None
    # where only a third of the frame still agrees, the points that do are too small a share
    from uprightnet.video.config import MotionConfig

    mixed = elsewhere.copy()
    mixed[:, :96] = first[:, :96]
    for share, linked in ((0.0, True), (MotionConfig.min_share, False)):
        tracker = RotationTracker(K, (320, 240), MotionConfig(min_share=share))
        tracker.add(first)
        assert (tracker.add(mixed) is not None) is linked


def test_a_levelled_clip_is_playable_keeps_its_timing_and_its_csv_follows_the_truth(clip, tmp_path):
    path, K, truth = clip
    out, table = tmp_path / "level.mp4", tmp_path / "level.csv"
    report = level_video(path, out, table, K=K, config=VideoConfig(every=2, workers=1))
    assert report.frames == 18 and probe(out).width == 320
    assert [round(f.time, 3) for f in read_frames(out)] == [round(i / 12, 3) for i in range(18)]
    rows = list(csv.DictReader(open(table)))
    assert len(rows) == 18 and sum(int(r["estimated"]) for r in rows) == 9
    assert [int(r["linked"]) for r in rows] == [0] + [1] * 17  # every frame tracked from the one before
    pitch = np.array([float(r["pitch_deg"]) for r in rows])
    roll = np.array([float(r["roll_deg"]) for r in rows])
    true_pitch = np.degrees(np.arcsin(truth[:, 2]))
    true_roll = np.degrees(np.arctan2(truth[:, 0], -truth[:, 1]))
    assert np.abs(pitch - true_pitch).max() < 1.5 and np.abs(roll - true_roll).max() < 1.5
    assert not list(tmp_path.glob(".*tmp*"))


def test_the_focal_length_of_a_clip_is_estimated_once_from_its_frames(clip):
    from uprightnet.video import track_video

    path, _, _ = clip
    track = track_video(path, config=VideoConfig(every=6, workers=1, sample_frames=6))
    assert track.focal_source in ("estimated", "default")
    assert len({round(float(f.estimate.K[0, 0]), 6) for f in track.frames if f.estimate}) == 1
    assert track.K[0, 0] == next(f.estimate.K[0, 0] for f in track.frames if f.estimate)


def test_the_clip_takes_the_majority_turn_and_the_surer_focal_lengths(clip):
    """The samples vote on the orientation; focal lengths average in log space by 1 / sigma^2."""
    from types import SimpleNamespace

    from uprightnet.video.level import _camera

    def sample(turned, focal, sigma, doubt=False):
        return SimpleNamespace(
            turned=turned,
            orientation_doubt=doubt,
            focal_px=focal,
            focal_sigma_log=sigma,
            focal_source="estimated",
        )

    class Stub:
        def __init__(self, results):
            self.results = results

        def estimate_iter(self, images, K=None, workers=1):
            return iter(self.results)

        def default_focal(self, w, h):
            return 1000.0

    images = [np.zeros((240, 320, 3), np.uint8)] * 4
    votes = [sample(1, 400.0, 0.1), sample(1, 800.0, 0.2), sample(0, 400.0, 0.1, doubt=True), ValueError("x")]
    turned, K, source = _camera(Stub(votes), images, None)
    expected = math.exp((4 * math.log(400) + math.log(800) + 4 * math.log(400)) / 9)
    assert turned == 1 and source == "estimated" and K[0, 0] == pytest.approx(expected)
    assert K[0, 2] == pytest.approx(159.5) and K[1, 2] == pytest.approx(119.5)
    split = [sample(1, 400.0, 0.1), sample(2, 400.0, 0.1), sample(3, 400.0, 0.1)]
    assert _camera(Stub(split), images, None)[0] == 0  # no majority: kept as stored
    none = [SimpleNamespace(turned=0, orientation_doubt=False, focal_px=500.0, focal_sigma_log=None,
                            focal_source="default")]  # fmt: skip
    assert _camera(Stub(none), images, None)[1:] == (
        pytest.approx(np.asarray(intrinsics(1000.0, 320, 240))),
        "default",
    )


def test_the_audio_is_kept_and_a_variable_frame_rate_keeps_its_timestamps(tmp_path, room):
    src = tmp_path / "vfr.mp4"
    spec = ClipSpec("pan", seconds=1, fps=10, width=160, height=120)
    frames, K, _ = render_clip(room, np.array([0.0, 1.0, 0.0]), spec)
    times = [0.0, 0.1, 0.15, 0.4, 0.5, 0.9, 1.0, 1.05, 1.3, 1.4]
    with av.open(str(src), "w") as target:
        video = target.add_stream("libx264", rate=10)
        video.width, video.height, video.pix_fmt = 160, 120, "yuv420p"
        video.time_base = video.codec_context.time_base = Fraction(1, 1000)
        sound = target.add_stream("aac", rate=16000)
        sound.layout = "mono"
        for i, rgb in enumerate(frames):
            frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
            frame.pts, frame.time_base = round(times[i] * 1000), Fraction(1, 1000)
            for packet in video.encode(frame):
                target.mux(packet)
        tone = (0.2 * np.sin(2 * np.pi * 440 * np.arange(16000 * 2) / 16000)).astype(np.float32)
        for start in range(0, len(tone), 1024):
            chunk = av.AudioFrame.from_ndarray(tone[None, start : start + 1024], format="fltp", layout="mono")
            chunk.sample_rate, chunk.pts = 16000, start
            for packet in sound.encode(chunk):
                target.mux(packet)
        for stream in (video, sound):
            for packet in stream.encode():
                target.mux(packet)
    out = tmp_path / "out.mp4"
    level_video(src, out, K=K, config=VideoConfig(every=3, workers=1, sample_frames=2))
    assert probe(out).has_audio
    np.testing.assert_allclose([f.time for f in read_frames(out)], times, atol=2e-3)


# ---------------------------------------------------------------------------------------------- bad input


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "uprightnet.cli.main", *args], capture_output=True, text=True, timeout=300
    )


def test_not_a_video_and_a_clip_without_a_video_stream_are_one_line_errors(tmp_path):
    fake = tmp_path / "notes.mp4"
    fake.write_text("not a video at all\n" * 50)
    result = run_cli("video", str(fake), "-o", str(tmp_path / "out.mp4"))
    assert result.returncode == 2 and "not a video file" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    sound_only = tmp_path / "sound.m4a"
    with av.open(str(sound_only), "w", format="mp4") as target:
        sound = target.add_stream("aac", rate=16000)
        sound.layout = "mono"
        frame = av.AudioFrame.from_ndarray(np.zeros((1, 1024), np.float32), format="fltp", layout="mono")
        frame.sample_rate, frame.pts = 16000, 0
        for packet in [*sound.encode(frame), *sound.encode()]:
            target.mux(packet)
    with pytest.raises(VideoError, match="no video stream"):
        probe(sound_only)
    result = run_cli("video", str(sound_only), "-o", str(tmp_path / "out.mp4"))
    assert result.returncode == 2 and "no video stream" in result.stderr
    assert not (tmp_path / "out.mp4").exists()


def test_the_output_never_overwrites_the_input_and_its_format_is_checked_first(clip, monkeypatch):
    import uprightnet.video.level as level

    path, K, _ = clip
    with pytest.raises(VideoError, match="overwrite the input"):
        level_video(path, path, K=K)
    monkeypatch.setattr(level, "track_video", lambda *a, **k: pytest.fail("estimated before the check"))
    with pytest.raises(VideoError, match="must end in"):
        level_video(path, path.with_suffix(".avi"), K=K)


def test_a_corrupt_frame_in_the_middle_is_skipped_and_the_rest_written(clip, tmp_path):
    path, K, _ = clip
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 3000] = np.random.default_rng(1).integers(0, 256, 3000, dtype=np.uint8).tobytes()
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(bytes(data))
    out = tmp_path / "out.mp4"
    result = run_cli("video", str(broken), "-o", str(out), "--focal-px", f"{K[0, 0]:.3f}", "--workers", "1")
    assert result.returncode == 0, result.stderr
    assert "corrupt packet" in result.stderr  # reported
    written = len(list(read_frames(out)))
    assert 6 <= written < 18  # the frames before and after the damage


def test_an_interrupted_clip_leaves_nothing_under_its_name(clip, tmp_path):
    path, _, _ = clip
    out = tmp_path / "out.mp4"

    def stop(frame):
        if frame.index == 5:
            raise KeyboardInterrupt
        return frame.rgb

    with pytest.raises(KeyboardInterrupt):
        write_clip(path, out, stop, (320, 240))
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_shared_estimator_keeps_its_networks_and_refuses_other_networks():
    estimator = Estimator()
    other = estimator.sharing(detect_turns=False)
    assert other.networks is estimator.networks and not other.config.detect_turns
    with pytest.raises(ValueError, match="choose the networks"):
        estimator.sharing(model="synthetic-r18")


def test_the_truth_csv_reads_back(tmp_path, room):
    from uprightnet.video.synthetic import write_pano_videos

    folder = tmp_path / "panos"
    (folder / "images").mkdir(parents=True)
    from PIL import Image

    Image.fromarray(room).save(folder / "images" / "room.png")
    manifest = {"entries": [{"id": "room", "image": "images/room.png", "width": 1024, "height": 512,
                             "up_pano": [0.0, 1.0, 0.0]}]}  # fmt: skip
    import json

    (folder / "manifest.json").write_text(json.dumps(manifest))
    index = write_pano_videos(folder, tmp_path / "clips", paths=("tilt",), seconds=0.5, fps=10, size=(64, 48))
    assert len(index) == 1 and index[0]["frames"] == 5
    ups = read_truth(tmp_path / "clips" / index[0]["truth"])
    assert ups.shape == (5, 3) and np.allclose(np.linalg.norm(ups, axis=1), 1)
    assert len(list(read_frames(tmp_path / "clips" / index[0]["clip"]))) == 5


@pytest.mark.parametrize(
    "n, words",
    [
        (1, "every frame"),
        (2, "every 2nd frame"),
        (3, "every 3rd frame"),
        (11, "every 11th frame"),
        (21, "every 21st frame"),
        (22, "every 22nd frame"),
        (113, "every 113th frame"),
        (5, "every 5th frame"),
    ],
)
def test_the_summary_says_which_frames_were_estimated_in_words(n, words):
    from uprightnet.cli.video import _every

    assert _every(n) == words
