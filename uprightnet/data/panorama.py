"""Perspective crops of equirectangular panoramas with exact ground truth (the paper's SUN360 protocol).

Convention (that of ``shared/realdata/panos_dev``): column ``u`` -> ``lon = (u + 0.5) / W 2 pi - pi``,
row ``v`` -> ``lat = pi / 2 - (v + 0.5) / H pi``; direction ``d = (cos lat sin lon, sin lat,
cos lat cos lon)``: the panorama frame is x right, y up, z forward (at ``lon = 0``). A crop with yaw
``psi`` (about the panorama's y axis, towards +x), pitch and roll has camera-to-panorama rotation

    R_pc = Y(psi) D L,   D = diag(1, -1, 1),   L = leveling_rotation(up_from_pitch_roll(pitch, roll)),

and its ground-truth up vector is ``R_pc^T up_pano`` with the panorama's measured up (nominally
``(0, 1, 0)``, for which it is exactly ``up_from_pitch_roll(pitch, roll)``). A level crop with yaw 0
looks at the panorama's centre column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

from uprightnet.data.epochs import EpochCrops
from uprightnet.data.synthetic.config import Range, check_camera_ranges
from uprightnet.geometry import centred_intrinsics, focal_for_fov, leveling_rotation, up_from_pitch_roll

D = np.diag([1.0, -1.0, 1.0])


def yaw_rotation(yaw: float) -> np.ndarray:
    """Rotation by ``yaw`` about the panorama's y (up) axis, turning z (forward) towards x."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def crop_rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """``R_pc`` (camera -> panorama frame) of a crop (radians)."""
    up = up_from_pitch_roll(torch.tensor(pitch, dtype=torch.float64), torch.tensor(roll, dtype=torch.float64))
    return yaw_rotation(yaw) @ D @ leveling_rotation(up).numpy()


def crop_panorama(pano: np.ndarray, K: np.ndarray, R_pc: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Render the perspective view ``(K, R_pc)`` of size ``(W, H)`` from an equirectangular image.

    Bilinear sampling, wrapping around in longitude. ``pano``: ``(Hp, Wp, 3)`` uint8.
    """
    w, h = size
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    rays = np.stack(((xs - K[0, 2]) / K[0, 0], (ys - K[1, 2]) / K[1, 1], np.ones_like(xs)), -1) @ R_pc.T
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    lon = np.arctan2(rays[..., 0], rays[..., 2])
    lat = np.arcsin(np.clip(rays[..., 1], -1, 1))
    hp, wp = pano.shape[:2]
    u = (lon + math.pi) / (2 * math.pi) * wp - 0.5  # continuous column, pixel centres at integers
    v = (math.pi / 2 - lat) / math.pi * hp - 0.5
    # wrap: pad one column on each side, then normalise to grid_sample's [-1, 1] (align_corners=True)
    img = (
        torch.from_numpy(np.concatenate((pano[:, -1:], pano, pano[:, :1]), 1)).permute(2, 0, 1)[None].float()
    )
    gx = (u + 1) / (wp + 1) * 2 - 1
    gy = v / (hp - 1) * 2 - 1
    grid = torch.from_numpy(np.stack((gx, gy), -1)[None]).float()
    out = F.grid_sample(img, grid, mode="bilinear", padding_mode="border", align_corners=True)
    return out[0].permute(1, 2, 0).round().clamp(0, 255).byte().numpy()


@dataclass(frozen=True)
class CropConfig:
    """Distributions of the crops' parameters (degrees); yaw is uniform over the full circle."""

    pitch_deg: Range = Range(-30.0, 30.0)
    roll_deg: Range = Range(-20.0, 20.0)
    hfov_deg: Range = Range(50.0, 90.0)
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        check_camera_ranges(self.pitch_deg, self.roll_deg, self.hfov_deg, "hfov")
        if self.width < 1 or self.height < 1:
            raise ValueError(f"crop size must be positive, got {self.width}x{self.height}")


def random_crop(
    pano: np.ndarray, up_pano: np.ndarray, rng: np.random.Generator, config: CropConfig
) -> dict[str, Any]:
    """A random crop: ``image``, ``K``, ``up`` (exact), and its parameters."""
    yaw = float(rng.uniform(-math.pi, math.pi))
    pitch = math.radians(config.pitch_deg.sample(rng))
    roll = math.radians(config.roll_deg.sample(rng))
    hfov = math.radians(config.hfov_deg.sample(rng))
    K = centred_intrinsics(focal_for_fov(hfov, config.width), config.width, config.height).numpy()
    R = crop_rotation(yaw, pitch, roll)
    up = R.T @ (np.asarray(up_pano, dtype=np.float64) / np.linalg.norm(up_pano))
    return {
        "image": crop_panorama(pano, K, R, (config.width, config.height)),
        "K": K,
        "up": up,
        "params": {"yaw_deg": math.degrees(yaw), "hfov_deg": math.degrees(hfov)},
    }


class PanoramaCrops:
    """``per_pano`` random crops of each panorama of a ``panos_dev``-style folder (manifest with
    ``up_pano``; ``split`` as :func:`select_split`); crop ``i`` is the same for a given seed in any
    process."""

    def __init__(
        self,
        folder: str | Path,
        per_pano: int,
        seed: int = 0,
        config: CropConfig | None = None,
        split: str = "all",
    ) -> None:
        self.folder = Path(folder)
        self.panos = select_split(self.folder, split)
        self.per_pano, self.seed, self.config = per_pano, seed, config or CropConfig()
        self._cache: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.panos) * self.per_pano

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < len(self):
            raise IndexError(index)
        p = index // self.per_pano
        if p not in self._cache:
            self._cache = {p: np.asarray(Image.open(self.folder / self.panos[p]["image"]).convert("RGB"))}
        rng = np.random.default_rng([self.seed, index])
        crop = random_crop(self._cache[p], np.asarray(self.panos[p]["up_pano"]), rng, self.config)
        crop["id"] = f"{self.panos[p]['id']}_{index % self.per_pano:02d}"
        return crop


def write_crops(
    panos: str | Path,
    out: str | Path,
    per_pano: int,
    seed: int = 0,
    config: CropConfig | None = None,
    split: str = "all",
) -> int:
    """Cut ``per_pano`` random crops of every panorama (of one ``split``, :func:`select_split`)
    into a set in the manifest format."""
    from uprightnet.data.manifest import CONVENTION, Entry, pitch_roll_deg, write_manifest

    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    crops = PanoramaCrops(panos, per_pano, seed, config, split)
    entries = []
    for i in range(len(crops)):
        c = crops[i]
        name = f"images/{c['id']}.jpg"
        Image.fromarray(c["image"]).save(out / name, quality=95)
        pitch, roll = pitch_roll_deg(c["up"])
        h, w = c["image"].shape[:2]
        entries.append(Entry(c["id"], name, w, h, c["K"], c["up"], pitch, roll, True, params=c["params"]))
    header = {
        "name": out.name,
        "source": f"perspective crops of the panoramas in {Path(panos).name}",
        "license": "as the panoramas'",
        "convention": CONVENTION,
        "seed": seed,
        "split": split,
    }
    write_manifest(out, header, entries)
    return len(entries)


TRAIN_CROPS = CropConfig(
    pitch_deg=Range(-35.0, 35.0),
    roll_deg=Range(-25.0, 25.0),
    hfov_deg=Range(40.0, 100.0),
    width=256,
    height=192,
)
"""Training crops: wider than the dev protocol (pitch 30, roll 20, FoV 50-90) to cover real photos."""


def split_groups(groups: list[str], fraction: float, seed: int = 0) -> set[str]:
    """Groups held out for validation: whole groups in a seeded order, skipping any that would
    take the held-out share of panoramas over ``fraction`` (never split a group)."""
    if not 0 < fraction < 1:
        raise ValueError(f"the validation fraction must be in (0, 1), got {fraction}")
    counts: dict[str, int] = {}
    for g in groups:
        counts[g] = counts.get(g, 0) + 1
    unique = sorted(counts)
    order = np.random.default_rng(seed).permutation(len(unique))
    held: set[str] = set()
    total = 0
    for i in order:
        g = unique[i]
        if total + counts[g] <= fraction * len(groups):
            held.add(g)
            total += counts[g]
    return held


VAL_FRACTION = 0.15
"""The share of ``panos_train``'s panoramas held out (by group) for validation."""
SPLIT_SEED = 1234


def select_split(folder: Path, split: str, val_fraction: float = VAL_FRACTION) -> list[dict[str, Any]]:
    """The manifest entries of one split of a panorama folder: ``train`` (all groups but the
    held-out ones), ``val`` (only those, :func:`split_groups`) or ``all``; an empty split is an
    error."""
    from uprightnet.data.manifest import read_manifest_raw

    if split not in ("train", "val", "all"):
        raise ValueError(f"split must be train, val or all, got {split!r}")
    panos = read_manifest_raw(folder)["entries"]
    if split != "all":
        held = split_groups([p.get("group", p["id"]) for p in panos], val_fraction, seed=SPLIT_SEED)
        panos = [p for p in panos if (p.get("group", p["id"]) in held) == (split == "val")]
    if not panos:
        raise ValueError(f"{folder}: no panoramas in the {split} split")
    return panos  # type: ignore[no-any-return]


class PanoramaTrainSource(EpochCrops):
    """Random crops of real gravity-aligned panoramas, for training: exact up vector, no normals.

    Item ``i`` of epoch ``e`` is a crop of panorama ``i mod P`` with parameters drawn from
    ``(seed, e, i)`` (the same in any worker). ``normals`` are zero and ``mask`` is all false, so
    the losses that need surface frames ignore these samples and the orientation loss trains on
    them. ``split`` picks the panoramas: ``train`` (all groups but the held-out ones), ``val``
    (only those), ``all``.
    """

    def __init__(
        self,
        folder: str | Path,
        length: int,
        config: CropConfig = TRAIN_CROPS,
        seed: int = 0,
        split: str = "train",
        val_fraction: float = VAL_FRACTION,
    ) -> None:
        self.folder = Path(folder)
        panos = select_split(self.folder, split, val_fraction)
        self.panos, self.length, self.config, self.seed = panos, length, config, seed
        self.epoch = 0
        self._cache: dict[int, np.ndarray] = {}

    def _pano(self, p: int) -> np.ndarray:
        if p not in self._cache:
            if len(self._cache) >= 40:  # about 250 MB of 2048x1024 panoramas per worker
                self._cache.pop(next(iter(self._cache)))
            with Image.open(self.folder / self.panos[p]["image"]) as im:
                self._cache[p] = np.asarray(im.convert("RGB"))
        return self._cache[p]

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < self.length:
            raise IndexError(index)
        p = index % len(self.panos)
        rng = np.random.default_rng([self.seed, self.epoch, index])
        crop = random_crop(self._pano(p), np.asarray(self.panos[p]["up_pano"]), rng, self.config)
        h, w = crop["image"].shape[:2]
        crop["normals"] = np.zeros((h, w, 3), np.float32)
        crop["mask"] = np.zeros((h, w), bool)
        crop["id"] = f"{self.panos[p]['id']}_{self.epoch}_{index}"
        crop["native_crop"] = True  # TrainView must not crop again: it is cut at the training size
        return crop
