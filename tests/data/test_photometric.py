"""Photometric jitter: pixels change, geometry does not, and the draw is the seed's alone."""

import numpy as np
import pytest

from tests.helpers import ConstantSource
from uprightnet.data.photometric import Photometric, photometric_jitter

ALL = Photometric(p_colour=1.0, p_blur=1.0, p_noise=1.0, p_jpeg=1.0)


def _image(seed: int = 0, noise: float = 20.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ramp = np.linspace(40, 215, 64)[None, :, None] * np.ones((48, 1, 3))
    return np.clip(ramp + rng.normal(0, noise, (48, 64, 3)), 0, 255).astype(np.uint8)


def test_jitter_keeps_shape_and_dtype_changes_pixels_and_repeats_for_a_seed():
    image = _image()
    a = photometric_jitter(image, np.random.default_rng(3), ALL)
    b = photometric_jitter(image, np.random.default_rng(3), ALL)
    c = photometric_jitter(image, np.random.default_rng(4), ALL)
    assert a.shape == image.shape and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert np.abs(a.astype(int) - image).mean() > 2
    assert not np.array_equal(a, c)


def test_each_operation_off_leaves_the_image_alone():
    image = _image()
    off = Photometric(p_colour=0.0, p_blur=0.0, p_noise=0.0, p_jpeg=0.0)
    assert np.array_equal(photometric_jitter(image, np.random.default_rng(0), off), image)


def test_blur_smooths_and_noise_roughens():
    image, smooth = _image(), _image(noise=0.0)
    blur = Photometric(p_colour=0.0, p_blur=1.0, p_noise=0.0, p_jpeg=0.0, blur_sigma=(1.5, 1.5))
    noise = Photometric(p_colour=0.0, p_blur=0.0, p_noise=1.0, p_jpeg=0.0, noise_sigma=(0.05, 0.05))

    def roughness(x: np.ndarray) -> float:
        return float(np.abs(np.diff(x.astype(float), axis=1)).mean())

    assert roughness(photometric_jitter(image, np.random.default_rng(0), blur)) < 0.6 * roughness(image)
    assert roughness(photometric_jitter(smooth, np.random.default_rng(0), noise)) > 3 * roughness(smooth)


def test_train_view_jitters_at_its_rate_and_keeps_the_truth():
    from uprightnet.data.datasets import TrainView
    from uprightnet.training.config import DataConfig

    sample = {
        "image": _image(),
        "K": np.array([[40.0, 0.0, 31.5], [0.0, 40.0, 23.5], [0.0, 0.0, 1.0]]),
        "up": np.array([0.3, -0.9539392, 0.0]),
    }

    source = ConstantSource(sample, 100)
    plain = TrainView(source, (64, 48), None, seed=0)
    never = TrainView(source, (64, 48), None, seed=0, photometric=0.0)
    always = TrainView(source, (64, 48), None, seed=0, photometric=1.0)
    half = TrainView(source, (64, 48), None, seed=0, photometric=0.5)
    ref = plain[0]["image"]
    assert all(np.array_equal(never[i]["image"], ref) for i in range(10))
    jittered = [not np.array_equal(half[i]["image"], ref) for i in range(len(half))]
    assert 25 < sum(jittered) < 75
    item = always[7]
    assert not np.array_equal(item["image"], ref)
    assert np.array_equal(item["up"], plain[7]["up"]) and np.array_equal(item["K"], plain[7]["K"])
    assert np.array_equal(always[7]["image"], item["image"])  # the same draw for the same sample
    with pytest.raises(ValueError, match="photometric"):
        DataConfig(photometric=-0.1)
