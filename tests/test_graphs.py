"""Whole networks on ONNX Runtime (:mod:`uprightnet.inference.graphs`): torch's numbers, a cache
keyed by the checkpoint, and an estimate that never imports torch once the graphs are cached."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from uprightnet.examples import example_path, example_truth
from uprightnet.inference import Estimator, EstimatorConfig, graphs
from uprightnet.inference.runtime import export_graph
from uprightnet.registry import (
    DEFAULT_MAPS_MODEL,
    DEFAULT_MODEL,
    DEFAULT_ORIENTATION_MODEL,
    load_model,
    resolve,
)

SIDE = EstimatorConfig().orientation_side  # the classifier's squares, as the estimator sizes them
pytestmark = pytest.mark.skipif(not graphs.onnx_available(), reason="onnx and onnxruntime not installed")


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """One cache folder for the module's graphs (each export costs seconds)."""
    path = tmp_path_factory.mktemp("graphs")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("UPRIGHTNET_CACHE", str(path))
        for role, name, size in (
            ("up", DEFAULT_MODEL, (256, 192)),
            ("turns", DEFAULT_ORIENTATION_MODEL, (SIDE, SIDE)),
        ):
            assert graphs.load_graph(resolve(name), role, size, export=export_graph) is not None
    return path


def test_the_up_graph_gives_torchs_up_vectors(cache, monkeypatch):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(cache))
    graph = graphs.load_graph(resolve(DEFAULT_MODEL), "up", (256, 192))
    x = torch.rand(3, 3, 192, 256, generator=torch.Generator().manual_seed(3))
    with torch.no_grad():
        pred = load_model(DEFAULT_MODEL)(x)
        want = torch.nn.functional.normalize(pred.up.double(), dim=-1).numpy()
    out = graph(x.numpy())
    got = out["up"]
    assert got.dtype == np.float64 and got.shape == (3, 3)
    np.testing.assert_allclose(got, want, atol=1e-5)
    # the default network says how sure it is, and its graph says the same
    assert out["sigma"].shape == (3, 2) and (out["sigma"] > 0).all()
    np.testing.assert_allclose(out["sigma"], pred.sigma.double().numpy(), rtol=1e-4)
    with pytest.raises(ValueError, match="takes"):
        graph(x[..., :224].numpy())  # another size: another graph


def test_the_turns_graph_gives_torchs_logits(cache, monkeypatch):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(cache))
    graph = graphs.load_graph(resolve(DEFAULT_ORIENTATION_MODEL), "turns", (SIDE, SIDE))
    x = torch.rand(4, 3, SIDE, SIDE, generator=torch.Generator().manual_seed(4))
    with torch.no_grad():
        want = load_model(DEFAULT_ORIENTATION_MODEL).turn_logits(x).numpy()
    np.testing.assert_allclose(graph(x.numpy())["logits"], want, atol=1e-4)


def test_a_network_without_a_graph_is_marked_and_runs_in_torch(cache, monkeypatch):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(cache))
    uprightnet = resolve(DEFAULT_MAPS_MODEL)  # its solver is not a graph
    assert graphs.load_graph(uprightnet, "up", (256, 192), export=export_graph) is None
    assert graphs.graph_path(uprightnet, "up", (256, 192)).with_suffix(".none").exists()
    assert (
        graphs.load_graph(resolve(DEFAULT_MODEL), "turns", (192, 192), export=export_graph) is None
    )  # no turn head
    est = Estimator(EstimatorConfig(model=DEFAULT_MAPS_MODEL, precision="fp32"))
    est.estimate(example_path(), K=np.array(example_truth()["K"]))
    assert est.networks.graph("model", (256, 192)) is None and est.networks._model is not None


def test_the_cache_is_keyed_by_the_checkpoint_and_the_size(tmp_path, monkeypatch):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(tmp_path))
    original = resolve(DEFAULT_MODEL)
    copy = tmp_path / "copy.pt"
    copy.write_bytes(original.read_bytes())
    assert graphs.graph_path(copy, "up", (256, 192)) == graphs.graph_path(original, "up", (256, 192))
    assert graphs.graph_path(original, "up", (192, 256)) != graphs.graph_path(original, "up", (256, 192))
    assert graphs.graph_path(original, "turns", (256, 192)) != graphs.graph_path(original, "up", (256, 192))
    changed = tmp_path / "changed.pt"
    changed.write_bytes(original.read_bytes() + b"\0")
    assert graphs.graph_path(changed, "up", (256, 192)) != graphs.graph_path(original, "up", (256, 192))


def test_graphs_are_not_used_where_torch_is_asked_for(cache, monkeypatch):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(cache))
    for config in (EstimatorConfig(runtime="torch"), EstimatorConfig(precision="bf16")):
        est = Estimator(config)
        assert est.networks.graph("model", (256, 192)) is None
    assert Estimator(EstimatorConfig(precision="fp32")).networks.graph("model", (256, 192)) is not None


def test_graphs_and_torch_give_the_same_estimate(cache, monkeypatch):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(cache))
    K = np.array(example_truth()["K"])
    out = {}
    for runtime in ("torch", "auto"):
        est = Estimator(EstimatorConfig(runtime=runtime, precision="fp32"))
        out[runtime] = [
            est.estimate(example_path(), K=K),
            est.estimate(
                np.rot90(np.asarray(__import__("PIL.Image").Image.open(example_path()).convert("RGB"))).copy()
            ),
        ]
        assert ("model" in est.networks.loaded()) and (est.networks._model is None) == (runtime == "auto")
    for a, b in zip(out["torch"], out["auto"], strict=True):
        np.testing.assert_allclose(a.up, b.up, atol=1e-5)
        np.testing.assert_allclose(a.turn_probabilities, b.turn_probabilities, atol=1e-5)
        assert a.turned == b.turned


def test_an_estimate_from_cached_graphs_never_imports_torch(cache):
    """A new process (as a cold ``uprightnet predict``) with the graphs cached: torch stays unloaded,
    on a CPU whose rule is float32 (forced so here: on an AMX host the rule is torch's bfloat16)."""
    K = json.dumps(example_truth()["K"])
    code = (
        "import sys, json, numpy as np\n"
        "from uprightnet.cli.main import main\n"
        f"assert main(['predict', {str(example_path())!r}, '--json']) == 0\n"
        "from uprightnet.inference import Estimator\n"
        f"e = Estimator().estimate({str(example_path())!r}, K=np.array(json.loads({K!r})))\n"
        "print('torch' in sys.modules)\n"
    )
    env = {**os.environ, "UPRIGHTNET_CACHE": str(cache), "ONEDNN_MAX_CPU_ISA": "AVX2"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "False"


def test_a_damaged_or_unwritable_cache_still_gives_the_graph(cache, tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(cache))
    data = graphs.graph_path(resolve(DEFAULT_MODEL), "up", (256, 192)).read_bytes()
    calls = []

    def export(checkpoint, role, size):
        calls.append(size)
        return data

    monkeypatch.setenv("UPRIGHTNET_CACHE", str(tmp_path / "cache"))
    path = graphs.graph_path(resolve(DEFAULT_MODEL), "up", (256, 192))
    path.parent.mkdir(parents=True)
    path.write_bytes(data[: len(data) // 3])  # cut short, as a full disk would leave it
    assert graphs.load_graph(resolve(DEFAULT_MODEL), "up", (256, 192), export=export) is not None
    assert calls == [(256, 192)] and "cannot be read" in caplog.text
    assert path.read_bytes() == data  # made again
    assert graphs.load_graph(resolve(DEFAULT_MODEL), "up", (256, 192), export=export) is not None
    assert len(calls) == 1  # from the cache now
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(blocker))
    assert graphs.load_graph(resolve(DEFAULT_MODEL), "up", (256, 192), export=export) is not None
    assert len(calls) == 2  # nowhere to keep it: exported, and used
