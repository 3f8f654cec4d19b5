import math

import numpy as np
import pytest
import torch

from tests.helpers import random_unit
from uprightnet import (
    horizon_line,
    leveling_rotation,
    straighten_homography,
    up_from_pitch_roll,
    vertical_vanishing_point,
)
from uprightnet.geometry import (
    centred_intrinsics,
    extent_for_fov,
    focal_for_fov,
    fov_for_focal,
    horizon_parameters,
    mirror,
    pitch_roll_from_up,
    quarter_turn,
    up_from_horizon,
)

K = torch.tensor([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]], dtype=torch.float64)


def row_at_centre_column(line):
    return -(line[0] * 319.5 + line[2]) / line[1]


def test_worked_example_horizon_level():
    line = horizon_line(K, torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64))
    torch.testing.assert_close(line, torch.tensor([0.0, -1.0, 239.5], dtype=torch.float64))
    assert torch.linalg.vector_norm(line[:2]).item() == pytest.approx(1.0)


def test_worked_example_horizon_pitched_up():
    up = up_from_pitch_roll(torch.tensor(math.radians(10), dtype=torch.float64), 0.0)
    line = horizon_line(K, up)
    assert row_at_centre_column(line).item() == pytest.approx(327.66, abs=0.01)


def test_horizon_contains_images_of_horizontal_directions():
    g = torch.Generator().manual_seed(0)
    up = random_unit(20, generator=g)
    up[:, 1] = -up[:, 1].abs() - 0.5  # keep the horizon in front of the camera
    up = up / up.norm(dim=-1, keepdim=True)
    d = torch.linalg.cross(up, random_unit(20, generator=g))  # horizontal directions
    x = (K @ d.unsqueeze(-1)).squeeze(-1)
    line = horizon_line(K.expand(20, 3, 3), up)
    torch.testing.assert_close((line * x).sum(-1), torch.zeros(20, dtype=torch.float64))


def test_horizon_rolled_descends_to_the_right():
    up = up_from_pitch_roll(0.0, torch.tensor(math.radians(10), dtype=torch.float64))
    line = horizon_line(K, up)
    y_left = -(line[0] * 0 + line[2]) / line[1]
    y_right = -(line[0] * 639 + line[2]) / line[1]
    assert y_right > y_left
    slope = (y_right - y_left) / 639
    assert math.degrees(math.atan(slope)) == pytest.approx(10, abs=1e-6)


def test_vertical_vanishing_point():
    level = vertical_vanishing_point(K, torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64))
    torch.testing.assert_close(level, torch.tensor([0.0, -500.0, 0.0], dtype=torch.float64))
    up = up_from_pitch_roll(torch.tensor(math.radians(30), dtype=torch.float64), 0.0)
    vp = vertical_vanishing_point(K, up)
    # looking up, the verticals meet above the image centre, at y = cy - f / tan(pitch)
    assert (vp[1] / vp[2]).item() == pytest.approx(239.5 - 500 / math.tan(math.radians(30)))


def test_leveling_rotation_levels(dtype):
    g = torch.Generator().manual_seed(1)
    up = up_from_pitch_roll(
        (torch.rand(50, generator=g, dtype=dtype) - 0.5) * 3,
        (torch.rand(50, generator=g, dtype=dtype) - 0.5) * 6,
    )
    R = leveling_rotation(up)
    eye = torch.eye(3, dtype=dtype).expand(50, 3, 3)
    tol = 1e-5 if dtype == torch.float32 else 1e-12
    torch.testing.assert_close(R @ R.mT, eye, atol=tol, rtol=0)
    torch.testing.assert_close(torch.linalg.det(R), torch.ones(50, dtype=dtype), atol=tol, rtol=0)
    level = torch.tensor([0.0, -1.0, 0.0], dtype=dtype).expand(50, 3)
    torch.testing.assert_close((R @ up.unsqueeze(-1)).squeeze(-1), level, atol=tol, rtol=0)
    # roll only: pitch is kept and roll becomes zero
    Rr = leveling_rotation(up, remove_pitch=False)
    pitch, roll = pitch_roll_from_up((Rr @ up.unsqueeze(-1)).squeeze(-1))
    torch.testing.assert_close(roll, torch.zeros(50, dtype=dtype), atol=tol, rtol=0)
    torch.testing.assert_close(pitch, pitch_roll_from_up(up)[0], atol=tol, rtol=0)


def test_leveling_rotation_roll_only_is_about_optical_axis():
    up = up_from_pitch_roll(torch.tensor(0.3, dtype=torch.float64), torch.tensor(0.2))
    R = leveling_rotation(up, remove_pitch=False)
    axis = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    torch.testing.assert_close(R @ axis, axis)


def test_straighten_homography_levels_the_horizon():
    up = up_from_pitch_roll(
        torch.tensor(math.radians(12), dtype=torch.float64),
        torch.tensor(math.radians(-8), dtype=torch.float64),
    )
    Hm = straighten_homography(K, up)
    line = horizon_line(K, up)
    # a line maps by H^-T; the straightened horizon must be horizontal (l_x = 0)
    mapped = torch.linalg.inv(Hm).T @ line
    assert abs(mapped[0].item() / mapped[1].item()) < 1e-12
    # the principal point stays put when only the roll is removed
    c = Hm @ torch.tensor([319.5, 239.5, 1.0], dtype=torch.float64)
    torch.testing.assert_close(c / c[2], torch.tensor([319.5, 239.5, 1.0], dtype=torch.float64))
    # removing pitch too puts the horizon through the principal point's row
    full = straighten_homography(K, up, remove_pitch=True)
    mapped = torch.linalg.inv(full).T @ line
    row = -mapped[2] / mapped[1]
    assert row.item() == pytest.approx(239.5, abs=1e-9)
    assert full[2, 2].item() == pytest.approx(1.0)


def test_bad_shapes():
    with pytest.raises(ValueError, match="K"):
        horizon_line(torch.eye(2), torch.zeros(3))
    with pytest.raises(ValueError, match="up"):
        vertical_vanishing_point(K, torch.zeros(2))


def test_mirror_matches_numpy_flip_and_mirrors_the_roll() -> None:
    """A 3D point seen at pixel p is seen at A p in image[:, ::-1], and the mirrored camera K' M
    projects it there; the mirrored camera's roll is the negative, its pitch the same."""
    w, h = 7, 4
    K = torch.tensor([[5.0, 0.3, 2.9], [0.0, 6.0, 1.7], [0.0, 0.0, 1.0]], dtype=torch.float64)
    Km, M, A = mirror(K, w)
    image = np.arange(w * h).reshape(h, w)
    flipped = image[:, ::-1]
    for y in range(h):
        for x in range(w):
            q = A @ torch.tensor([x, y, 1.0], dtype=torch.float64)
            assert flipped[int(q[1]), int(q[0])] == image[y, x]
    for point in torch.tensor([[0.4, -0.7, 3.0], [-1.2, 0.5, 2.0]], dtype=torch.float64):
        p = K @ point
        seen = Km @ (M @ point)
        torch.testing.assert_close(seen / seen[2], A @ (p / p[2]))
    up = up_from_pitch_roll(torch.tensor(0.2, dtype=torch.float64), torch.tensor(0.3, dtype=torch.float64))
    pitch, roll = pitch_roll_from_up(M @ up)
    assert pitch.item() == pytest.approx(0.2) and roll.item() == pytest.approx(-0.3)
    torch.testing.assert_close(M @ M, torch.eye(3, dtype=torch.float64))


@pytest.mark.parametrize("turns", [0, 1, 2, 3, 5, -1])
def test_quarter_turn_matches_numpy_rot90(turns: int) -> None:
    """A 3D point seen at pixel p in the image is seen at A p in np.rot90(image, turns), and the
    turned camera K' R projects it there; the turned image has the size np.rot90 gives it."""
    w, h = 7, 4
    K = torch.tensor([[5.0, 0.3, 2.9], [0.0, 6.0, 1.7], [0.0, 0.0, 1.0]], dtype=torch.float64)
    Kt, R, A = quarter_turn(K, w, h, turns)
    image = np.arange(w * h).reshape(h, w)
    turned = np.rot90(image, turns)
    for y in range(h):
        for x in range(w):
            q = A @ torch.tensor([x, y, 1.0], dtype=torch.float64)
            assert q[2] == 1
            assert turned[int(q[1]), int(q[0])] == image[y, x]
    X = torch.tensor([[0.4, -0.7, 3.0], [-1.2, 0.5, 2.0]], dtype=torch.float64)
    for point in X:
        p = K @ point
        expected = A @ (p / p[2])
        seen = Kt @ (R @ point)
        torch.testing.assert_close(seen / seen[2], expected)
    torch.testing.assert_close(R @ R.T, torch.eye(3, dtype=torch.float64))
    assert torch.linalg.det(R) == pytest.approx(1.0)


def test_quarter_turn_worked_example() -> None:
    Kt, R, _ = quarter_turn(K, 640, 480, 1)
    up = R @ torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64)
    torch.testing.assert_close(up, torch.tensor([-1.0, 0.0, 0.0], dtype=torch.float64))
    _, roll = pitch_roll_from_up(up)
    assert math.degrees(float(roll)) == pytest.approx(-90.0)
    torch.testing.assert_close(Kt[:2, 2], torch.tensor([239.5, 319.5], dtype=torch.float64))
    # batched
    Kb, Rb, Ab = quarter_turn(K.expand(2, 3, 3), 640, 480, 3)
    assert Kb.shape == Rb.shape == Ab.shape == (2, 3, 3)


def test_horizon_parameters_worked_example_and_round_trip():
    up = up_from_pitch_roll(torch.tensor(math.radians(10.0), dtype=torch.float64), torch.tensor(0.0).double())
    slope, offset = horizon_parameters(K, up, 640, 480)
    assert float(slope) == pytest.approx(0.0, abs=1e-12)
    assert float(offset) == pytest.approx(500 * math.tan(math.radians(10)) / 480)
    # rolled right: the horizon descends to the right
    up = up_from_pitch_roll(torch.tensor(0.0).double(), torch.tensor(math.radians(7.0)).double())
    slope, offset = horizon_parameters(K, up, 640, 480)
    assert math.degrees(float(slope)) == pytest.approx(7.0) and float(offset) == pytest.approx(0.0, abs=1e-12)
    g = torch.Generator().manual_seed(0)
    pitch = (torch.rand(200, generator=g, dtype=torch.float64) - 0.5) * 2.6  # +-75 deg
    roll = (torch.rand(200, generator=g, dtype=torch.float64) - 0.5) * 2.6
    ups = up_from_pitch_roll(pitch, roll)
    Ks = K.expand(200, 3, 3)
    back = up_from_horizon(Ks, *horizon_parameters(Ks, ups, 640, 480), 640, 480)
    torch.testing.assert_close(back, ups)


def test_centring_rotation_worked_example_and_properties():
    from uprightnet.geometry import centring_rotation

    torch.testing.assert_close(centring_rotation(K, 640, 480), torch.eye(3, dtype=torch.float64))
    # the principal point 10.95 px below and 12.95 px left of the centre (YUD's camera)
    K_off = torch.tensor([[674.9, 0.0, 306.55], [0.0, 674.9, 250.45], [0.0, 0.0, 1.0]], dtype=torch.float64)
    R = centring_rotation(K_off, 640, 480)
    torch.testing.assert_close(R @ R.T, torch.eye(3, dtype=torch.float64))
    assert torch.linalg.det(R).item() == pytest.approx(1.0)
    ray = torch.linalg.solve(K_off, torch.tensor([319.5, 239.5, 1.0], dtype=torch.float64))
    torch.testing.assert_close(R[:, 2], ray / torch.linalg.vector_norm(ray))  # the centred camera's axis
    level = torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64)
    pitch, roll = pitch_roll_from_up(R.T @ level)  # a level camera, seen from the centred one
    assert math.degrees(pitch) == pytest.approx(math.degrees(math.atan(10.95 / 674.9)), abs=2e-3)
    assert abs(math.degrees(roll)) < 0.02
    batch = centring_rotation(torch.stack([K, K_off]), 640, 480)
    torch.testing.assert_close(batch[1], R)
    torch.testing.assert_close(batch[0], torch.eye(3, dtype=torch.float64))


def test_centred_intrinsics_and_the_field_of_view_round_trip() -> None:
    # 640 px across 90 deg: f = 320; the principal point at the centre of the pixel grid
    f = focal_for_fov(math.pi / 2, 640)
    assert f.dtype == torch.float64 and f.item() == pytest.approx(320.0, rel=1e-12)
    torch.testing.assert_close(
        centred_intrinsics(f, 640, 480),
        K * torch.tensor([[0.64, 1, 1], [1, 0.64, 1], [1, 1, 1]], dtype=torch.float64),
    )
    # batched: any leading shape, the dtype kept, and the field of view recovered
    fov = torch.linspace(0.2, 2.8, 12, dtype=torch.float32).reshape(3, 4)
    focal = focal_for_fov(fov, 480)
    Ks = centred_intrinsics(focal, 640, 480)
    assert Ks.shape == (3, 4, 3, 3) and Ks.dtype == torch.float32
    torch.testing.assert_close(fov_for_focal(Ks[..., 1, 1], 480), fov)
    # the ray through the middle of the top edge (y = -0.5) makes half the field of view with the axis
    top = torch.linalg.solve(
        Ks.double(), torch.tensor([319.5, -0.5, 1.0], dtype=torch.float64).expand(3, 4, 3)
    )
    torch.testing.assert_close(2 * torch.atan2(-top[..., 1], top[..., 2]), fov.double(), atol=1e-6, rtol=0)
    assert fov_for_focal(320.0, 640).item() == pytest.approx(math.pi / 2, rel=1e-12)
    # and the extent the field of view spans at a focal length: back to the 480 px it was made from
    assert extent_for_fov(math.pi / 2, 320.0).item() == pytest.approx(640.0, rel=1e-12)
    torch.testing.assert_close(extent_for_fov(fov, focal), torch.full_like(fov, 480.0))
