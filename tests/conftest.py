"""Shared test helpers: per-dtype tolerances and random problem generators."""

from __future__ import annotations

import pytest
import torch

TOLERANCES = {torch.float32: 1e-5, torch.float64: 1e-10}


@pytest.fixture(params=[torch.float32, torch.float64], ids=["float32", "float64"])
def dtype(request: pytest.FixtureRequest) -> torch.dtype:
    return request.param
