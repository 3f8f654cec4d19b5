"""The networks' encoders on ONNX Runtime (:mod:`uprightnet.inference.runtime`): torch's numbers,
cached once, chosen by :attr:`EstimatorConfig.runtime`."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uprightnet.examples import example_path, example_truth
from uprightnet.inference import Estimator, EstimatorConfig, graphs
from uprightnet.inference import runtime as rt
from uprightnet.registry import DEFAULT_MODEL, load_model

pytestmark = pytest.mark.skipif(not graphs.onnx_available(), reason="onnx and onnxruntime not installed")


@pytest.fixture(scope="module")
def encoder() -> torch.nn.Module:
    return load_model(DEFAULT_MODEL).encoder.eval()


@pytest.fixture(scope="module")
def onnx(encoder, tmp_path_factory) -> rt.OnnxEncoder:
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("UPRIGHTNET_CACHE", str(tmp_path_factory.mktemp("cache")))
        return rt.onnx_encoder(encoder)


@pytest.mark.parametrize("size", [(256, 192), (192, 256), (192, 192), (320, 224)], ids=str)
def test_the_onnx_encoder_gives_torchs_feature_maps(encoder, onnx, size):
    """Any batch and any multiple-of-32 size (the export traced one, 256x192), every stage."""
    x = torch.rand(2, 3, size[1], size[0], generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        want = encoder(x)
    got = onnx(x)
    assert len(got) == len(want) == rt.STAGES
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape and g.dtype == torch.float32
        torch.testing.assert_close(g, w, atol=2e-4, rtol=1e-3)


def test_a_size_off_the_multiple_runs_on_torch(encoder, onnx, monkeypatch):
    x = torch.rand(1, 3, 200, 250)

    def fails(*args, **kwargs):
        raise AssertionError("ONNX Runtime asked about a size its graph does not hold")

    monkeypatch.setattr(onnx.session, "run", fails)
    with torch.no_grad():
        want = encoder(x)
    for g, w in zip(onnx(x), want, strict=True):
        torch.testing.assert_close(g, w)
    with pytest.raises(ValueError, match="image alone"):
        onnx(torch.rand(1, 3, 192, 256), rays=torch.rand(1, 3, 192, 256))


def test_the_export_is_cached_by_its_weights(encoder, tmp_path, monkeypatch):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(tmp_path))
    rt.onnx_encoder(encoder)
    files = list((tmp_path / "onnx").glob("encoder-*.onnx"))
    assert len(files) == 1 and files[0].stat().st_size > 1_000_000
    exported = []
    monkeypatch.setattr(rt, "_export", lambda *a: exported.append(1) or files[0].read_bytes())
    rt.onnx_encoder(encoder)
    assert exported == []  # read back, not exported again
    changed = load_model(DEFAULT_MODEL).encoder.eval()
    with torch.no_grad():
        next(changed.parameters()).add_(0.01)
    assert rt._digest(changed) != rt._digest(encoder)
    rt.onnx_encoder(changed)
    assert exported == [1]


def test_an_unwritable_cache_still_runs(encoder, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(blocker))
    x = torch.rand(1, 3, 192, 256)
    with torch.no_grad():
        want = encoder(x)[-1]
    torch.testing.assert_close(rt.onnx_encoder(encoder)(x)[-1], want, atol=2e-4, rtol=1e-3)


def test_the_estimator_gives_the_same_answer_on_either_runtime(monkeypatch, tmp_path):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(tmp_path))
    estimates = {}
    for runtime in ("torch", "onnx"):
        est = Estimator(EstimatorConfig(runtime=runtime, precision="fp32"))
        assert isinstance(est.model.encoder, rt.OnnxEncoder) == (runtime == "onnx")
        assert isinstance(est.orientation_model.encoder, rt.OnnxEncoder) == (runtime == "onnx")
        estimates[runtime] = est.estimate(example_path(), K=np.array(example_truth()["K"]))
    a, b = estimates["torch"], estimates["onnx"]
    assert float(np.degrees(np.arccos(np.clip(a.up @ b.up, -1, 1)))) < 1e-3
    assert a.turned == b.turned and a.n_vertical == b.n_vertical
    np.testing.assert_allclose(a.turn_probabilities, b.turn_probabilities, atol=1e-4)


def test_auto_takes_onnx_only_for_float32_on_the_cpu(monkeypatch, tmp_path):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(tmp_path))
    assert isinstance(Estimator(EstimatorConfig(precision="fp32")).model.encoder, rt.OnnxEncoder)
    assert not isinstance(Estimator(EstimatorConfig(precision="bf16")).model.encoder, rt.OnnxEncoder)
    with pytest.raises(ValueError, match="runtime onnx needs"):
        Estimator(EstimatorConfig(precision="bf16", runtime="onnx")).model  # noqa: B018
    monkeypatch.setattr(graphs, "onnx_available", lambda: False)
    monkeypatch.setattr(graphs, "onnxruntime_available", lambda: False)
    assert not isinstance(Estimator(EstimatorConfig(precision="fp32")).model.encoder, rt.OnnxEncoder)


def test_an_encoder_the_exporter_cannot_take_stays_in_torch(monkeypatch, tmp_path, caplog):
    monkeypatch.setenv("UPRIGHTNET_CACHE", str(tmp_path))

    def cannot(*args, **kwargs):
        raise RuntimeError("unsupported operator")

    monkeypatch.setattr(rt, "_export", cannot)
    est = Estimator(EstimatorConfig(precision="fp32"))
    assert not isinstance(est.model.encoder, rt.OnnxEncoder)
    assert "unsupported operator" in caplog.text
    with pytest.raises(RuntimeError, match="unsupported operator"):
        Estimator(EstimatorConfig(precision="fp32", runtime="onnx")).model  # noqa: B018


def test_config_rejects_a_bad_runtime_or_thread_count():
    with pytest.raises(ValueError, match="runtime must be one of"):
        EstimatorConfig(runtime="tensorrt")
    with pytest.raises(ValueError, match="threads must be at least 1"):
        EstimatorConfig(threads=0)


def test_an_estimate_runs_torch_on_the_configured_threads_and_sets_them_back(monkeypatch):
    seen = []
    solve = Estimator._solve

    def spy(self, *args, **kwargs):
        seen.append(torch.get_num_threads())
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(Estimator, "_solve", spy)
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        for threads in (1, 2):
            est = Estimator(EstimatorConfig(threads=threads, orientation_model=None))
            est.estimate(example_path(), K=np.array(example_truth()["K"]))
            assert seen[-1] == threads and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_one_photo_finds_its_segments_beside_the_networks(monkeypatch):
    """``estimate`` hands LSD to a thread of its own while the networks run, and waits for it
    before the line fit: the same segments and answer as found in line."""
    import threading

    from uprightnet.inference import estimator as module

    where = []
    detect = module.detect_segments

    def spy(*args, **kwargs):
        where.append(threading.current_thread().name)
        return detect(*args, **kwargs)

    monkeypatch.setattr(module, "detect_segments", spy)
    est = Estimator(EstimatorConfig(orientation_model=None))
    K = np.array(example_truth()["K"])
    one = est.estimate(example_path(), K=K)
    assert where[-1].startswith("uprightnet-lines")
    inline = est._finish(est._prepare(example_path()), K, None, None, False)
    assert where[-1] == threading.current_thread().name
    np.testing.assert_allclose(one.up, inline.up, atol=1e-12)
    np.testing.assert_array_equal(one.segments, inline.segments)
    assert one.timings["lines"] > 0


def test_a_batch_runs_in_two_halves_unless_told_not_to(onnx, monkeypatch):
    import threading

    x = torch.rand(3, 3, 192, 192, generator=torch.Generator().manual_seed(1))
    threads, sizes = set(), []
    run = onnx.batched._run

    def spy(array):
        threads.add(threading.current_thread().name)
        sizes.append(len(array))
        return run(array)

    monkeypatch.setattr(onnx.batched, "_run", spy)
    split = onnx(x)
    assert sorted(sizes) == [1, 2] and len(threads) == 2
    sizes.clear()
    try:
        graphs.split_batches(False)
        whole = onnx(x)
    finally:
        graphs.split_batches(True)
    assert sizes == [3]
    for a, b in zip(split, whole, strict=True):
        torch.testing.assert_close(a, b, atol=1e-6, rtol=1e-5)
