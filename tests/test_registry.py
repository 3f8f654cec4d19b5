"""The shipped model: small enough, loads strictly and safely, and works."""

import math

import numpy as np
import pytest
import torch

from uprightnet.data.synthetic.config import SynthConfig
from uprightnet.data.synthetic.sample import render_sample
from uprightnet.evaluation.metrics import errors_deg
from uprightnet.registry import DEFAULT_MODEL, MODELS, WEIGHTS_DIR, load_model, resolve


def test_shipped_model_file_is_small_and_registered():
    path = resolve()
    assert path == WEIGHTS_DIR / MODELS[DEFAULT_MODEL]
    assert path.stat().st_size <= 25 * 2**20
    state = torch.load(path, weights_only=True)
    assert all(v.dtype in (torch.float16, torch.int64) for v in state["model"].values())


def test_shipped_model_predicts_synthetic_rooms():
    model = load_model()
    assert not model.training
    samples = [render_sample(SynthConfig(), 424242, i) for i in range(6)]  # unseen seed
    image = torch.stack([torch.from_numpy(s.image).permute(2, 0, 1).float() / 255 for s in samples])
    with torch.no_grad():
        up = model(image).up.double().numpy()
    np.testing.assert_allclose(np.linalg.norm(up, axis=1), 1, atol=1e-9)
    err = errors_deg(up, np.stack([s.up for s in samples]))["angle"]
    assert np.median(err) < 15.0, f"median error {np.median(err):.1f} deg"


def test_unknown_model_name_is_a_clear_error():
    with pytest.raises(FileNotFoundError, match="neither a model name"):
        resolve("no-such-model")
    assert math.isfinite(float(load_model(str(resolve())).std.sum()))
