"""An uncertainty that tells the truth: where the lines and the network disagree, or the answer
rests on few lines, the estimate is weak and its sigma covers the other answer."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from PIL import Image

from uprightnet.data.images import load_image
from uprightnet.data.synthetic.config import Range, SynthConfig
from uprightnet.data.synthetic.sample import render_sample
from uprightnet.geometry import pitch_roll_from_up
from uprightnet.inference import Estimator


@pytest.fixture(scope="module")
def estimator() -> Estimator:
    return Estimator()


def _within(est, pitch: float, roll: float, sigmas: float = 2.0) -> bool:
    droll = math.remainder(est.roll - roll, 2 * math.pi)
    return abs(est.pitch - pitch) <= sigmas * est.sigma_pitch and abs(droll) <= sigmas * est.sigma_roll


def test_a_wall_looking_up_at_the_sky_is_weak_or_within_two_sigma(estimator):
    """Synthetic streets seen from below (pitch 40-55 deg, 64x48: a facade and the sky, few lines):
    before, half of these came back confidently wrong (16-65 deg off, sigma 1-11 deg, not weak)."""
    config = SynthConfig(width=64, height=48, spp=1, scene="streets")
    config = replace(config, camera=replace(config.camera, pitch_deg=Range(40.0, 55.0)))
    for i in range(8):
        s = render_sample(config, 5, i)
        est = estimator.estimate(s.image, K=s.K)
        pitch, roll = (float(a) for a in pitch_roll_from_up(torch.as_tensor(s.up, dtype=torch.float64)))
        assert est.weak or _within(est, pitch, roll), (i, est.pitch_deg, est.roll_deg, est.sigma_deg)


def test_a_tiny_portrait_stored_four_ways_agrees_with_itself_or_is_weak(estimator, tmp_path):
    """The cameraman at 128 px, stored upright and turned with EXIF orientations 3, 6 and 8 that
    turn it back: the same picture, so any two answers agree within two combined sigmas unless one
    is weak (before: pitch -14.0 and -20.7 deg, each +- 1.4, none weak)."""
    skimage_data = pytest.importorskip("skimage.data")
    gray = skimage_data.camera()
    picture = Image.fromarray(np.stack([gray] * 3, -1))
    picture.thumbnail((128, 128))
    stored = {
        1: None,
        3: Image.Transpose.ROTATE_180,
        6: Image.Transpose.ROTATE_90,
        8: Image.Transpose.ROTATE_270,
    }
    estimates = []
    for orientation, transpose in stored.items():
        exif = Image.Exif()
        exif[0x0112] = orientation
        path = tmp_path / f"portrait-{orientation}.jpg"
        (picture if transpose is None else picture.transpose(transpose)).save(path, exif=exif.tobytes())
        loaded = load_image(path)
        assert loaded.rgb.shape == (128, 128, 3)
        estimates.append(estimator.estimate(loaded))
    for a, b in itertools.combinations(estimates, 2):
        if a.weak or b.weak:
            continue
        dp, dr = abs(a.pitch - b.pitch), abs(math.remainder(a.roll - b.roll, 2 * math.pi))
        assert dp <= 2 * math.hypot(a.sigma_pitch, b.sigma_pitch), (a.pitch_deg, b.pitch_deg)
        assert dr <= 2 * math.hypot(a.sigma_roll, b.sigma_roll), (a.roll_deg, b.roll_deg)


def test_a_weak_answer_in_doubt_covers_the_other_answer(estimator, tmp_path):
    """Where the estimate is in doubt, its reason says so and its sigma reaches the other answer;
    an estimate whose lines and network agree stays strong (the shipped example room)."""
    from uprightnet.examples import example_path

    room = estimator.estimate(load_image(example_path()))
    assert not room.weak and room.sigma_deg[0] < 3
    skimage_data = pytest.importorskip("skimage.data")
    picture = Image.fromarray(np.stack([skimage_data.camera()] * 3, -1))
    picture.thumbnail((128, 128))
    est = estimator.estimate(np.asarray(picture))
    assert est.weak and ("apart" in est.reason or "favour" in est.reason or "rests on" in est.reason)
    assert max(est.sigma_deg) > 5
