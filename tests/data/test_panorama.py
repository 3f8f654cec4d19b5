import math
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from uprightnet.data.manifest import read_manifest, read_manifest_raw
from uprightnet.data.panorama import CropConfig, D, PanoramaCrops, crop_panorama, crop_rotation, yaw_rotation
from uprightnet.geometry import leveling_rotation, up_from_pitch_roll

REAL = Path(__file__).resolve().parents[3] / "shared" / "realdata"
needs_real = pytest.mark.skipif(not (REAL / "panos_dev").exists(), reason="shared/realdata is not here")


def test_level_crop_with_zero_yaw_looks_at_the_centre_column():
    pano = np.zeros((64, 128, 3), np.uint8)
    pano[:, 63:65] = 255  # a bright vertical stripe at lon = 0
    K = np.array([[20.0, 0, 15.5], [0, 20.0, 11.5], [0, 0, 1]])
    img = crop_panorama(pano, K, crop_rotation(0.0, 0.0, 0.0), (32, 24))
    cols = img[..., 0].mean(0)
    assert abs(int(np.argmax(cols)) - 15.5) <= 1
    # turning right (positive yaw) moves the stripe to the left of the image
    img = crop_panorama(pano, K, crop_rotation(math.radians(20), 0.0, 0.0), (32, 24))
    assert np.argmax(img[..., 0].mean(0)) < 10


def test_crop_ground_truth_follows_the_convention():
    rng = np.random.default_rng(0)
    pano = rng.integers(0, 255, (32, 64, 3), dtype=np.uint8)
    cfg = CropConfig(width=32, height=24)
    from uprightnet.data.panorama import random_crop

    for i in range(5):
        crop = random_crop(pano, np.array([0.0, 1.0, 0.0]), np.random.default_rng(i), cfg)
        replay = np.random.default_rng(i)
        replay.uniform(-math.pi, math.pi)
        pitch, roll = math.radians(cfg.pitch_deg.sample(replay)), math.radians(cfg.roll_deg.sample(replay))
        np.testing.assert_allclose(
            crop["up"], up_from_pitch_roll(torch.tensor(pitch), torch.tensor(roll)).numpy(), atol=1e-6
        )
    tilted = np.array([0.01, 1.0, -0.02])
    R = crop_rotation(0.3, 0.1, -0.2)
    crop = random_crop(pano, tilted, np.random.default_rng(9), cfg)
    assert abs(np.linalg.norm(crop["up"]) - 1) < 1e-12
    assert R.T @ R == pytest.approx(np.eye(3))


@needs_real
def test_crops_match_the_dev_crops_cut_from_the_same_panoramas():
    """For one dev crop per panorama: with its K and up, some yaw reproduces the image closely."""
    panos = {e["id"]: e for e in read_manifest_raw(REAL / "panos_dev")["entries"]}
    _, crops = read_manifest(REAL / "pano_crops_dev")
    seen = set()
    for e in crops:
        pid = e.id.rsplit("_", 1)[0]
        if pid in seen:
            continue
        seen.add(pid)
        pano = np.asarray(Image.open(REAL / "panos_dev" / panos[pid]["image"]).convert("RGB"))
        ref = (
            Image.open(REAL / "pano_crops_dev" / e.image)
            .convert("RGB")
            .resize((160, 120), Image.Resampling.BILINEAR)
        )
        ref = np.asarray(ref).astype(float)
        s = 160 / e.width
        K = np.array(
            [
                [e.K[0, 0] * s, 0, (e.K[0, 2] + 0.5) * s - 0.5],
                [0, e.K[1, 1] * s, (e.K[1, 2] + 0.5) * s - 0.5],
                [0, 0, 1],
            ]
        )
        L = leveling_rotation(torch.tensor(e.up)).numpy()

        def err(yaw, K=K, L=L, pano=pano, ref=ref):
            return np.abs(
                crop_panorama(pano, K, yaw_rotation(yaw) @ D @ L, (160, 120)).astype(float) - ref
            ).mean()

        coarse = np.radians(np.arange(-180, 180, 3.0))
        errors = np.array([err(y) for y in coarse])
        best = coarse[errors.argmin()]
        fine = min(err(y) for y in best + np.radians(np.arange(-3, 3, 0.25)))
        assert fine < 6.0, f"{e.id}: no yaw reproduces the crop (best mean abs error {fine:.1f})"
        assert fine < 0.15 * np.median(errors)
    assert len(seen) == len(panos)


@needs_real
def test_panorama_crops_dataset_is_deterministic():
    ds = PanoramaCrops(REAL / "panos_dev", per_pano=2, seed=3, config=CropConfig(width=64, height=48))
    assert len(ds) == 12
    a, b = (
        ds[5],
        PanoramaCrops(REAL / "panos_dev", per_pano=2, seed=3, config=CropConfig(width=64, height=48))[5],
    )
    np.testing.assert_array_equal(a["image"], b["image"])
    np.testing.assert_array_equal(a["up"], b["up"])
    assert a["image"].shape == (48, 64, 3) and a["id"].endswith("_01")


@needs_real
def test_pano_crops_cli_writes_a_manifest_set(tmp_path):
    from uprightnet.cli.main import main

    out = tmp_path / "crops"
    assert (
        main(
            [
                "pano-crops",
                "--panos",
                str(REAL / "panos_dev"),
                "--out",
                str(out),
                "--per-pano",
                "1",
                "--size",
                "64x48",
                "--pitch=-5,5",
            ]
        )
        == 0
    )
    header, entries = read_manifest(out)
    assert header["count"] == 6 and len(entries) == 6
    for e in entries:
        assert abs(e.pitch_deg) <= 5 + 1.0  # up to the panoramas' measured residual tilt
        assert (out / e.image).exists() and e.width == 64
    assert main(["pano-crops", "--panos", str(tmp_path), "--out", str(out)]) == 2
