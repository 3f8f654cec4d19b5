"""rotation_between (Kabsch) and pitch_roll_covariance: the geometry of a camera turning between frames."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uprightnet.geometry import (
    pitch_roll_covariance,
    pitch_roll_std,
    rotation_angle,
    rotation_between,
    up_from_pitch_roll,
)

RNG = np.random.default_rng(7)


def _random_rotation(angle_deg: float) -> np.ndarray:
    axis = RNG.standard_normal(3)
    axis /= np.linalg.norm(axis)
    a = np.radians(angle_deg)
    X = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * X + (1 - np.cos(a)) * X @ X  # Rodrigues


def test_the_worked_example_a_quarter_turn_about_z():
    a = np.array([[1.0, 0, 0], [0, 1, 0]])
    b = np.array([[0.0, 1, 0], [-1, 0, 0]])
    np.testing.assert_allclose(rotation_between(a, b), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


def test_a_rotation_is_recovered_from_noisy_rays_in_a_batch_and_in_torch():
    R = np.stack([_random_rotation(d) for d in (0.5, 4.0, 30.0)])  # (3, 3, 3)
    a = RNG.standard_normal((3, 200, 3))
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b = np.einsum("bij,bnj->bni", R, a) + 1e-4 * RNG.standard_normal(a.shape)
    found = rotation_between(a, b)
    assert found.shape == (3, 3, 3)
    err = np.degrees(rotation_angle(np.swapaxes(found, -1, -2) @ R))
    assert (err < 0.01).all()
    np.testing.assert_allclose(np.linalg.det(found), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        rotation_between(torch.from_numpy(a), torch.from_numpy(b)).numpy(), found, atol=1e-10
    )
    np.testing.assert_allclose(np.degrees(rotation_angle(R)), [0.5, 4.0, 30.0], atol=1e-9)


def test_a_mirror_image_gives_the_nearest_proper_rotation_never_a_reflection():
    a = RNG.standard_normal((50, 3))
    b = a * np.array([1.0, 1.0, -1.0])  # a reflection, no rotation maps a onto b
    found = rotation_between(a, b)
    assert np.linalg.det(found) == pytest.approx(1.0)


def test_weights_choose_which_directions_count():
    R = _random_rotation(10.0)
    a = RNG.standard_normal((40, 3))
    b = a @ R.T
    b[:10] = RNG.standard_normal((10, 3))  # ten wrong matches
    w = np.r_[np.zeros(10), np.ones(30)]
    assert np.degrees(rotation_angle(rotation_between(a, b, w).T @ R)) < 1e-6
    assert np.degrees(rotation_angle(rotation_between(a, b).T @ R)) > 0.5


def test_pitch_roll_covariance_is_the_inverse_of_pitch_roll_std():
    pitch, roll = np.radians([10.0, -35.0, 60.0]), np.radians([5.0, 170.0, -20.0])
    u = up_from_pitch_roll(pitch, roll)
    std = np.radians([[1.0, 0.2], [0.5, 3.0], [2.0, 2.0]])
    cov = pitch_roll_covariance(u, std)
    np.testing.assert_allclose(pitch_roll_std(u, cov), std, rtol=1e-9)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", cov, u), 0.0, atol=1e-15)  # tangent to the sphere
