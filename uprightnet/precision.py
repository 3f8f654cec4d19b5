"""The one precision rule of inference and training: bfloat16 only where the CPU runs it natively.

A CPU with AMX or AVX-512 BF16 (recent Intel Xeons, AMD Zen 4 and later) multiplies bfloat16 in
hardware; every other CPU (AVX2 only: most laptops, desktops and cloud VMs) emulates it, about ten
times slower than float32. So ``auto`` means:

- in training on a CPU: bfloat16 autocast where :func:`cpu_runs_bf16` (the CPU has the
  instructions *and* torch and oneDNN may use them: ``ATEN_CPU_CAPABILITY=avx2`` or
  ``ONEDNN_MAX_CPU_ISA=AVX2`` make a CPU count as one without), float32 elsewhere;
- in inference on a CPU: bfloat16 where :func:`cpu_infers_bf16`, i.e. natively *with AMX* (its
  tile multiplies, 2-6 times faster than float32 in torch on the Intel host); float32 elsewhere,
  AVX-512 BF16 without AMX included: there the float32 graphs on ONNX Runtime take half the time
  of the networks in torch's bfloat16 (AMD EPYC with AVX-512 BF16: up network 4.8 against 9.5 ms,
  the estimate 20 against 26 ms; ``docs/experiments/2026-12-24-bf16-without-amx.md``);
- on CUDA, as it always was: training autocasts to bfloat16 where the GPU has it (float16
  otherwise), inference runs in float32.

``fp32`` and ``bf16`` ask for one or the other whatever the hardware (``fp16``: training on a GPU).
Apart from the layers that use it, with torch imported only when asked, so that the command line
can offer :data:`PRECISIONS` without loading torch; and :func:`float32_on_cpu` answers without
torch where Linux's CPU flags show no AMX (an estimate whose networks run on ONNX Runtime then
never loads it).
"""

from __future__ import annotations

import functools
import os
from typing import TYPE_CHECKING, Literal, get_args

if TYPE_CHECKING:
    import torch

__all__ = [
    "PRECISIONS",
    "Precision",
    "autocast_dtype",
    "cpu_infers_bf16",
    "cpu_lacks_amx",
    "cpu_lacks_bf16",
    "cpu_runs_bf16",
    "float32_on_cpu",
    "onednn_isa_cap",
]

Precision = Literal["auto", "fp32", "bf16"]
PRECISIONS: tuple[str, ...] = get_args(Precision)

_BELOW_BF16 = {"SSE41", "AVX", "AVX2", "AVX2_VNNI", "AVX2_VNNI_2", "AVX512_CORE", "AVX512_CORE_VNNI"}
"""oneDNN's ISA caps (``ONEDNN_MAX_CPU_ISA``) below its first one with bfloat16 instructions."""

_BELOW_AMX = _BELOW_BF16 | {"AVX512_CORE_BF16", "AVX512_CORE_FP16", "AVX10_1_512"}
"""oneDNN's ISA caps below its first one with AMX."""


def cpu_capabilities() -> dict[str, object]:
    """The CPU's features as torch's cpuinfo reads them (``{"amx_bf16": True, ...}``); ``{}``
    where this torch cannot tell."""
    import torch

    get = getattr(torch.cpu, "get_capabilities", None)
    if get is None:
        return {}
    try:
        return dict(get())
    except Exception:  # an unusual platform: treat as unknown, hence float32
        return {}


def _native_bf16(capability: str, features: dict[str, object], onednn_isa: str) -> bool:
    """The rule itself, on what torch and the environment say: ATen's vector capability
    (``torch.backends.cpu.get_cpu_capability()``), the CPU's features, oneDNN's ISA cap."""
    if not capability.upper().startswith("AVX512"):  # AVX2, DEFAULT, or forced so: no bf16 kernels
        return False
    if onednn_isa.upper() in _BELOW_BF16:
        return False
    return bool(features.get("amx_bf16") or features.get("avx512_bf16"))


def _inference_bf16(capability: str, features: dict[str, object], onednn_isa: str) -> bool:
    """Inference's rule on the same inputs as :func:`_native_bf16`: natively, and with AMX."""
    native = _native_bf16(capability, features, onednn_isa)
    return native and bool(features.get("amx_bf16")) and onednn_isa.upper() not in _BELOW_AMX


def onednn_isa_cap() -> str:
    """oneDNN's instruction-set cap as the environment sets it (``ONEDNN_MAX_CPU_ISA``, or its
    older name ``DNNL_MAX_CPU_ISA``); ``""``: none."""
    return os.environ.get("ONEDNN_MAX_CPU_ISA") or os.environ.get("DNNL_MAX_CPU_ISA") or ""


@functools.cache
def _linux_cpu_flags() -> frozenset[str] | None:
    """The CPU's flags as Linux lists them (``/proc/cpuinfo``); ``None`` where it cannot be read."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.partition(":")[2].split())
    except OSError:
        return None
    return None


def cpu_lacks_bf16() -> bool:
    """Whether this CPU surely does not run bfloat16 natively, told without torch: the environment
    caps torch or oneDNN below it (``ATEN_CPU_CAPABILITY`` ``default`` or ``avx2``, an
    ``ONEDNN_MAX_CPU_ISA`` below AVX-512 BF16), or Linux lists neither ``amx_bf16`` nor
    ``avx512_bf16`` among its flags. ``False`` means "ask :func:`cpu_runs_bf16`"."""
    if os.environ.get("ATEN_CPU_CAPABILITY", "").lower() in ("default", "avx2"):
        return True
    if onednn_isa_cap().upper() in _BELOW_BF16:
        return True
    flags = _linux_cpu_flags()
    return flags is not None and not flags & {"amx_bf16", "avx512_bf16"}


def cpu_lacks_amx() -> bool:
    """Whether this CPU surely does not run bfloat16 with AMX, told without torch:
    :func:`cpu_lacks_bf16`, an ``ONEDNN_MAX_CPU_ISA`` below AMX, or no ``amx_bf16`` among Linux's
    flags. ``False`` means "ask :func:`cpu_infers_bf16`"."""
    if cpu_lacks_bf16() or onednn_isa_cap().upper() in _BELOW_AMX:
        return True
    flags = _linux_cpu_flags()
    return flags is not None and "amx_bf16" not in flags


def float32_on_cpu(precision: str) -> bool:
    """Whether ``precision`` means float32 in inference on the CPU (:func:`autocast_dtype`
    ``None``), without importing torch where :func:`cpu_lacks_amx` already tells."""
    if precision == "fp32":
        return True
    if precision != "auto":
        return False
    return cpu_lacks_amx() or not cpu_infers_bf16()


@functools.cache
def cpu_runs_bf16() -> bool:
    """Whether this CPU runs bfloat16 natively, for torch as it is set up here (see the module)."""
    import torch

    return _native_bf16(torch.backends.cpu.get_cpu_capability(), cpu_capabilities(), onednn_isa_cap())


@functools.cache
def cpu_infers_bf16() -> bool:
    """Whether inference's ``auto`` is bfloat16 on this CPU: natively, with AMX (see the module)."""
    import torch

    return _inference_bf16(torch.backends.cpu.get_cpu_capability(), cpu_capabilities(), onednn_isa_cap())


def autocast_dtype(precision: str, device: torch.device | str, training: bool = False) -> torch.dtype | None:
    """The autocast dtype of ``precision`` (``auto``, ``fp32``, ``bf16``; ``fp16`` too in training)
    on ``device``: ``None`` for float32. ``training``: the rules for a CPU without AMX and for CUDA
    differ (see the module)."""
    import torch

    kind = torch.device(device).type
    if precision == "fp32":
        return None
    if precision == "auto":
        if kind == "cpu":
            native = cpu_runs_bf16() if training else cpu_infers_bf16()
            return torch.bfloat16 if native else None
        if kind == "cuda" and training:
            return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
        return None
    dtypes = {"bf16": torch.bfloat16, "fp16": torch.float16}
    if precision not in dtypes:
        raise ValueError(f"precision must be one of auto, fp32, bf16, fp16, got {precision!r}")
    return dtypes[precision]
