import numpy as np
import pytest

from uprightnet.data.transforms import (
    crop_intrinsics,
    crop_resize,
    fov_crop_box,
    mirror_sample,
    random_fov_crop,
)

K = np.array([[200.0, 0, 127.5], [0, 200.0, 95.5], [0, 0, 1]])


def project(K, pts):
    uvw = pts @ K.T
    return uvw[:, :2] / uvw[:, 2:]


@pytest.mark.parametrize(
    "box, size",
    [((10, 20, 128, 96), (64, 48)), ((0, 0, 256, 192), (256, 192)), ((31, 7, 100, 75), (200, 150))],
)
def test_crop_intrinsics_keeps_projected_points_on_their_pixels(box, size):
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-1, 1, (50, 2)), rng.uniform(2, 5, 50)]
    x = project(K, pts)
    x0, y0, w, h = box
    expected = np.c_[(x[:, 0] - x0 + 0.5) * size[0] / w - 0.5, (x[:, 1] - y0 + 0.5) * size[1] / h - 0.5]
    np.testing.assert_allclose(project(crop_intrinsics(K, box, size), pts), expected, atol=1e-9)


def test_crop_resize_nearest_keeps_values_where_pixels_map():
    normals = np.random.default_rng(1).normal(size=(192, 256, 3)).astype(np.float32)
    image = np.random.default_rng(2).integers(0, 255, (192, 256, 3), dtype=np.uint8)
    box, size = (40, 30, 128, 96), (128, 96)  # no scaling: a pure crop
    out = crop_resize({"image": image, "normals": normals}, box, size)
    np.testing.assert_array_equal(out["normals"], normals[30:126, 40:168])
    np.testing.assert_array_equal(out["image"], image[30:126, 40:168])
    half = crop_resize({"normals": normals}, (0, 0, 256, 192), (128, 96))["normals"]
    assert half.shape == (96, 128, 3)
    assert set(map(tuple, half.reshape(-1, 3)[:20])) <= set(map(tuple, normals.reshape(-1, 3)))


def test_fov_crop_hits_the_wanted_field_of_view():
    rng = np.random.default_rng(3)
    for vfov in (35.0, 40.0, 45.0):
        x0, y0, w, h = fov_crop_box(K, (256, 192), vfov, 256 / 192, rng)
        assert abs(2 * np.degrees(np.arctan(h / 2 / K[1, 1])) - vfov) < 0.3
        assert 0 <= x0 <= 256 - w and 0 <= y0 <= 192 - h
    arrays = {"image": np.zeros((192, 256, 3), np.uint8), "mask": np.ones((192, 256), bool)}
    out, K2 = random_fov_crop(arrays, K, rng, (35, 45), size=(128, 96))
    assert out["image"].shape == (96, 128, 3) and out["mask"].all()
    assert 35 - 0.5 <= 2 * np.degrees(np.arctan(48 / K2[1, 1])) <= 45 + 0.5


def test_centered_fov_crop_keeps_the_principal_point_centred():
    from uprightnet.data.transforms import random_fov_crop

    K = np.array([[300.0, 0, 319.5], [0, 300.0, 239.5], [0, 0, 1]])
    arrays = {"image": np.zeros((480, 640, 3), np.uint8)}
    offsets = []
    for seed in range(5):
        for centered in (True, False):
            _, K2 = random_fov_crop(
                arrays, K, np.random.default_rng(seed), (35.0, 45.0), (256, 192), centered
            )
            offset = abs(K2[1, 2] - (192 - 1) / 2) + abs(K2[0, 2] - (256 - 1) / 2)
            if centered:
                assert offset < 1.0
            else:
                offsets.append(offset)
    assert max(offsets) > 5.0  # the paper's random placement does move it


def test_a_mirrored_sample_keeps_its_geometry_exact():
    """Mirrored: each pixel's normal is the mirrored normal of its mirror pixel, the vertical
    vanishing point moves with the pixels, the layout ``F^T up`` the training derives is that of
    the mirror pixel (the binormal's part up to its sign), and the frames stay right-handed."""
    import torch

    from uprightnet.geometry import layout_from_frames, surface_frames

    rng = np.random.default_rng(0)
    h, w = 5, 7
    normals = rng.normal(size=(h, w, 3))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    arrays = {"image": rng.integers(0, 255, (h, w, 3), dtype=np.uint8), "normals": normals}
    K = np.array([[6.0, 0.0, 2.6], [0.0, 6.0, 2.1], [0.0, 0.0, 1.0]])
    up = np.array([0.2, -0.95, 0.24])
    up /= np.linalg.norm(up)
    out, K_m, up_m = mirror_sample(arrays, K, up)
    assert out["image"][1, 0].tolist() == arrays["image"][1, w - 1].tolist()
    np.testing.assert_allclose(out["normals"][3, 2], normals[3, w - 3] * [-1, 1, 1])
    np.testing.assert_allclose(up_m, up * [-1, 1, 1])
    vp, vp_m = K @ up, K_m @ up_m
    np.testing.assert_allclose(vp_m[:2] / vp_m[2], [w - 1 - vp[0] / vp[2], vp[1] / vp[2]])

    def layout(n, u):
        frames = surface_frames(torch.from_numpy(n), torch.from_numpy(u).expand(*n.shape[:2], 3))
        return frames, layout_from_frames(frames, torch.from_numpy(u))

    frames, f = layout(normals, up)
    frames_m, f_m = layout(out["normals"], up_m)
    # n . up and t . up are those of the mirror pixel; b . up too up to its sign (b = n x t turns
    # with the handedness; it is 0 on walls, small on floors and ceilings, whose t is n x e_x)
    torch.testing.assert_close(f_m[..., :2], f.flip(1)[..., :2])
    torch.testing.assert_close(f_m[..., 2].abs(), f.flip(1)[..., 2].abs())
    assert (torch.linalg.det(frames_m) > 0).all() and (torch.linalg.det(frames) > 0).all()


def test_train_view_mirrors_at_its_rate_and_only_when_asked():
    from tests.helpers import ConstantSource
    from uprightnet.data.datasets import TrainView
    from uprightnet.training.config import DataConfig

    rng = np.random.default_rng(1)
    sample = {
        "image": rng.integers(0, 255, (32, 48, 3), dtype=np.uint8),
        "K": np.array([[40.0, 0.0, 23.5], [0.0, 40.0, 15.5], [0.0, 0.0, 1.0]]),
        "up": np.array([0.3, -0.9539392, 0.0]),
    }

    def mirrored(rate):
        view = TrainView(ConstantSource(sample, 200), (48, 32), None, seed=0, mirror=rate)
        return [bool(view[i]["up"][0] < 0) for i in range(len(view))]

    assert not any(mirrored(0.0)) and all(mirrored(1.0))
    assert 60 < sum(mirrored(0.5)) < 140
    with pytest.raises(ValueError, match="mirror"):
        DataConfig(mirror=1.5)
