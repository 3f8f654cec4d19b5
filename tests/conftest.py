"""Shared test helpers: per-dtype tolerances and random problem generators."""

from __future__ import annotations

import pytest
import torch

TOLERANCES = {torch.float32: 1e-5, torch.float64: 1e-10}

# the suite runs one worker process a core (pytest-xdist, pyproject.toml): each on one thread, as
# uprightnet's own worker processes run (two threads each on a loaded 2-core host stall badly)
torch.set_num_threads(1)


@pytest.fixture(params=[torch.float32, torch.float64], ids=["float32", "float64"])
def dtype(request: pytest.FixtureRequest) -> torch.dtype:
    return request.param
