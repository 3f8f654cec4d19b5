"""A ``torch.utils.data.Dataset`` that renders synthetic rooms on the fly.

Sample ``i`` is :func:`render_sample(config, seed, i) <uprightnet.data.synthetic.sample.render_sample>`,
the same in every worker and process. Use ``worker_init_fn=worker_init`` in the ``DataLoader``
(one thread per worker: torch element-wise work is many times slower with more in workers).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from uprightnet.data.synthetic.config import SynthConfig
from uprightnet.data.transforms import random_fov_crop


def worker_init(_worker_id: int = 0) -> None:
    """``DataLoader(worker_init_fn=...)``: one thread per worker process."""
    os.environ["OMP_NUM_THREADS"] = "1"
    torch.set_num_threads(1)


def sample_to_tensors(arrays: dict[str, np.ndarray], K: np.ndarray, up: np.ndarray) -> dict[str, Any]:
    """Numpy maps to the tensors a model trains on.

    Returns: ``image`` ``(3, H, W)`` float32 in [0, 1], ``normals`` ``(3, H, W)``, ``mask`` ``(H, W)``
    bool, ``K`` ``(3, 3)``, ``up`` ``(3,)`` (all float32).
    """
    out: dict[str, Any] = {
        "image": torch.from_numpy(np.array(arrays["image"])).permute(2, 0, 1).float() / 255,
        "K": torch.from_numpy(np.asarray(K, dtype=np.float32)),
        "up": torch.from_numpy(np.asarray(up, dtype=np.float32)),
    }
    if "normals" in arrays:
        out["normals"] = torch.from_numpy(np.array(arrays["normals"], dtype=np.float32)).permute(2, 0, 1)
        out["mask"] = torch.from_numpy(np.array(arrays["mask"]))
    return out


class SyntheticRooms(Dataset):
    """``length`` samples of the synthetic dataset ``(config, seed)``, rendered when asked for.

    Args:
        config: the generator configuration.
        seed: the dataset seed.
        length: number of samples.
        fov_crop: ``(min, max)`` vertical FoV in degrees of the paper's random-crop augmentation
            (the crop is resized back to the configured size), or ``None``.
    """

    def __init__(
        self, config: SynthConfig, seed: int, length: int, fov_crop: tuple[float, float] | None = None
    ) -> None:
        if length < 0:
            raise ValueError(f"length must be non-negative, got {length}")
        self.config, self.seed, self.length, self.fov_crop = config, seed, length, fov_crop

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> dict[str, Any]:
        from uprightnet.data.synthetic.sample import render_sample

        if not 0 <= index < self.length:
            raise IndexError(index)
        sample = render_sample(self.config, self.seed, index)
        arrays = {"image": sample.image, "normals": sample.normals, "mask": sample.mask}
        K = sample.K
        if self.fov_crop is not None:
            rng = np.random.default_rng([self.seed, index, 1])
            arrays, K = random_fov_crop(arrays, K, rng, self.fov_crop)
        out = sample_to_tensors(arrays, K, sample.up)
        out["index"] = index
        return out
