"""Synthetic streets: the outdoor scenes of the generator (``SynthConfig.scene="streets"``)."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from uprightnet.data.manifest import read_manifest
from uprightnet.data.synthetic.config import Range, SynthConfig
from uprightnet.data.synthetic.mesh import Surface
from uprightnet.data.synthetic.sample import render_sample
from uprightnet.data.synthetic.streets import generate_street
from uprightnet.data.synthetic.textures import texture_bank
from uprightnet.data.synthetic.writer import write_dataset

STREETS = SynthConfig(width=64, height=48, spp=1, scene="streets")


def test_streets_generate_for_many_seeds():
    bank = texture_bank()
    skies = set()
    for i in range(12):  # both skies among them
        scene = generate_street(np.random.default_rng([5, i]), bank)
        surf = scene.mesh.surface
        for kind in (Surface.FLOOR, Surface.WALL, Surface.WINDOW, Surface.SKY, Surface.OBJECT):
            assert (surf == kind).any(), kind
        emitters = np.array([sum(m.emission) > 0 for m in scene.mesh.materials])[scene.mesh.material]
        assert (emitters == (surf == Surface.SKY)).all(), "the sky and the sun are the only emitters"
        assert np.isfinite(scene.mesh.triangles).all()
        assert scene.params["buildings"] >= 4
        # the buildings stand behind the sidewalks, clear of the road
        walls = scene.mesh.triangles[surf == Surface.WALL]
        assert np.abs(walls[..., 1]).min() >= scene.street.front - 1e-6
        skies.add(scene.params["sky"])
    assert skies == {"clear", "overcast"}


@pytest.fixture(scope="module")
def streets():
    up = replace(STREETS, camera=replace(STREETS.camera, pitch_deg=Range(10.0, 25.0)))
    return [render_sample(up, 3, i) for i in range(4)]


def test_street_ground_truth_is_off_the_sky_and_exact_on_the_ground(streets):
    sky_px = ground_px = 0
    for s in streets:
        sky = s.surface == Surface.SKY
        sky_px += sky.sum()
        assert not s.mask[sky].any() and (s.normals[sky] == 0).all() and (s.depth[sky] == 0).all()
        assert s.mask[~sky & (s.surface != Surface.NONE)].all()
        ground = s.surface == Surface.FLOOR
        ground_px += ground.sum()
        # the road and the sidewalks' tops face up; their kerbs (boxes of class FLOOR) face sideways
        cos = s.normals[ground] @ s.up
        assert (np.abs(cos - 1) < 1e-4).mean() > 0.9
        assert ((np.abs(cos - 1) < 1e-4) | (np.abs(cos) < 1e-4)).all()
        walls = s.surface == Surface.WALL
        np.testing.assert_allclose(s.normals[walls] @ s.up, 0, atol=1e-4)  # facades are vertical
        pitch, roll = s.pitch_roll_deg
        assert 10 - 1e-6 <= pitch <= 25 + 1e-6 and -20 <= roll <= 20
        assert s.image.std() > 5
        assert s.params["scene"] == "street"
    assert sky_px > 100 and ground_px > 0  # looking up, the sky shows


def test_street_datasets_are_written_under_their_own_name_and_resume(tmp_path):
    report = write_dataset(tmp_path, STREETS, 2, seed=4)
    assert report.written == [0, 1]
    header, entries = read_manifest(tmp_path)
    assert header["name"] == "uprightnet-synthetic-streets" and len(entries) == 2
    assert not any(e.indoor for e in entries)  # evaluation reports streets as outdoor
    assert json.loads((tmp_path / "synth.json").read_text())["config"]["scene"] == "streets"
    again = write_dataset(tmp_path, STREETS, 2, seed=4)
    assert again.skipped == [0, 1]
    # the same seed and index give another scene as rooms
    room = render_sample(replace(STREETS, scene="rooms"), 4, 0)
    street = render_sample(STREETS, 4, 0)
    assert not np.array_equal(room.image, street.image)


def test_a_rooms_dataset_written_before_streets_existed_still_resumes(tmp_path):
    config = SynthConfig(width=64, height=48, spp=1)
    write_dataset(tmp_path, config, 1, seed=2)
    spec = json.loads((tmp_path / "synth.json").read_text())
    del spec["config"]["scene"]  # as older versions wrote it
    (tmp_path / "synth.json").write_text(json.dumps(spec))
    assert write_dataset(tmp_path, config, 1, seed=2).skipped == [0]
    with pytest.raises(ValueError, match="another seed or configuration"):
        write_dataset(tmp_path, STREETS, 1, seed=2)


def test_scene_is_validated_and_the_cli_takes_it(tmp_path, capsys):
    from uprightnet.cli.main import main

    with pytest.raises(ValueError, match="scene"):
        SynthConfig(scene="forest")  # type: ignore[arg-type]
    out = tmp_path / "s"
    argv = ["synth", "--out", str(out), "--count", "1", "--size", "64x48", "--spp", "1", "--no-progress"]
    assert main([*argv, "--scene", "streets"]) == 0
    assert read_manifest(out)[0]["name"] == "uprightnet-synthetic-streets"
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main([*argv, "--scene", "forest"])
    assert "invalid choice" in capsys.readouterr().err


def test_street_cameras_look_far_enough():
    # most views reach past the camera's feet and show buildings (the sampler retries until so)
    far = [render_sample(STREETS, 9, i).params["view_distance_m"] >= 6.0 for i in range(6)]
    assert sum(far) >= 4
    assert math.isfinite(render_sample(STREETS, 9, 0).params["sun_elevation_deg"])
