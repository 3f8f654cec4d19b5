"""The dataset loaders on tiny samples fabricated in the public releases' layouts."""

import math

import numpy as np
import pytest
from PIL import Image

from uprightnet.data.datasets import TrainView
from uprightnet.data.depth import normals_from_depth
from uprightnet.data.interiornet import InteriorNetSource
from uprightnet.data.scannet import ScanNetSource
from uprightnet.data.synthetic.camera import camera_rotation

W, H = 64, 48
K = np.array([[50.0, 0, 31.5], [0, 50.0, 23.5], [0, 0, 1]])
POS = np.array([0.0, 0.0, 1.5])
WALL_X = 3.0


def fabricate(yaw=0.3, pitch=0.25, roll=-0.15):
    """Depth of a floor (z = 0) and a wall (x = 3) seen by a tilted camera, and the truth."""
    R = camera_rotation(yaw, pitch, roll)
    ys, xs = np.mgrid[0:H, 0:W].astype(float)
    d_cam = np.stack(((xs - K[0, 2]) / K[0, 0], (ys - K[1, 2]) / K[1, 1], np.ones_like(xs)), -1)
    d = d_cam @ R.T
    t_floor = np.where(d[..., 2] < 0, -POS[2] / np.minimum(d[..., 2], -1e-12), np.inf)
    t_wall = np.where(d[..., 0] > 0, (WALL_X - POS[0]) / np.maximum(d[..., 0], 1e-12), np.inf)
    t = np.minimum(t_floor, t_wall)
    depth = np.where(np.isfinite(t), t, 0.0)  # d_cam has z = 1: t is the z-depth
    floor = t_floor < t_wall
    up = R.T @ np.array([0.0, 0, 1])
    wall_n = R.T @ np.array([-1.0, 0, 0])
    normals = np.where(floor[..., None], up, wall_n)
    image = (np.random.default_rng(0).random((H, W, 3)) * 255).astype(np.uint8)
    return R, depth, floor, normals, up, image


def test_normals_from_depth_recover_planes():
    _, depth, _, normals, _, _ = fabricate()
    est, valid = normals_from_depth(depth, K)
    assert valid.mean() > 0.7
    err = np.degrees(np.arccos(np.clip((est * normals).sum(-1), -1, 1)))[valid]
    assert np.median(err) < 0.5 and np.percentile(err, 95) < 3


def write_png16(path, array):
    Image.fromarray(array.astype(np.uint16)).save(path)


@pytest.mark.parametrize("with_normals", [False, True])
def test_scannet_layout(tmp_path, with_normals):
    R, depth, floor, normals, up, image = fabricate(pitch=-0.25)
    scene = tmp_path / "scene0000_00"
    for sub in ("color", "depth", "pose", "intrinsic", "normal"):
        (scene / sub).mkdir(parents=True)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, POS
    for frame in ("0", "1"):
        Image.fromarray(image).resize((2 * W, 2 * H)).save(scene / "color" / f"{frame}.jpg")
        write_png16(scene / "depth" / f"{frame}.png", np.round(depth * 1000))
        np.savetxt(scene / "pose" / f"{frame}.txt", pose)
    bad = pose.copy()
    bad[0, 0] = -np.inf  # lost tracking
    np.savetxt(scene / "pose" / "2.txt", bad)
    K4 = np.eye(4)
    K4[:3, :3] = K
    np.savetxt(scene / "intrinsic" / "intrinsic_depth.txt", K4)
    if with_normals:
        for frame in ("0", "1"):
            Image.fromarray(np.round((normals + 1) / 2 * 255).astype(np.uint8)).save(
                scene / "normal" / f"{frame}.png"
            )
    src = ScanNetSource(tmp_path)
    assert len(src) == 2
    s = src[0]
    assert s["image"].shape == (H, W, 3) and s["id"] == "scene0000_00_0"
    np.testing.assert_allclose(s["up"], up, atol=1e-9)
    np.testing.assert_allclose(s["K"], K)
    err = np.degrees(np.arccos(np.clip((s["normals"] * normals).sum(-1), -1, 1)))[s["mask"]]
    assert s["mask"].mean() > 0.7 and np.median(err) < (0.6 if with_normals else 0.5)
    assert (floor & s["mask"]).sum() > 100
    # floor pixels are horizontal surfaces: their normal is the up vector
    floor_err = np.degrees(np.arccos(np.clip(s["normals"][floor & s["mask"]] @ s["up"], -1, 1)))
    assert np.median(floor_err) < 0.5
    item = TrainView(src, (W, H))[1]
    assert item["normals"].shape == (3, H, W)


def test_interiornet_layout(tmp_path):
    R, depth, _, normals, up, image = fabricate(yaw=-1.0, pitch=-0.3, roll=0.2)
    scene = tmp_path / "3FO4IDEI1LAV_Bedroom"
    data = scene / "original_1_1"
    for sub in ("cam0/data", "depth0/data"):
        (data / sub).mkdir(parents=True)
    (scene / "velocity_angular_1_1").mkdir(parents=True)
    lines = [
        "#timestamp [ns], position.x, position.y, position.z, look_at.x, look_at.y, look_at.z, up.x, ..."
    ]
    ccam = ["#<camera info: f, cx, cy, dist.coeff[0],dist.coeff[1],dist.coeff[2]> <orientation: w,x,y,z> ..."]
    for stamp in (31666668, 71666664):
        name = f"{stamp:019d}.png"
        Image.fromarray(image).save(data / "cam0" / "data" / name)
        write_png16(data / "depth0" / "data" / name, np.round(depth * 1000))
        look = POS + 2.0 * R[:, 2]
        cam_up = -R[:, 1]
        lines.append(" ".join(str(v) for v in [stamp, *POS, *look, *cam_up]))
        ccam.append(f"50 31.5 23.5 0 0 0 1 0 0 0 {POS[0]} {POS[1]} {POS[2]} {W} {H}")
    (scene / "velocity_angular_1_1" / "cam0.render").write_text("\n".join(lines) + "\n")
    (scene / "velocity_angular_1_1" / "cam0.ccam").write_text("\n".join(ccam) + "\n")
    src = InteriorNetSource(tmp_path)
    assert len(src) == 2
    s = src[1]
    np.testing.assert_allclose(s["up"], up, atol=1e-9)
    pitch = math.degrees(math.asin(s["up"][2]))
    assert pitch == pytest.approx(math.degrees(-0.3), abs=1e-6)
    err = np.degrees(np.arccos(np.clip((s["normals"] * normals).sum(-1), -1, 1)))[s["mask"]]
    assert s["mask"].mean() > 0.7 and np.median(err) < 0.5
    with pytest.raises(FileNotFoundError):
        InteriorNetSource(tmp_path / "3FO4IDEI1LAV_Bedroom" / "original_1_1")
