"""Real photographs stored upright, for the quarter-turn classifier: ``photos:ROOT`` and
``photos-val:ROOT`` (``shared/realdata/upright_photos``: a ``manifest.json`` whose entries have
``id``, ``image``, ``dataset``, ``scene`` and ``ambiguous``; no intrinsics, no up vector).

Every photo stored upright is, turned by a quarter, a labelled example of a turned one, and, left
as it is, a test of false turns. The split is fixed, written down before any figure was read:

- **validation** (``photos-val:``): the whole of the datasets in :data:`VAL_DATASETS` (sources the
  classifier never sees: building facades, scenes, consumer photos, low light) and one photo in
  five of the two large general sets (BSDS500 and the ImageNet samples), chosen by a hash of the
  photo's id (:func:`photo_split`);
- **training** (``photos:``): the rest, CamVid's 40 frames of one drive among them.

A training item is a random crop of the photo at the training size's aspect (a random 60-100% of
the largest such box, anywhere in the photo), resized to that size; a validation item is the
centred largest box. Both carry a nominal ``K`` (a 50 deg vertical field of view) and the level
``up``: the classifier reads neither.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from uprightnet.data.epochs import EpochCrops
from uprightnet.data.manifest import ManifestError, read_manifest_raw

__all__ = ["VAL_DATASETS", "UprightPhotoSource", "photo_split", "read_photos"]

VAL_DATASETS = ("Urban100", "Sun-Hays80", "Kodak24", "DICM")
"""The datasets held out whole for validation."""

VAL_SHARE_DATASETS = ("BSDS500", "ImageNet-samples")
"""The datasets of which one photo in five (by a hash of its id) is held out too."""

_LONG_SIDE = 384  # photos are kept in memory at this long side (about 0.3 GB for 900)


def photo_split(entry: dict[str, Any]) -> str:
    """``"val"`` or ``"train"`` for a manifest entry (see the module docstring)."""
    if entry["dataset"] in VAL_DATASETS:
        return "val"
    if entry["dataset"] in VAL_SHARE_DATASETS:
        digest = hashlib.sha256(str(entry["id"]).encode()).digest()
        return "val" if digest[0] % 5 == 0 else "train"
    return "train"


def read_photos(folder: str | Path, split: str = "all") -> list[dict[str, Any]]:
    """The manifest entries of ``folder`` in ``split`` (``train``, ``val`` or ``all``)."""
    if split not in ("train", "val", "all"):
        raise ValueError(f"split must be train, val or all, got {split!r}")
    entries = read_manifest_raw(folder)["entries"]
    for e in entries:
        if not isinstance(e, dict) or not {"id", "image", "dataset"} <= e.keys():
            raise ManifestError(f"{Path(folder) / 'manifest.json'}: not an upright-photos entry: {e!r:.80}")
    return [e for e in entries if split == "all" or photo_split(e) == split]


class UprightPhotoSource(EpochCrops):
    """Crops of upright photos at ``size = (W, H)`` (see the module docstring); item ``i`` of epoch
    ``e`` is photo ``i mod N``, its crop drawn from ``(seed, e, i)``; ``length`` items an epoch
    (default one per photo)."""

    def __init__(
        self,
        folder: str | Path,
        size: tuple[int, int],
        split: str = "train",
        seed: int = 0,
        length: int | None = None,
    ) -> None:
        self.folder = Path(folder)
        self.entries = read_photos(self.folder, split)
        if not self.entries:
            raise ValueError(f"{self.folder}: no photos in the {split} split")
        self.size, self.split, self.seed = size, split, seed
        self.length = len(self.entries) if length is None else length
        self.epoch = 0
        self._cache: dict[int, np.ndarray] = {}

    def _photo(self, p: int) -> np.ndarray:
        if p not in self._cache:
            with Image.open(self.folder / self.entries[p]["image"]) as file:
                rgb = file.convert("RGB")
            scale = _LONG_SIDE / max(rgb.size)
            if scale < 1:
                size = (round(rgb.width * scale), round(rgb.height * scale))
                rgb = rgb.resize(size, Image.Resampling.BILINEAR)
            self._cache[p] = np.asarray(rgb)
        return self._cache[p]

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < self.length:
            raise IndexError(index)
        p = index % len(self.entries)
        photo = self._photo(p)
        h, w = photo.shape[:2]
        width, height = self.size
        box_w = min(w, h * width / height)  # the largest box of the training aspect
        box_h = box_w * height / width
        if self.split == "train":
            rng = np.random.default_rng([self.seed, self.epoch, index])
            share = rng.uniform(0.6, 1.0)
            box_w, box_h = box_w * share, box_h * share
            left, top = rng.uniform(0, w - box_w), rng.uniform(0, h - box_h)
        else:
            left, top = (w - box_w) / 2, (h - box_h) / 2
        box = (left, top, left + box_w, top + box_h)
        image = Image.fromarray(photo).resize(self.size, Image.Resampling.BILINEAR, box=box)
        focal = height / 2 / math.tan(math.radians(25.0))
        return {
            "image": np.asarray(image),
            "K": np.array([[focal, 0, width / 2], [0, focal, height / 2], [0, 0, 1]]),
            "up": np.array([0.0, -1.0, 0.0]),
            "normals": np.zeros((height, width, 3), np.float32),
            "mask": np.zeros((height, width), bool),
            "id": f"{self.entries[p]['id']}_{self.epoch}_{index}",
            "native_crop": True,  # TrainView must not crop again: it is cut at the training size
        }
