"""A ``torch.utils.data.Dataset`` that renders synthetic rooms on the fly.

Sample ``i`` is :func:`render_sample(config, seed, i) <uprightnet.data.synthetic.sample.render_sample>`,
the same in every worker and process. Use ``worker_init_fn=worker_init`` in the ``DataLoader``
(one thread per worker: torch element-wise work is many times slower with more in workers).
"""

from __future__ import annotations

import os

import torch

from uprightnet.data.datasets import SyntheticSource, TrainView
from uprightnet.data.synthetic.config import SynthConfig


def worker_init(_worker_id: int = 0) -> None:
    """``DataLoader(worker_init_fn=...)``: one thread per worker process."""
    os.environ["OMP_NUM_THREADS"] = "1"
    torch.set_num_threads(1)


class SyntheticRooms(TrainView):
    """``length`` samples of the synthetic dataset ``(config, seed)``, rendered when asked for.

    Items: ``image`` ``(3, H, W)`` in [0, 1], ``normals`` ``(3, H, W)``, ``mask`` ``(H, W)``, ``K``,
    ``up``, ``index``. ``fov_crop``: ``(min, max)`` vertical FoV in degrees of the paper's random
    crop (resized back to the configured size), or ``None``.
    """

    def __init__(
        self, config: SynthConfig, seed: int, length: int, fov_crop: tuple[float, float] | None = None
    ) -> None:
        if length < 0:
            raise ValueError(f"length must be non-negative, got {length}")
        super().__init__(SyntheticSource(config, seed, length), (config.width, config.height), fov_crop, seed)
