"""The one precision rule (:mod:`uprightnet.precision`), with the CPU's capability mocked both ways:
no test depends on the CPU it runs on."""

import pytest
import torch

import uprightnet.precision as precision
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.precision import (
    _inference_bf16,
    _native_bf16,
    autocast_dtype,
    cpu_infers_bf16,
    cpu_lacks_amx,
    cpu_lacks_bf16,
    cpu_runs_bf16,
    float32_on_cpu,
)

AMX = {"amx_bf16": True, "avx512_bf16": True, "avx2": True}
AVX512_ONLY = {"amx_bf16": False, "avx512_bf16": False, "avx512_f": True, "avx2": True}
AVX2_ONLY = {"amx_bf16": False, "avx512_bf16": False, "avx2": True}
ZEN = {"amx_bf16": False, "avx512_bf16": True, "avx512_f": True, "avx2": True}  # AVX-512 BF16, no AMX


@pytest.mark.parametrize(
    ("capability", "features", "isa", "native", "inference"),
    [
        ("AVX512", AMX, "", True, True),  # a Xeon with AMX
        ("AVX512", ZEN, "", True, False),  # AVX-512 BF16 without AMX (Zen 4 and 5): fp32 graphs
        ("AVX512", AVX512_ONLY, "", False, False),  # AVX-512 without its bf16 extension: emulated
        ("AVX2", AVX2_ONLY, "", False, False),  # an AVX2-only CPU (most laptops)
        ("AVX2", AMX, "", False, False),  # ATEN_CPU_CAPABILITY=avx2 on the AMX host
        ("AVX512", AMX, "AVX2", False, False),  # ONEDNN_MAX_CPU_ISA=AVX2 on the AMX host
        ("AVX512", AMX, "avx512_core", False, False),
        ("AVX512", AMX, "AVX512_CORE_BF16", True, False),  # oneDNN kept below AMX
        ("AVX512", AMX, "AVX512_CORE_AMX", True, True),
        ("DEFAULT", {}, "", False, False),
    ],
)
def test_bf16_only_where_the_cpu_runs_it_natively(capability, features, isa, native, inference):
    assert _native_bf16(capability, features, isa) is native
    assert _inference_bf16(capability, features, isa) is inference


@pytest.fixture
def cpu_kind(monkeypatch):
    """Set what torch says of the CPU: ``cpu_kind("amx")`` or ``cpu_kind("avx2")``."""

    def set_kind(kind: str) -> None:
        kinds = {"amx": ("AVX512", AMX), "avx2": ("AVX2", AVX2_ONLY), "zen": ("AVX512", ZEN)}
        capability, features = kinds[kind]
        monkeypatch.setattr(torch.backends.cpu, "get_cpu_capability", lambda: capability)
        monkeypatch.setattr(torch.cpu, "get_capabilities", lambda: dict(features), raising=False)
        flags = frozenset(k for k, v in features.items() if v)  # what Linux would list
        monkeypatch.setattr(precision, "_linux_cpu_flags", lambda: flags)
        monkeypatch.delenv("ATEN_CPU_CAPABILITY", raising=False)
        monkeypatch.delenv("ONEDNN_MAX_CPU_ISA", raising=False)
        monkeypatch.delenv("DNNL_MAX_CPU_ISA", raising=False)
        cpu_runs_bf16.cache_clear()
        cpu_infers_bf16.cache_clear()

    yield set_kind
    cpu_runs_bf16.cache_clear()
    cpu_infers_bf16.cache_clear()


@pytest.mark.parametrize("training", [False, True])
def test_auto_is_bf16_on_an_amx_cpu_and_fp32_on_an_avx2_cpu(cpu_kind, training):
    cpu_kind("amx")
    assert autocast_dtype("auto", "cpu", training) == torch.bfloat16
    cpu_kind("avx2")
    assert autocast_dtype("auto", "cpu", training) is None
    # asked for by name, whatever the CPU
    assert autocast_dtype("bf16", "cpu", training) == torch.bfloat16
    cpu_kind("amx")
    assert autocast_dtype("fp32", "cpu", training) is None
    # AVX-512 BF16 without AMX: bf16 to train in torch, float32 (ONNX Runtime's graphs) to infer
    cpu_kind("zen")
    assert autocast_dtype("auto", "cpu", training) == (torch.bfloat16 if training else None)


def test_the_isa_cap_in_the_environment_counts(cpu_kind, monkeypatch):
    cpu_kind("amx")
    monkeypatch.setenv("ONEDNN_MAX_CPU_ISA", "AVX2")
    cpu_runs_bf16.cache_clear()
    assert autocast_dtype("auto", "cpu") is None


def test_cuda_keeps_its_rule():
    # inference in float32 on a GPU, as before; training autocasts (bf16 or fp16, as the GPU has)
    assert autocast_dtype("auto", "cuda") is None
    assert autocast_dtype("fp16", "cuda", training=True) == torch.float16


def test_unknown_precision_is_an_error():
    with pytest.raises(ValueError, match="precision"):
        EstimatorConfig(precision="fp8")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="precision"):
        autocast_dtype("fp8", "cpu")


@pytest.mark.parametrize(("kind", "expected"), [("amx", torch.bfloat16), ("avx2", None), ("zen", None)])
def test_the_estimator_autocasts_as_the_rule_says(cpu_kind, kind, expected):
    cpu_kind(kind)
    estimator = Estimator(EstimatorConfig(method="lines"))
    with estimator._inference():
        enabled = torch.is_autocast_enabled("cpu")
        dtype = torch.get_autocast_dtype("cpu")
    assert enabled is (expected is not None)
    if expected is not None:
        assert dtype == expected


def test_the_trainer_autocasts_as_the_rule_says(cpu_kind, tmp_path):
    from dataclasses import replace

    from tests.helpers import tiny_train_config
    from uprightnet.training.loop import Trainer

    config = replace(tiny_train_config(tmp_path), precision="auto", device="cpu")
    cpu_kind("avx2")
    assert Trainer(config).amp is None
    cpu_kind("amx")
    assert Trainer(config).amp == torch.bfloat16
    cpu_kind("zen")
    assert Trainer(config).amp == torch.bfloat16


def test_float32_is_told_without_torch_where_the_cpu_flags_show_no_bf16(cpu_kind, monkeypatch):
    cpu_kind("avx2")
    assert cpu_lacks_bf16() and float32_on_cpu("auto")
    cpu_kind("amx")  # the flags show bf16: torch is asked, and says bf16
    assert not cpu_lacks_bf16() and not float32_on_cpu("auto")
    assert float32_on_cpu("fp32") and not float32_on_cpu("bf16")
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")  # torch capped below bf16 on the AMX host
    assert cpu_lacks_bf16() and float32_on_cpu("auto")
    monkeypatch.delenv("ATEN_CPU_CAPABILITY")
    monkeypatch.setattr(precision, "_linux_cpu_flags", lambda: None)  # not Linux: torch decides
    assert not cpu_lacks_bf16() and not float32_on_cpu("auto")
    cpu_kind("zen")  # bf16 in the flags but no AMX: float32 to infer, told without torch
    assert not cpu_lacks_bf16() and cpu_lacks_amx() and float32_on_cpu("auto")
    cpu_kind("amx")
    monkeypatch.setenv("ONEDNN_MAX_CPU_ISA", "AVX512_CORE_BF16")
    assert not cpu_lacks_bf16() and cpu_lacks_amx() and float32_on_cpu("auto")


def test_an_amx_cpu_keeps_torch_bf16_rather_than_graphs(cpu_kind):
    cpu_kind("amx")
    assert not Estimator(EstimatorConfig()).networks.graphs_allowed()
    cpu_kind("avx2")
    assert Estimator(EstimatorConfig()).networks.graphs_allowed()
    cpu_kind("zen")
    assert Estimator(EstimatorConfig()).networks.graphs_allowed()
