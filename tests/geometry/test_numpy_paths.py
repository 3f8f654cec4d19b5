"""The geometry the estimator runs on numpy arrays gives torch's numbers, in numpy, without torch."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import torch

from uprightnet.geometry import (
    centred_intrinsics,
    centring_rotation,
    focal_for_fov,
    horizon_line,
    leveling_rotation,
    mirror,
    pitch_roll_from_up,
    quarter_turn,
    straighten_homography,
    up_from_pitch_roll,
    vertical_vanishing_point,
)
from uprightnet.geometry.looks import turned_looks, turns_from_logits
from uprightnet.geometry.vectors import normalize


def cameras(n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(2)
    K = np.zeros((n, 3, 3))
    K[:, 0, 0] = K[:, 1, 1] = rng.uniform(300, 900, n)
    K[:, 0, 2], K[:, 1, 2], K[:, 2, 2] = rng.uniform(280, 360, n), rng.uniform(200, 280, n), 1.0
    up = rng.normal(size=(n, 3)) + np.array([0.0, -3.0, 0.0])
    return K, up / np.linalg.norm(up, axis=-1, keepdims=True)


def same(got: object, want: torch.Tensor) -> None:
    assert isinstance(got, np.ndarray)
    np.testing.assert_allclose(got, want.numpy(), rtol=1e-12, atol=1e-12)


def test_camera_functions_answer_numpy_in_kind():
    K, up = cameras()
    Kt, upt = torch.from_numpy(K), torch.from_numpy(up)
    same(horizon_line(K, up), horizon_line(Kt, upt))
    same(vertical_vanishing_point(K, up), vertical_vanishing_point(Kt, upt))
    same(centring_rotation(K, 640, 480), centring_rotation(Kt, 640, 480))
    for turns in range(5):
        for got, want in zip(
            quarter_turn(K, 640, 480, turns), quarter_turn(Kt, 640, 480, turns), strict=True
        ):
            same(got, want)
    for got, want in zip(mirror(K, 640), mirror(Kt, 640), strict=True):
        same(got, want)
    for got, want in zip(pitch_roll_from_up(up), pitch_roll_from_up(upt), strict=True):
        same(got, want)
    same(normalize(up * 3.0), normalize(upt * 3.0))
    for remove_pitch in (False, True):
        same(leveling_rotation(up, remove_pitch), leveling_rotation(upt, remove_pitch))
        H, Ht = straighten_homography(K, up, remove_pitch), straighten_homography(Kt, upt, remove_pitch)
        assert isinstance(H, np.ndarray)
        np.testing.assert_allclose(H, Ht.numpy(), rtol=1e-12, atol=1e-9)  # two LAPACKs' inverses of K
    pitch, roll = pitch_roll_from_up(up)
    same(up_from_pitch_roll(pitch, roll), up_from_pitch_roll(torch.from_numpy(pitch), torch.from_numpy(roll)))
    same(centred_intrinsics(np.float64(500.0), 640, 480), centred_intrinsics(500.0, 640, 480))
    f = focal_for_fov(np.float64(math.radians(60)), 640)
    assert isinstance(f, np.floating) and f == pytest.approx(float(focal_for_fov(math.radians(60), 640)))


def test_a_plain_number_still_gives_a_tensor():
    assert isinstance(centred_intrinsics(500.0, 640, 480), torch.Tensor)
    assert isinstance(focal_for_fov(1.0, 640), torch.Tensor)


def test_the_turn_looks_combine_alike_in_numpy_and_torch():
    rng = np.random.default_rng(1)
    square = rng.random((2, 3, 8, 8)).astype(np.float32)
    for looks in (1, 2, 4):
        same(turned_looks(square, looks), turned_looks(torch.from_numpy(square), looks))
        logits = rng.normal(size=(looks * 2, 4))
        np.testing.assert_allclose(
            turns_from_logits(logits, looks),
            turns_from_logits(torch.from_numpy(logits), looks).numpy(),
            atol=1e-12,
        )


def test_the_numpy_path_imports_no_torch():
    code = (
        "import sys, numpy as np\n"
        "from uprightnet.geometry import centring_rotation, horizon_line, pitch_roll_from_up, quarter_turn\n"
        "from uprightnet.lines.fit import fit_up\n"
        "from uprightnet.lines.focal import intrinsics, search_focal\n"
        "K = intrinsics(500.0, 640, 480)\n"
        "centring_rotation(K, 640, 480); quarter_turn(K, 640, 480, 1)\n"
        "horizon_line(K, np.array([0.0, -1.0, 0.0]))\n"
        "pitch_roll_from_up(np.array([0.0, -1.0, 0.0]))\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
