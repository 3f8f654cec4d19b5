"""The upright-photos source: its fixed split and its crops (a small folder in its format)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from uprightnet.data.datasets import open_source
from uprightnet.data.manifest import ManifestError
from uprightnet.data.photos import VAL_DATASETS, UprightPhotoSource, photo_split, read_photos
from uprightnet.training.config import DataConfig


def _folder(tmp_path, datasets):
    (tmp_path / "images").mkdir()
    entries = []
    for i, dataset in enumerate(datasets):
        rgb = np.zeros((300, 200) if i % 2 else (200, 500), np.uint8)
        rgb[: rgb.shape[0] // 3] = 255  # a bright top third: which way is up is visible
        name = f"images/p{i:03d}.jpg"
        Image.fromarray(np.stack([rgb] * 3, -1)).save(tmp_path / name)
        entries.append({"id": f"{dataset}_{i}", "image": name, "dataset": dataset, "ambiguous": False})
    (tmp_path / "manifest.json").write_text(json.dumps({"entries": entries}))
    return tmp_path


def test_split_holds_out_whole_datasets_and_a_fifth_of_the_large_ones():
    assert all(photo_split({"id": f"x{i}", "dataset": VAL_DATASETS[0]}) == "val" for i in range(50))
    assert all(photo_split({"id": f"x{i}", "dataset": "CamVid"}) == "train" for i in range(50))
    shares = [photo_split({"id": f"bsds_{i}", "dataset": "BSDS500"}) == "val" for i in range(2000)]
    assert 0.16 < np.mean(shares) < 0.24
    # by the id, not by the order: the same photo is on the same side however the list is read
    assert photo_split({"id": "bsds_7", "dataset": "BSDS500"}) == photo_split(
        {"dataset": "BSDS500", "id": "bsds_7"}
    )


def test_splits_are_disjoint_and_cover_the_folder(tmp_path):
    folder = _folder(tmp_path, ["BSDS500"] * 12 + ["Urban100"] * 3 + ["CamVid"] * 3)
    train, val = read_photos(folder, "train"), read_photos(folder, "val")
    ids = {e["id"] for e in train}, {e["id"] for e in val}
    assert not ids[0] & ids[1] and len(ids[0] | ids[1]) == 18
    assert {e["dataset"] for e in val} >= {"Urban100"} and "CamVid" not in {e["dataset"] for e in val}
    with pytest.raises(ValueError, match="split"):
        read_photos(folder, "test")


def test_a_manifest_of_another_kind_is_refused(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"entries": [{"id": "a", "image": "a.jpg"}]}))
    with pytest.raises(ManifestError, match="not an upright-photos entry"):
        read_photos(tmp_path)


def test_crops_are_at_the_training_size_and_upright(tmp_path):
    folder = _folder(tmp_path, ["CamVid"] * 4)
    source = UprightPhotoSource(folder, (64, 48), "train", seed=3, length=10)
    assert len(source) == 10
    for i in range(10):
        item = source[i]
        image = item["image"]
        assert image.shape == (48, 64, 3) and item["native_crop"]
        assert image[:4].mean() >= image[-4:].mean()  # the bright top stays at the top: never turned
    again = UprightPhotoSource(folder, (64, 48), "train", seed=3, length=10)
    assert np.array_equal(again[5]["image"], source[5]["image"])  # the same crop for (seed, epoch, index)
    source.set_epoch(1)
    assert not np.array_equal(again[5]["image"], source[5]["image"])  # a new crop every epoch
    with pytest.raises(IndexError):
        source[10]


def test_the_data_spec_opens_both_splits(tmp_path):
    folder = _folder(tmp_path, ["CamVid"] * 3 + ["Kodak24"] * 2)
    config = DataConfig(width=64, height=48, photo_length=7)
    assert len(open_source(f"photos:{folder}", config)) == 7
    assert len(open_source(f"photos-val:{folder}", config)) == 2  # every held-out photo, once
