"""Datasets for training and evaluation, as numpy samples and as training tensors.

An *array source* is a sequence whose items are dicts of numpy arrays: ``image`` ``(H, W, 3)``
uint8 RGB, ``K`` ``(3, 3)``, ``up`` ``(3,)``, and for training ``normals`` ``(H, W, 3)`` (camera
frame, zero where unknown) and ``mask`` ``(H, W)`` bool. :class:`TrainView` turns a source into the
tensors the model trains on: resized to the training size, optionally with the paper's random FoV
crop (a new crop every epoch, the same for a given (seed, epoch, index) in any worker).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from torch.utils.data import Dataset

from uprightnet.data.manifest import Entry, load_arrays, read_manifest
from uprightnet.data.photometric import photometric_jitter
from uprightnet.data.transforms import crop_intrinsics, crop_resize, mirror_sample, random_fov_crop


class ArraySource(Protocol):
    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> dict[str, Any]: ...


class ManifestSource:
    """A folder in the manifest format (real sets, or ``uprightnet synth`` output)."""

    def __init__(self, folder: str | Path, require_normals: bool = False) -> None:
        self.folder = Path(folder)
        self.header, self.entries = read_manifest(self.folder)
        if require_normals and any(e.normals is None for e in self.entries):
            raise ValueError(f"{self.folder}: entries without normals cannot be used for training")

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index: int) -> dict[str, Any]:
        entry: Entry = self.entries[index]
        out: dict[str, Any] = dict(load_arrays(self.folder, entry))
        out["K"], out["up"], out["id"] = entry.K, entry.up, entry.id
        return out


class SyntheticSource:
    """Synthetic rooms rendered when asked for (see :mod:`uprightnet.data.synthetic`)."""

    def __init__(self, config: Any, seed: int, length: int) -> None:
        self.config, self.seed, self.length = config, seed, length

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> dict[str, Any]:
        from uprightnet.data.synthetic.sample import render_sample

        if not 0 <= index < self.length:
            raise IndexError(index)
        s = render_sample(self.config, self.seed, index)
        return {
            "image": s.image,
            "normals": s.normals,
            "mask": s.mask,
            "K": s.K,
            "up": s.up,
            "id": f"{index:06d}",
        }


def sample_to_tensors(arrays: dict[str, Any]) -> dict[str, Any]:
    """Numpy sample -> ``image`` ``(3, H, W)`` float in [0, 1], ``normals`` ``(3, H, W)``, ``mask``
    ``(H, W)`` bool, ``K`` ``(3, 3)``, ``up`` ``(3,)`` (float32)."""
    out: dict[str, Any] = {
        "image": torch.from_numpy(np.array(arrays["image"])).permute(2, 0, 1).float() / 255,
        "K": torch.from_numpy(np.asarray(arrays["K"], dtype=np.float32)),
        "up": torch.from_numpy(np.asarray(arrays["up"], dtype=np.float32)),
    }
    if "normals" in arrays:
        out["normals"] = torch.from_numpy(np.array(arrays["normals"], dtype=np.float32)).permute(2, 0, 1)
        out["mask"] = torch.from_numpy(np.array(arrays["mask"], dtype=bool))
    return out


class TrainView(Dataset):
    """Tensors of an array source at ``size = (W, H)``, with an optional random FoV crop and, with
    probability ``mirror``, mirrored left to right (:func:`~uprightnet.data.transforms.mirror_sample`)
    and, with probability ``photometric``, its colours and sharpness jittered
    (:func:`~uprightnet.data.photometric.photometric_jitter`)."""

    def __init__(
        self,
        source: ArraySource,
        size: tuple[int, int],
        fov_crop: tuple[float, float] | None = None,
        seed: int = 0,
        centered: bool = True,
        mirror: float = 0.0,
        photometric: float = 0.0,
    ) -> None:
        self.source, self.size, self.fov_crop, self.seed = source, size, fov_crop, seed
        self.centered, self.mirror, self.photometric = centered, mirror, photometric
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Crops depend on the epoch (set before each epoch's iterator is made)."""
        self.epoch = epoch
        if hasattr(self.source, "set_epoch"):
            self.source.set_epoch(epoch)

    def __len__(self) -> int:
        return len(self.source)

    def __getitem__(self, index: int) -> dict[str, Any]:
        raw = self.source[index]
        arrays: dict[str, np.ndarray] = {k: raw[k] for k in ("image", "normals", "mask") if k in raw}
        K = np.asarray(raw["K"], dtype=np.float64)
        if raw.get("native_crop", False) and arrays["image"].shape[1::-1] == self.size:
            pass  # already cut at the training size with its own field of view
        elif self.fov_crop is not None:
            rng = np.random.default_rng([self.seed, self.epoch, index])
            arrays, K = random_fov_crop(arrays, K, rng, self.fov_crop, self.size, self.centered)
        elif arrays["image"].shape[1::-1] != self.size:
            h, w = arrays["image"].shape[:2]
            box = (0, 0, w, h)
            arrays, K = crop_resize(arrays, box, self.size), crop_intrinsics(K, box, self.size)
        up = raw["up"]
        if (
            self.mirror > 0
            and np.random.default_rng([self.seed, self.epoch, index, 1]).random() < self.mirror
        ):
            arrays, K, up = mirror_sample(arrays, K, up)
        if self.photometric > 0:
            rng = np.random.default_rng([self.seed, self.epoch, index, 2])
            if rng.random() < self.photometric:
                arrays = {**arrays, "image": photometric_jitter(np.asarray(arrays["image"]), rng)}
        out = sample_to_tensors({**arrays, "K": K, "up": up})
        out["index"] = index
        return out


class ConcatSource:
    """Several sources one after another (``A+B`` in a data spec)."""

    def __init__(self, sources: list[ArraySource]) -> None:
        self.sources = sources
        self.offsets = np.cumsum([0] + [len(s) for s in sources])

    def set_epoch(self, epoch: int) -> None:
        for s in self.sources:
            if hasattr(s, "set_epoch"):
                s.set_epoch(epoch)

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < len(self):
            raise IndexError(index)
        k = int(np.searchsorted(self.offsets, index, side="right")) - 1
        return self.sources[k][index - int(self.offsets[k])]


def open_source(spec: str, data_config: Any, for_training: bool = True) -> ArraySource:
    """A source from a ``DataConfig.train`` / ``val`` string (see :class:`DataConfig`)."""
    if "+" in spec:
        return ConcatSource([open_source(part, data_config, for_training) for part in spec.split("+")])
    if spec.startswith(("panos:", "panos-val:")):
        from dataclasses import replace

        from uprightnet.data.panorama import TRAIN_CROPS, PanoramaTrainSource

        kind, root = spec.split(":", 1)
        crops = replace(TRAIN_CROPS, width=data_config.width, height=data_config.height)
        split = "val" if kind == "panos-val" else "train"
        length = data_config.pano_length if split == "train" else data_config.val_limit
        return PanoramaTrainSource(
            root, length, crops, data_config.synthetic_seed, split, data_config.pano_val_fraction
        )
    if spec.startswith(("photos:", "photos-val:")):
        from uprightnet.data.photos import UprightPhotoSource

        kind, root = spec.split(":", 1)
        split = "val" if kind == "photos-val" else "train"
        size = (data_config.width, data_config.height)
        length = data_config.photo_length if split == "train" else None
        return UprightPhotoSource(root, size, split, data_config.synthetic_seed, length)
    if spec == "synthetic":
        from uprightnet.data.synthetic.config import SynthConfig

        config = SynthConfig(width=data_config.width, height=data_config.height)
        return SyntheticSource(config, data_config.synthetic_seed, data_config.synthetic_length)
    if spec.startswith("interiornet:"):
        from uprightnet.data.interiornet import InteriorNetSource

        return InteriorNetSource(spec.split(":", 1)[1])
    if spec.startswith("scannet:"):
        from uprightnet.data.scannet import ScanNetSource

        return ScanNetSource(spec.split(":", 1)[1])
    return ManifestSource(spec, require_normals=for_training)
