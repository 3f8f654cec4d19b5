"""Random problem generators shared by the tests."""

from __future__ import annotations

import torch


def random_unit(*shape: int, dtype: torch.dtype = torch.float64, generator=None) -> torch.Tensor:
    """``(*shape, 3)`` random unit vectors."""
    x = torch.randn(*shape, 3, dtype=dtype, generator=generator)
    return x / torch.linalg.vector_norm(x, dim=-1, keepdim=True)


def random_rotation(*shape: int, dtype: torch.dtype = torch.float64, generator=None) -> torch.Tensor:
    """``(*shape, 3, 3)`` random proper rotations (QR of a Gaussian matrix)."""
    q, r = torch.linalg.qr(torch.randn(*shape, 3, 3, dtype=dtype, generator=generator))
    q = q * torch.sign(torch.diagonal(r, dim1=-2, dim2=-1)).unsqueeze(-2)
    det = torch.linalg.det(q)
    q[..., :, 0] = q[..., :, 0] * det.unsqueeze(-1)
    return q


def manhattan_segments(
    up,
    K,
    size=(640, 480),
    n_vertical=40,
    n_horizontal=40,
    noise_px=0.0,
    n_outliers=0,
    seed=0,
    yaw=0.3,
):
    """Projected segments of a Manhattan scene seen by a camera with ``up`` and ``K`` (numpy, float64).

    Vertical 3D lines run along ``up``; horizontal ones along two orthogonal directions ``d1, d2``
    orthogonal to ``up`` (``yaw`` turns them about ``up``). End points get Gaussian noise of
    ``noise_px`` pixels; ``n_outliers`` random segments are added. Returns ``(N, 4)`` and a bool
    mask of the true vertical segments.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    K = np.asarray(K, dtype=np.float64)
    a = np.cross(up, [0.0, 0.0, 1.0])
    if np.linalg.norm(a) < 1e-6:
        a = np.cross(up, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(up, a)
    d1 = np.cos(yaw) * a + np.sin(yaw) * b
    d2 = np.cross(up, d1)
    w, h = size
    segs, vert = [], []
    for direction, count, is_vertical in (
        (up, n_vertical, True),
        (d1, n_horizontal // 2, False),
        (d2, n_horizontal - n_horizontal // 2, False),
    ):
        made = 0
        for _ in range(50 * max(count, 1)):
            if made >= count:
                break
            px = rng.uniform([0, 0], [w - 1, h - 1])
            depth = rng.uniform(2, 8)
            P = depth * np.linalg.solve(K, [px[0], px[1], 1.0])
            L = rng.uniform(0.5, 2.5)
            Q = P + L * direction
            if Q[2] < 0.5:
                continue
            q = K @ Q
            q = q[:2] / q[2]
            if not (0 <= q[0] < w and 0 <= q[1] < h) or np.hypot(*(q - px)) < 30:
                continue
            segs.append([px[0], px[1], q[0], q[1]])
            vert.append(is_vertical)
            made += 1
    for _ in range(n_outliers):
        p = rng.uniform([0, 0], [w - 1, h - 1])
        ang = rng.uniform(0, np.pi)
        L = rng.uniform(40, 200)
        q = np.clip(p + L * np.array([np.cos(ang), np.sin(ang)]), 0, [w - 1, h - 1])
        segs.append([*p, *q])
        vert.append(False)
    s = np.array(segs, dtype=np.float64).reshape(-1, 4)
    s = s + rng.normal(0, noise_px, s.shape) if noise_px > 0 else s
    return s, np.array(vert, dtype=bool)


def tiny_train_config(out, model=None, **optim):
    """A training run that takes seconds: 8 synthetic rooms of 64x48, slim group-norm decoders."""
    from uprightnet.models import ModelConfig
    from uprightnet.training.config import DataConfig, OptimConfig, TrainConfig

    data = DataConfig(
        train="synthetic", synthetic_length=8, synthetic_seed=4, width=64, height=48, fov_crop=None, workers=0
    )
    return TrainConfig(
        model=model or ModelConfig(decoder_width=8, norm="group"),
        data=data,
        optim=OptimConfig(**{"batch_size": 4, "epochs": 100, **optim}),
        out=str(out),
        precision="fp32",
        checkpoint_every=1,
        progress=False,
    )


class ConstantSource:
    """An array source of ``length`` copies of one sample (for ``TrainView`` tests)."""

    def __init__(self, sample: dict, length: int) -> None:
        self.sample, self.length = sample, length

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> dict:
        return self.sample


def cube_room_panorama(width: int = 1024, height: int = 512, cells: int = 6, seed: int = 0):
    """An equirectangular panorama ``(height, width, 3)`` uint8 (the panoramas' convention: y up)
    of a camera at the centre of a cube room whose walls, floor and ceiling are checkerboards of
    random colours: straight vertical and horizontal 3D edges, as a real room has."""
    import numpy as np

    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    lon = (u + 0.5) / width * 2 * np.pi - np.pi
    lat = np.pi / 2 - (v + 0.5) / height * np.pi
    d = np.stack((np.cos(lat) * np.sin(lon), np.sin(lat), np.cos(lat) * np.cos(lon)), -1)
    face = np.argmax(np.abs(d), -1)
    p = d / np.abs(np.take_along_axis(d, face[..., None], -1))  # on the cube's surface
    a = np.where(face == 0, p[..., 2], p[..., 0])
    b = np.where(face == 1, p[..., 2], p[..., 1])
    ia = np.floor((a + 1) / 2 * cells).astype(int)
    ib = np.floor((b + 1) / 2 * cells).astype(int)
    colours = rng.integers(30, 226, size=(3, 2, cells + 1, cells + 1, 3))
    sign = (np.take_along_axis(d, face[..., None], -1)[..., 0] > 0).astype(int)
    return colours[face, sign, ia, ib].astype(np.uint8)
