import math

import pytest
import torch

from uprightnet import pitch_roll_from_up, up_from_pitch_roll
from uprightnet.geometry import angular_error, pitch_roll_errors, wrap_angle

rad = math.radians


def test_worked_example_up_from_pitch_roll(dtype):
    up = up_from_pitch_roll(torch.tensor(rad(10), dtype=dtype), torch.tensor(rad(5), dtype=dtype))
    expected = torch.tensor([0.08583, -0.98106, 0.17365], dtype=dtype)
    assert up.dtype == dtype
    torch.testing.assert_close(up, expected, atol=1e-5, rtol=0)


def test_worked_example_pitch_roll_from_up():
    up = torch.tensor([0.08583, -0.98106, 0.17365], dtype=torch.float64)
    pitch, roll = pitch_roll_from_up(up / up.norm())
    assert math.degrees(pitch) == pytest.approx(10, abs=1e-3)
    assert math.degrees(roll) == pytest.approx(5, abs=1e-3)


def test_level_camera_and_signs():
    level = up_from_pitch_roll(0.0, 0.0)
    torch.testing.assert_close(level, torch.tensor([0.0, -1.0, 0.0]))
    # looking up: the up vector gains a forward (+z) component
    assert up_from_pitch_roll(rad(20), 0.0)[2] > 0
    # positive roll: up tilts towards +x (the horizon descends to the right)
    assert up_from_pitch_roll(0.0, rad(20))[0] > 0


def test_round_trip_batched(dtype):
    g = torch.Generator().manual_seed(0)
    pitch = (torch.rand(4, 5, generator=g, dtype=dtype) - 0.5) * math.pi * 0.99
    roll = (torch.rand(4, 5, generator=g, dtype=dtype) * 2 - 1) * math.pi * 0.999
    up = up_from_pitch_roll(pitch, roll)
    assert up.shape == (4, 5, 3)
    torch.testing.assert_close(up.norm(dim=-1), torch.ones(4, 5, dtype=dtype))
    p2, r2 = pitch_roll_from_up(up)
    tol = 1e-5 if dtype == torch.float32 else 1e-10
    torch.testing.assert_close(p2, pitch, atol=tol, rtol=0)
    torch.testing.assert_close(wrap_angle(r2 - roll), torch.zeros_like(roll), atol=tol, rtol=0)


def test_scalar_and_mixed_inputs():
    up = up_from_pitch_roll(torch.tensor([0.1, 0.2]), 0.3)
    assert up.shape == (2, 3)
    assert up_from_pitch_roll(0.1, 0.2).shape == (3,)


def test_pitch_roll_from_up_bad_shape():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        pitch_roll_from_up(torch.zeros(4, 2))


def test_pitch_gradient_finite_at_pole():
    up = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64, requires_grad=True)
    pitch, roll = pitch_roll_from_up(up)
    (pitch + roll).backward()
    assert torch.isfinite(up.grad).all()


def test_wrap_angle():
    x = torch.tensor([0.0, math.pi, -math.pi, 1.5 * math.pi, -1.5 * math.pi, 7 * math.pi])
    expected = torch.tensor([0.0, math.pi, math.pi, -0.5 * math.pi, 0.5 * math.pi, math.pi])
    torch.testing.assert_close(wrap_angle(x), expected)


def test_angular_error_known_values(dtype):
    a = torch.tensor([[0.0, -1.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]], dtype=dtype)
    b = torch.tensor([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0]], dtype=dtype)
    err = angular_error(a, b)
    torch.testing.assert_close(err, torch.tensor([math.pi / 2, 0.0, math.pi], dtype=dtype))
    # accurate for tiny angles, where acos(dot) loses all digits in float32
    small = up_from_pitch_roll(torch.tensor(1e-4, dtype=dtype), torch.tensor(0.0, dtype=dtype))
    assert angular_error(small, a[0]).item() == pytest.approx(1e-4, rel=1e-3)


def test_pitch_roll_errors_wrap_roll():
    a = up_from_pitch_roll(torch.tensor(rad(3)), torch.tensor(rad(179)))
    b = up_from_pitch_roll(torch.tensor(rad(-2)), torch.tensor(rad(-179)))
    dp, dr = pitch_roll_errors(a, b)
    assert math.degrees(dp) == pytest.approx(5, abs=1e-4)
    assert math.degrees(dr) == pytest.approx(2, abs=1e-3)
