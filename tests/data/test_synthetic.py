import json
import math
import os
import signal
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from uprightnet.data.manifest import load_arrays, pitch_roll_deg, read_manifest
from uprightnet.data.synthetic.camera import Camera, camera_rotation, intrinsics
from uprightnet.data.synthetic.config import EffectsConfig, Range, SynthConfig
from uprightnet.data.synthetic.dataset import SyntheticRooms
from uprightnet.data.synthetic.mesh import Material, MeshBuilder, Surface
from uprightnet.data.synthetic.render import PathTracer, RayScene
from uprightnet.data.synthetic.rooms import generate_room
from uprightnet.data.synthetic.sample import render_sample
from uprightnet.data.synthetic.textures import texture_bank
from uprightnet.data.synthetic.writer import DatasetMismatchError, _sigint_held, write_dataset
from uprightnet.geometry import up_from_pitch_roll

SMALL = SynthConfig(width=64, height=48, spp=1)


def test_camera_up_follows_the_convention():
    for yaw in (0.0, 1.0, -2.5):
        R = camera_rotation(yaw, math.radians(10), math.radians(5))
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        cam = Camera(intrinsics(64, 48, 1.0), R, np.zeros(3), 64, 48)
        np.testing.assert_allclose(cam.up, [0.08583, -0.98106, 0.17365], atol=1e-5)
    # a level camera with yaw 0 looks along world +x, its right is world -y
    R0 = camera_rotation(0.0, 0.0, 0.0)
    np.testing.assert_allclose(R0[:, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(R0[:, 0], [0, -1, 0], atol=1e-12)


def test_rooms_generate_for_many_seeds():
    bank = texture_bank()
    shapes = set()
    for i in range(50):  # both shapes among them
        scene = generate_room(np.random.default_rng([3, i]), bank)
        surf = scene.mesh.surface
        assert (
            (surf == Surface.FLOOR).any() and (surf == Surface.WALL).any() and (surf == Surface.CEILING).any()
        )
        emitters = np.array([sum(m.emission) > 0 for m in scene.mesh.materials])[scene.mesh.material]
        assert emitters.any(), "every room has a light source"
        assert np.isfinite(scene.mesh.triangles).all()
        shapes.add(scene.params["room_shape"])
    assert shapes == {"rectangle", "L"}


@pytest.fixture(scope="module")
def samples():
    looking_up = replace(SMALL, camera=replace(SMALL.camera, pitch_deg=Range(15.0, 30.0)))
    looking_down = replace(SMALL, camera=replace(SMALL.camera, pitch_deg=Range(-30.0, -15.0)))
    return [render_sample(c, 7, i) for c in (looking_up, looking_down) for i in range(3)]


def test_floor_normals_equal_up_and_ceiling_normals_minus_up(samples):
    floor_px = ceiling_px = 0
    for s in samples:
        floor = s.surface == Surface.FLOOR
        ceiling = s.surface == Surface.CEILING
        floor_px += floor.sum()
        ceiling_px += ceiling.sum()
        np.testing.assert_allclose(s.normals[floor], np.broadcast_to(s.up, (floor.sum(), 3)), atol=1e-4)
        np.testing.assert_allclose(s.normals[ceiling], np.broadcast_to(-s.up, (ceiling.sum(), 3)), atol=1e-4)
        assert s.mask.all()  # closed rooms: every pixel sees a surface
        np.testing.assert_allclose(np.linalg.norm(s.normals, axis=-1), 1, atol=1e-5)
    assert floor_px > 100 and ceiling_px > 100


def test_sample_records_consistent_camera(samples):
    for s in samples:
        pitch, roll = s.pitch_roll_deg
        assert -30 <= pitch <= 30 and -20 <= roll <= 20
        np.testing.assert_allclose(
            up_from_pitch_roll(torch.tensor(math.radians(pitch)), torch.tensor(math.radians(roll))).numpy(),
            s.up,
            atol=1e-6,
        )
        vfov = 2 * math.degrees(math.atan(24 / s.K[1, 1]))
        assert 35 - 1e-6 <= vfov <= 60 + 1e-6
        assert s.image.dtype == np.uint8 and s.image.shape == (48, 64, 3)
        assert s.image.std() > 5  # not a blank frame


def plain_room(height=2.6):
    bank = texture_bank()
    mb = MeshBuilder()
    m = mb.material(Material(bank.kinds["flat"][0], (0.7, 0.7, 0.7)))
    light = mb.material(Material(bank.kinds["flat"][0], emission=(5.0, 5.0, 5.0)))
    w, d = 4.0, 3.0
    mb.add_quad(np.zeros(3), [w, 0, 0], [0, d, 0], m, Surface.FLOOR)
    mb.add_quad([0, 0, height], [w, 0, 0], [0, d, 0], light, Surface.CEILING)
    mb.add_quad(np.zeros(3), [w, 0, 0], [0, 0, height], m, Surface.WALL)  # y = 0
    mb.add_quad([w, 0, 0], [0, d, 0], [0, 0, height], m, Surface.WALL)  # x = w
    mb.add_quad([0, d, 0], [w, 0, 0], [0, 0, height], m, Surface.WALL)  # y = d
    mb.add_quad(np.zeros(3), [0, d, 0], [0, 0, height], m, Surface.WALL)  # x = 0
    return mb.build()


def test_rendered_vertical_edge_passes_through_the_vertical_vanishing_point():
    mesh = plain_room()
    # look at the corner (4, 0) from inside the room, pitched up 25 degrees and rolled 10
    pos = np.array([1.5, 2.0, 1.3])
    yaw = math.atan2(0 - pos[1], 4 - pos[0])
    cam = Camera(
        intrinsics(160, 120, math.radians(60)),
        camera_rotation(yaw, math.radians(25), math.radians(10)),
        pos,
        160,
        120,
    )
    out = PathTracer(texture_bank(), spp=1, bounces=0, denoise=False).render(
        RayScene(mesh), cam, np.random.default_rng(0)
    )
    n_a = cam.R_wc.T @ np.array([0.0, 1.0, 0.0])  # the wall y = 0, facing the camera
    n_b = cam.R_wc.T @ np.array([-1.0, 0.0, 0.0])  # the wall x = 4
    pts = []
    for y in range(out.normals.shape[0]):
        row = out.normals[y]
        on_a = np.abs(row - n_a).sum(1) < 1e-4
        on_b = np.abs(row - n_b).sum(1) < 1e-4
        change = np.flatnonzero(on_a[:-1] & on_b[1:]) if on_a.any() and on_b.any() else []
        change = np.concatenate([change, np.flatnonzero(on_b[:-1] & on_a[1:])])
        if len(change) == 1:
            pts.append((change[0] + 0.5, y))
    assert len(pts) > 40, "the corner must be seen over most rows"
    pts = np.array(pts)
    # fit the edge x = a y + b and test it against the vertical vanishing point K up
    a, b = np.polyfit(pts[:, 1], pts[:, 0], 1)
    vvp = cam.K @ cam.up
    vx, vy = vvp[0] / vvp[2], vvp[1] / vvp[2]
    line = np.array([1.0, -a, -b]) / math.hypot(1, a)  # x - a y - b = 0, unit normal
    ym = pts[:, 1].mean()
    mid = np.array([a * ym + b, ym])
    to_vvp = np.array([vx, vy]) - mid
    edge = np.array([a, 1.0])
    cos = abs(to_vvp @ edge) / (np.linalg.norm(to_vvp) * np.linalg.norm(edge))
    assert math.degrees(math.acos(min(cos, 1.0))) < 0.3  # the edge points at K up
    # and the projected 3D corner is the same line
    proj = cam.project(np.array([[4.0, 0.0, 0.2], [4.0, 0.0, 2.4]]))
    for x, y in proj:
        assert abs(line @ [x, y, 1]) < 1.0


def test_write_dataset_is_deterministic_across_worker_counts(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    write_dataset(one, SMALL, 3, seed=5, workers=1)
    write_dataset(two, SMALL, 3, seed=5, workers=2)
    for sub in ("images", "normals", "meta"):
        names = sorted(p.name for p in (one / sub).iterdir())
        assert names == sorted(p.name for p in (two / sub).iterdir()) and len(names) == 3
        for name in names:
            assert (one / sub / name).read_bytes() == (two / sub / name).read_bytes(), f"{sub}/{name}"
    assert json.loads((one / "manifest.json").read_text()) == json.loads((two / "manifest.json").read_text())


def test_disk_format_round_trips(tmp_path):
    config = replace(SMALL, write_depth=True)
    write_dataset(tmp_path, config, 2, seed=11)
    header, entries = read_manifest(tmp_path)
    assert header["count"] == 2 and header["seed"] == 11
    for entry in entries:
        s = render_sample(config, 11, int(entry.id))
        arrays = load_arrays(tmp_path, entry)
        np.testing.assert_array_equal(arrays["image"], s.image)
        np.testing.assert_allclose(arrays["normals"], s.normals, atol=1e-3)
        np.testing.assert_array_equal(arrays["mask"], s.mask)
        np.testing.assert_allclose(arrays["depth"], s.depth, rtol=1e-3)
        np.testing.assert_allclose(entry.K, s.K, atol=1e-5)
        np.testing.assert_allclose(entry.up, s.up, atol=1e-7)
        assert (entry.pitch_deg, entry.roll_deg) == pytest.approx(pitch_roll_deg(entry.up), abs=1e-5)
        assert entry.width == 64 and entry.height == 48 and entry.indoor


@pytest.mark.skipif(not hasattr(signal, "pthread_sigmask"), reason="POSIX signal masks")
def test_ctrl_c_while_the_pool_starts_is_held_and_raised_on_release():
    events = []
    with pytest.raises(KeyboardInterrupt):
        with _sigint_held() as release:
            os.kill(os.getpid(), signal.SIGINT)  # the Ctrl-C arrives while held: nothing raised yet
            time.sleep(0.05)
            events.append("held")
            release()  # raised here
            events.append("after release")
    assert events == ["held"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    with _sigint_held() as release:  # no Ctrl-C: nothing raised, also when released twice
        release()


def test_writer_resumes_without_rerendering(tmp_path):
    first = write_dataset(tmp_path, SMALL, 2, seed=1)
    assert first.written == [0, 1]
    stamp = (tmp_path / "images" / "000000.png").stat().st_mtime_ns
    # an interrupted sample: files without the meta record that marks completion
    (tmp_path / "images" / ".000002.tmp99.png").write_bytes(b"partial")
    second = write_dataset(tmp_path, SMALL, 3, seed=1)
    assert second.skipped == [0, 1] and second.written == [2]
    assert (tmp_path / "images" / "000000.png").stat().st_mtime_ns == stamp
    assert read_manifest(tmp_path)[0]["count"] == 3
    with pytest.raises(DatasetMismatchError):
        write_dataset(tmp_path, SMALL, 3, seed=2)


def test_dataset_renders_on_the_fly_with_fov_crop():
    ds = SyntheticRooms(SMALL, seed=7, length=3, fov_crop=(35.0, 45.0))
    item = ds[1]
    s = render_sample(SMALL, 7, 1)
    assert item["image"].shape == (3, 48, 64) and item["normals"].shape == (3, 48, 64)
    assert item["mask"].dtype == torch.bool
    np.testing.assert_allclose(item["up"].numpy(), s.up, atol=1e-6)  # a crop does not rotate the camera
    vfov = 2 * math.degrees(math.atan((48 / 2) / item["K"][1, 1].item()))
    assert 34 <= vfov <= 46
    plain = SyntheticRooms(SMALL, seed=7, length=3)[1]
    np.testing.assert_array_equal((plain["image"] * 255).round().byte().permute(1, 2, 0).numpy(), s.image)
    with pytest.raises(IndexError):
        ds[3]


def test_config_validation():
    with pytest.raises(ValueError):
        Range(2.0, 1.0)
    with pytest.raises(ValueError):
        SynthConfig(width=8)
    r = Range(0.0, 1.0, "normal")
    values = [r.sample(np.random.default_rng(i)) for i in range(200)]
    assert min(values) >= 0 and max(values) <= 1 and abs(np.mean(values) - 0.5) < 0.05
    assert EffectsConfig(enabled=False).enabled is False


def test_synth_cli(tmp_path, capsys):
    from uprightnet.cli.main import main

    out = tmp_path / "s"
    assert (
        main(["synth", "--out", str(out), "--count", "2", "--size", "64x48", "--spp", "1", "--no-progress"])
        == 0
    )
    assert "2 written" in capsys.readouterr().out
    assert read_manifest(out)[0]["count"] == 2
    assert main(["synth", "--out", str(out), "--count", "2", "--size", "64x48", "--seed", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "another seed or configuration" in err and len(err.splitlines()) == 1
    assert main(["synth", "--out", str(tmp_path / "t"), "--count", "1", "--size", "64"]) == 2
    (tmp_path / "file").write_text("x")
    assert main(["synth", "--out", str(tmp_path / "file"), "--count", "1", "--size", "64x48"]) == 2
    assert Path(out / "manifest.json").exists()
    level = tmp_path / "level"
    argv = ["synth", "--out", str(level), "--count", "2", "--size", "64x48", "--spp", "1", "--pitch", "0,0"]
    assert main([*argv, "--roll=-1,1", "--no-progress"]) == 0
    for entry in read_manifest(level)[1]:
        assert abs(entry.pitch_deg) < 1e-6 and abs(entry.roll_deg) <= 1 + 1e-6
    assert main(["synth", "--out", str(level), "--count", "1", "--pitch", "5"]) == 2


def test_camera_parameters_follow_the_configured_distributions_unselected():
    # pitch, roll and FoV are the first draws of the camera stream: the position retries that
    # follow cannot bias them (a view-quality filter on them would skew the distributions)
    from uprightnet.data.synthetic.sample import sample_camera

    bank = texture_bank()
    cfg = SMALL.camera
    for i in range(5):
        scene = generate_room(np.random.default_rng([4, i]), bank)
        cam, params = sample_camera(np.random.default_rng(i), scene.room, RayScene(scene.mesh), cfg, 64, 48)
        replay = np.random.default_rng(i)
        pitch, roll, vfov = (r.sample(replay) for r in (cfg.pitch_deg, cfg.roll_deg, cfg.vfov_deg))
        np.testing.assert_allclose(pitch_roll_deg(cam.up), (pitch, roll), atol=1e-9)
        assert params["vfov_deg"] == pytest.approx(vfov)
        inside = any(
            a <= cam.position[0] <= c and b <= cam.position[1] <= d for a, b, c, d in scene.room.rects
        )
        assert inside and 0 < cam.position[2] < scene.room.height
