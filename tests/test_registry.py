"""The shipped model: small enough, loads strictly and safely, and works."""

import math

import numpy as np
import pytest
import torch

from uprightnet.checkpoints import GZIP_MAGIC, load_checkpoint, save_checkpoint
from uprightnet.data.synthetic.config import SynthConfig
from uprightnet.data.synthetic.sample import render_sample
from uprightnet.evaluation.metrics import errors_deg
from uprightnet.registry import DEFAULT_MODEL, MODELS, WEIGHTS_DIR, load_model, resolve


def test_shipped_model_file_is_small_and_registered():
    path = resolve()
    assert path == WEIGHTS_DIR / MODELS[DEFAULT_MODEL]
    assert path.stat().st_size <= 25 * 2**20
    state = load_checkpoint(path)
    # int8 weights with float32 per-channel scales, float16 for the rest (used in float32)
    dtypes = {v.dtype for v in state["model"].values()}
    assert dtypes <= {torch.float16, torch.int8, torch.float32, torch.int64} and torch.int8 in dtypes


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


def test_int8_weights_round_trip():
    import importlib.util
    from pathlib import Path

    import torch

    from uprightnet.checkpoints import dequantize

    spec = importlib.util.spec_from_file_location(
        "export_model", Path(__file__).resolve().parents[1] / "scripts" / "export_model.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    state = {"conv.weight": torch.randn(32, 16, 3, 3), "bn.bias": torch.randn(32).half()}
    q = module.quantize_int8(state)
    assert q["conv.weight.int8"].dtype == torch.int8 and q["conv.weight.scale"].shape == (32,)
    stored = {"bn.bias": state["bn.bias"], **q}
    out = dequantize(stored)
    assert set(out) == {"conv.weight", "bn.bias"}
    err = (out["conv.weight"] - state["conv.weight"]).abs().amax((1, 2, 3))
    assert (err <= state["conv.weight"].abs().amax((1, 2, 3)) / 127 / 2 + 1e-6).all()  # half a step
    assert out["bn.bias"].dtype == torch.float32


def test_every_shipped_model_loads_and_all_fit_the_package_budget():
    from uprightnet.registry import MODELS, WEIGHTS_DIR, load_model

    total = sum((WEIGHTS_DIR / f).stat().st_size for f in MODELS.values())
    assert total <= 25 * 2**20
    for name in MODELS:
        assert load_model(name).training is False


def test_the_default_network_is_a_regression_and_the_maps_come_from_an_uprightnet():
    from uprightnet.inference import EstimatorConfig
    from uprightnet.models.baselines import BaselineNet
    from uprightnet.models.uprightnet import UprightNet
    from uprightnet.registry import DEFAULT_MAPS_MODEL

    config = EstimatorConfig()
    assert config.model is None and config.second_model is None
    assert config.maps_model == DEFAULT_MAPS_MODEL
    assert isinstance(load_model(DEFAULT_MAPS_MODEL), UprightNet)
    model = load_model()
    assert isinstance(model, BaselineNet) and model.config.head == "regression"
    with torch.no_grad():
        up = model(torch.rand(2, 3, 192, 256)).up
    assert up.shape == (2, 3) and torch.allclose(up.norm(dim=-1), torch.ones(2), atol=1e-5)


def test_the_shipped_quarter_turn_classifier_is_the_estimators_default():
    from uprightnet.inference import EstimatorConfig
    from uprightnet.models.orientation import OrientationNet
    from uprightnet.registry import DEFAULT_ORIENTATION_MODEL

    assert EstimatorConfig().orientation_model == DEFAULT_ORIENTATION_MODEL
    model = load_model(DEFAULT_ORIENTATION_MODEL)
    assert isinstance(model, OrientationNet)
    with torch.no_grad():
        assert model.turn_logits(torch.rand(2, 3, 192, 192)).shape == (2, 4)


def test_old_names_keep_working_and_the_maps_model_tells_turned_photos():
    from uprightnet.registry import ALIASES, DEFAULT_MAPS_MODEL

    for old, new in ALIASES.items():
        assert resolve(old) == resolve(new)
    model = load_model(DEFAULT_MAPS_MODEL)
    assert model.config.orientation_head and model.orientation is not None
    with torch.no_grad():
        pred = model(torch.rand(1, 3, 192, 256))
    assert pred.orientation is not None and pred.orientation.shape == (1, 4)


def test_the_shipped_model_loads_without_torchvision():
    # importing torchvision costs as much as torch itself; only the ResNet encoders need it
    import subprocess
    import sys

    code = (
        "import sys, uprightnet\n"
        "uprightnet.load_model(); uprightnet.load_model('real-lite0-turns')\n"
        "print('torchvision' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_a_gzipped_checkpoint_loads_as_the_same_model(tmp_path):
    state = load_checkpoint(resolve())
    plain, packed = tmp_path / "plain.pt", tmp_path / "packed.pt"
    rest = {k: v for k, v in state.items() if k != "format"}
    save_checkpoint(plain, rest)
    save_checkpoint(packed, rest, compress=True)
    assert packed.read_bytes()[:2] == GZIP_MAGIC and plain.read_bytes()[:2] != GZIP_MAGIC
    assert packed.stat().st_size < 0.95 * plain.stat().st_size
    again = load_checkpoint(packed)
    assert again.keys() == state.keys()
    assert all(torch.equal(again["model"][k], state["model"][k]) for k in state["model"])
    x = torch.rand(1, 3, 192, 256)
    with torch.no_grad():
        assert torch.equal(load_model(str(packed))(x).up, load_model(str(plain))(x).up)
    packed.write_bytes(packed.read_bytes()[:1000])  # cut short
    with pytest.raises(ValueError, match="not a readable uprightnet checkpoint"):
        load_checkpoint(packed)
