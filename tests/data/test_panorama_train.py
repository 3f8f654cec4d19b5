"""Real-panorama crops as training data: exact up vectors, group splits, native crop size."""

import json
import math

import numpy as np
import pytest
from PIL import Image

from uprightnet.data.datasets import ConcatSource, TrainView, open_source
from uprightnet.data.panorama import (
    CropConfig,
    PanoramaTrainSource,
    crop_panorama,
    crop_rotation,
    split_groups,
)
from uprightnet.geometry import pitch_roll_from_up
from uprightnet.training.config import DataConfig


@pytest.fixture
def panos(tmp_path):
    """Eight tiny panoramas in four groups, with a ring of bright columns (texture to crop)."""
    rng = np.random.default_rng(0)
    entries = []
    (tmp_path / "images").mkdir()
    for i in range(8):
        img = rng.integers(0, 255, (64, 128, 3), dtype=np.uint8)
        Image.fromarray(img).save(tmp_path / "images" / f"p{i}.png")
        tilt = np.array([0.01 * i, 1.0, 0.0])
        entries.append(
            {
                "id": f"p{i}",
                "image": f"images/p{i}.png",
                "width": 128,
                "height": 64,
                "group": f"g{i // 2}",
                "up_pano": (tilt / np.linalg.norm(tilt)).tolist(),
                "indoor": True,
            }
        )
    (tmp_path / "manifest.json").write_text(json.dumps({"name": "panos", "entries": entries}))
    return tmp_path


def test_crops_have_the_exact_up_of_their_rotation(panos):
    source = PanoramaTrainSource(panos, 16, CropConfig(width=32, height=24), split="all")
    for i in (0, 5, 11):
        s = source[i]
        p = source.panos[i % len(source.panos)]
        assert s["image"].shape == (24, 32, 3) and not s["mask"].any() and (s["normals"] == 0).all()
        # the up vector seen by the crop: the panorama's up in the camera frame of the crop
        pitch, roll = (
            math.degrees(float(a)) for a in pitch_roll_from_up(__import__("torch").tensor(s["up"]))
        )
        assert abs(pitch) <= 35.0 + 1.5 and abs(roll) <= 25.0 + 1.5
        assert np.linalg.norm(s["up"]) == pytest.approx(1.0)
        assert s["id"].startswith(p["id"])


def test_crop_pixels_follow_the_rotation(panos):
    # the crop is the panorama rendered through its own K and rotation, drawn from (seed, epoch, i)
    config = CropConfig(width=32, height=24)
    source = PanoramaTrainSource(panos, 4, config, split="all", seed=5)
    s = source[1]
    rng = np.random.default_rng([5, 0, 1])
    yaw = rng.uniform(-math.pi, math.pi)
    pitch, roll, hfov = (
        math.radians(r.sample(rng)) for r in (config.pitch_deg, config.roll_deg, config.hfov_deg)
    )
    assert s["K"][0, 0] == pytest.approx(16 / math.tan(hfov / 2))
    R = crop_rotation(yaw, pitch, roll)
    pano = np.asarray(Image.open(panos / source.panos[1]["image"]).convert("RGB"))
    np.testing.assert_array_equal(crop_panorama(pano, s["K"], R, (32, 24)), s["image"])
    up_pano = np.asarray(source.panos[1]["up_pano"])
    np.testing.assert_allclose(s["up"], R.T @ up_pano, atol=1e-12)


def test_epochs_give_new_crops_and_are_deterministic(panos):
    a = PanoramaTrainSource(panos, 8, CropConfig(width=32, height=24), split="all", seed=1)
    b = PanoramaTrainSource(panos, 8, CropConfig(width=32, height=24), split="all", seed=1)
    np.testing.assert_array_equal(a[3]["image"], b[3]["image"])
    first = a[3]["up"]
    a.set_epoch(1)
    assert not np.allclose(a[3]["up"], first)


def test_group_split_never_splits_a_group(panos):
    groups = [f"g{i // 2}" for i in range(8)]
    held = split_groups(groups, 0.3)
    assert held and all(g in {"g0", "g1", "g2", "g3"} for g in held)
    train = PanoramaTrainSource(panos, 4, split="train", val_fraction=0.3)
    val = PanoramaTrainSource(panos, 4, split="val", val_fraction=0.3)
    tg = {p["group"] for p in train.panos}
    vg = {p["group"] for p in val.panos}
    assert tg and vg and not tg & vg and len(train.panos) + len(val.panos) == 8
    with pytest.raises(ValueError):
        split_groups(groups, 1.5)


def test_train_view_keeps_native_crops_and_mixes_sources(panos):
    config = DataConfig(
        train=f"panos:{panos}+panos-val:{panos}",
        width=64,
        height=48,
        pano_length=6,
        val_limit=2,
        pano_val_fraction=0.3,
    )
    source = open_source(config.train, config)
    assert isinstance(source, ConcatSource) and len(source) == 8
    view = TrainView(source, (64, 48), fov_crop=(35.0, 45.0))
    item = view[7]
    assert tuple(item["image"].shape) == (3, 48, 64) and not item["mask"].any()
    # the crop's own K is kept (a FoV crop would have changed it)
    hfov = 2 * math.degrees(math.atan(32 / float(item["K"][0, 0])))
    assert 40.0 - 1e-6 <= hfov <= 100.0 + 1e-6


def test_crops_of_the_held_out_split_are_the_validation_panoramas(panos, tmp_path):
    from uprightnet.cli.main import main
    from uprightnet.data.manifest import read_manifest

    manifest = json.loads((panos / "manifest.json").read_text())
    for p in manifest["entries"]:
        p["group"] = p["id"]  # eight groups of one: the default 15% holds one out
    (panos / "manifest.json").write_text(json.dumps(manifest))
    val = {p["id"] for p in PanoramaTrainSource(panos, 4, split="val").panos}
    train = {p["id"] for p in PanoramaTrainSource(panos, 4, split="train").panos}
    seen = {}
    for split in ("val", "train"):
        out = tmp_path / f"crops_{split}"
        argv = ["pano-crops", "--panos", str(panos), "--out", str(out), "--per-pano", "2", "--size", "32x24"]
        assert main([*argv, "--split", split]) == 0
        header, entries = read_manifest(out)
        assert header["split"] == split
        seen[split] = {e.id.rsplit("_", 1)[0] for e in entries}
        assert len(entries) == 2 * len(seen[split])
    assert seen["val"] == val and seen["train"] == train and not val & train
