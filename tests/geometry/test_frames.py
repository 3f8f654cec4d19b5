import math

import pytest
import torch

from tests.helpers import random_rotation, random_unit
from uprightnet.geometry import (
    frame_map_to_frames,
    frames_to_frame_map,
    layout_from_frames,
    surface_frames,
    up_from_pitch_roll,
)

LEVEL = torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64)


def test_worked_example_level_camera():
    normals = torch.tensor(
        [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]], dtype=torch.float64
    )  # floor, ceiling, wall facing the camera, wall on the left facing right
    frames = surface_frames(normals, LEVEL)
    torch.testing.assert_close(frames[0, :, 1], torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64))
    torch.testing.assert_close(frames[0, :, 2], torch.tensor([-1.0, 0.0, 0.0], dtype=torch.float64))
    for wall in (2, 3):
        torch.testing.assert_close(frames[wall, :, 1], LEVEL)  # t is exactly up on walls
    layout = layout_from_frames(frames, LEVEL)
    expected = torch.tensor(
        [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]], dtype=torch.float64
    )
    torch.testing.assert_close(layout, expected)


def test_layout_of_floor_wall_ceiling_for_any_camera(dtype):
    g = torch.Generator().manual_seed(1)
    up = up_from_pitch_roll(
        (torch.rand(32, generator=g, dtype=dtype) - 0.5) * 1.2,
        (torch.rand(32, generator=g, dtype=dtype) - 0.5) * 0.8,
    )
    wall_dir = torch.linalg.cross(up, random_unit(32, dtype=dtype, generator=g))
    normals = torch.stack((up, -up, wall_dir / wall_dir.norm(dim=-1, keepdim=True)), 1)
    frames = surface_frames(normals, up[:, None])
    layout = layout_from_frames(frames, up[:, None])
    expected = torch.tensor([[1.0, 0, 0], [-1.0, 0, 0], [0.0, 1, 0]], dtype=dtype).expand(32, 3, 3)
    tol = 1e-5 if dtype == torch.float32 else 1e-12
    torch.testing.assert_close(layout, expected, atol=tol, rtol=0)


def test_frames_are_right_handed_orthonormal():
    g = torch.Generator().manual_seed(2)
    normals = random_unit(100, generator=g)
    up = random_unit(100, generator=g)
    frames = surface_frames(normals, up)
    eye = torch.eye(3, dtype=torch.float64).expand(100, 3, 3)
    torch.testing.assert_close(frames.mT @ frames, eye)
    torch.testing.assert_close(torch.linalg.det(frames), torch.ones(100, dtype=torch.float64))


def test_tangent_rule_switches_at_ten_degrees():
    up = LEVEL

    def normal_at(deg):
        a = math.radians(deg)  # floor tilted by `a` about the camera's x axis
        return torch.tensor([0.0, -math.cos(a), math.sin(a)], dtype=torch.float64)

    steep = surface_frames(normal_at(10.5), up)
    flat = surface_frames(normal_at(9.5), up)
    # beyond 10 degrees: t is up projected on the tangent plane, so t . up > 0
    assert (steep[:, 1] @ up).item() > 0.1
    # within 10 degrees: the paper's rule t = normalize(n x e_x)
    expected = torch.linalg.cross(normal_at(9.5), torch.tensor([1.0, 0, 0], dtype=torch.float64))
    torch.testing.assert_close(flat[:, 1], expected / expected.norm())


def test_rotation_equivariance_of_wall_frames():
    # rotating the camera rotates the normals, the up vector and so every frame column
    g = torch.Generator().manual_seed(3)
    up = random_unit(50, generator=g)
    side = torch.linalg.cross(up, random_unit(50, generator=g))
    normals = side / side.norm(dim=-1, keepdim=True)  # walls
    R = random_rotation(generator=g)
    frames = surface_frames(normals, up)
    rotated = surface_frames(normals @ R.T, up @ R.T)
    torch.testing.assert_close(rotated, R @ frames)


def test_zero_normals_give_zero_frames_without_nan():
    normals = torch.zeros(2, 3, dtype=torch.float64, requires_grad=True)
    frames = surface_frames(normals, LEVEL)
    assert (frames == 0).all()
    frames.sum().backward()
    assert torch.isfinite(normals.grad).all()


def test_frame_map_round_trip_and_layout():
    x = torch.randn(2, 9, 4, 5)
    frames = frame_map_to_frames(x)
    assert frames.shape == (2, 4, 5, 3, 3)
    # channel 3*k + c is component c of column k
    assert frames[1, 2, 3, 0, 1] == x[1, 3, 2, 3]
    assert frames[0, 1, 4, 2, 0] == x[0, 2, 1, 4]
    torch.testing.assert_close(frames_to_frame_map(frames), x)


def test_bad_shapes():
    with pytest.raises(ValueError, match="normals"):
        surface_frames(torch.zeros(4, 2), LEVEL)
    with pytest.raises(ValueError, match="9, H, W"):
        frame_map_to_frames(torch.zeros(2, 8, 4, 4))
    with pytest.raises(ValueError, match="frames"):
        layout_from_frames(torch.zeros(4, 3, 2), LEVEL)
