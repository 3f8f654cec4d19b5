"""The networks' encoders on ONNX Runtime: the same numbers as torch in float32, two to three times
faster on a CPU.

The estimator's networks spend nearly all their time in the encoder (EfficientNet-Lite or ResNet).
:func:`onnx_encoder` exports a network's encoder to ONNX once (cached on disk, keyed by a digest of
its weights) and returns an :class:`OnnxEncoder`, a drop-in ``nn.Module`` that gives the same
feature maps through an ONNX Runtime session; the heads, decoders and every piece of geometry stay
in torch, one copy each. Measured on one 640x480 photo, one thread, float32 (``python -m
benchmarks.hybrid``): the up network 60 -> 30 ms, the quarter-turn classifier's four looks
169 -> 87 ms on an AVX2 CPU, with answers equal to 1e-5.

Used where the networks run in float32 on the CPU (:attr:`EstimatorConfig.runtime` ``auto``): a
CPU that runs bfloat16 natively keeps torch's bfloat16 autocast, which ONNX Runtime's CPU kernels
do not have. An encoder that takes the camera's rays beside the image stays in torch.

Sessions run ``threads`` intra-op threads (default 1) and never spin while they wait, so that a
machine busy with other work does not stall them. :class:`ProcessThread` is the one helper thread
that work beside the networks runs on (half a batch here, the estimator's line segments), made
again in a forked worker process.
"""

from __future__ import annotations

import hashlib
import io
import logging
import os
import warnings
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from torch import Tensor, nn

__all__ = ["OnnxEncoder", "ProcessThread", "cache_dir", "onnx_available", "onnx_encoder", "split_batches"]

log = logging.getLogger(__name__)
T = TypeVar("T")

OPSET = 17
STAGES = 5
"""An encoder's feature maps, strides 2 to 32 (:class:`uprightnet.models.uprightnet.LiteEncoder`)."""
MULTIPLE = 32
"""Input sides that the exported graph runs as torch does (the estimator's inputs always are)."""


def onnx_available() -> bool:
    """Whether ONNX Runtime and the ``onnx`` package (which torch's exporter needs) are installed.

    ``onnx`` is only looked for, not imported (importing it takes 0.7 s, and an encoder already in
    the cache never needs it): the exporter imports it when it runs."""
    import importlib.util

    try:
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return importlib.util.find_spec("onnx") is not None


def cache_dir() -> Path:
    """Where exported encoders are kept: ``$UPRIGHTNET_CACHE``, else ``$XDG_CACHE_HOME/uprightnet``,
    else ``~/.cache/uprightnet``."""
    if os.environ.get("UPRIGHTNET_CACHE"):
        return Path(os.environ["UPRIGHTNET_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "uprightnet"


def _digest(module: nn.Module) -> str:
    """A digest of ``module``'s parameters and buffers (names, shapes and values) and its class."""
    h = hashlib.sha256(f"{type(module).__module__}.{type(module).__qualname__}|opset{OPSET}".encode())
    for name, value in module.state_dict().items():
        h.update(f"{name}{tuple(value.shape)}{value.dtype}".encode())
        h.update(value.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:24]


class _Stages(nn.Module):
    """The encoder's forward as a tuple of its feature maps (what the exporter traces)."""

    def __init__(self, encoder: nn.Module) -> None:
        super().__init__()
        self.encoder = encoder

    def forward(self, x: Tensor) -> tuple[Tensor, ...]:
        return tuple(self.encoder(x))


def _export(encoder: nn.Module, example: Tensor) -> bytes:
    """``encoder`` (eval mode, float32) as ONNX bytes, batch, height and width dynamic."""
    names = [f"stage{i}" for i in range(STAGES)]
    dims = {0: "batch", 2: "height", 3: "width"}
    buffer = io.BytesIO()
    wrapper = _Stages(encoder).eval()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the tracer's warnings are not the user's business
        torch.onnx.export(
            wrapper,
            (example.float().contiguous(),),
            buffer,  # type: ignore[arg-type]  # a file object is taken as well as a path
            input_names=["x"],
            output_names=names,
            dynamic_axes={"x": dims, **dict.fromkeys(names, dims)},
            opset_version=OPSET,
            dynamo=False,
        )
    return buffer.getvalue()


def _onnx_bytes(encoder: nn.Module, example: Tensor) -> bytes:
    """The exported encoder, from the cache where it is there, else exported (and cached where the
    cache folder can be written)."""
    from uprightnet.io import atomic_write

    path = cache_dir() / "onnx" / f"encoder-{_digest(encoder)}.onnx"
    try:
        return path.read_bytes()
    except OSError:
        pass
    data = _export(encoder, example)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda tmp: tmp.write_bytes(data))
    except OSError as error:  # a read-only home: export again next time
        log.debug("could not cache the exported encoder at %s: %s", path, error)
    return data


class ProcessThread:
    """One helper thread of this process's own, made on first use, and made again in a process
    forked from this one (a pool inherited across a fork has no thread behind it)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._pool: tuple[int, ThreadPoolExecutor] | None = None  # (its process, the pool)

    def submit(self, fn: Callable[..., T], *args: Any) -> Future[T]:
        """``fn(*args)`` on the thread."""
        if self._pool is None or self._pool[0] != os.getpid():
            self._pool = (os.getpid(), ThreadPoolExecutor(1, thread_name_prefix=self.name))
        return self._pool[1].submit(fn, *args)


_SPLIT = {"on": True}


def split_batches(on: bool) -> None:
    """Whether this process's :class:`OnnxEncoder` runs a batch as two halves in two threads
    (on by default; off in a worker process that has one core to itself)."""
    _SPLIT["on"] = on


class OnnxEncoder(nn.Module):
    """An encoder run by ONNX Runtime: ``(B, 3, H, W)`` float -> the list of its feature maps, as
    the torch encoder it was exported from gives them (float32, on the CPU, no gradients).

    ``fallback``: the torch encoder, run instead for an input whose sides are not multiples of
    :data:`MULTIPLE` (the exported graph holds the "same" paddings of those sizes).
    A batch of two or more runs as two halves at once, one in a second thread (the quarter-turn
    classifier's four looks: on two cores in half the time, the same answers; a session may run
    in several threads at once). Each half runs on the session's ``threads``, which never spin,
    so a busy machine loses nothing to it; worker processes of one core each
    (:mod:`uprightnet.inference.parallel`) turn it off (:func:`split_batches`)."""

    def __init__(self, data: bytes, threads: int = 1, fallback: nn.Module | None = None) -> None:
        super().__init__()
        self.fallback = fallback
        self._helper = ProcessThread("uprightnet-onnx")
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
        options.log_severity_level = 3
        self.session = ort.InferenceSession(data, options, providers=["CPUExecutionProvider"])
        self.outputs = [o.name for o in self.session.get_outputs()]

    def forward(self, x: Tensor, rays: Tensor | None = None) -> list[Tensor]:
        if rays is not None:
            raise ValueError("an ONNX encoder takes the image alone")
        if self.fallback is not None and (x.shape[-1] % MULTIPLE or x.shape[-2] % MULTIPLE):
            return list(self.fallback(x))
        array = np.ascontiguousarray(x.detach().float().cpu().numpy())
        if len(array) < 2 or not _SPLIT["on"]:
            return [torch.from_numpy(a) for a in self._run(array)]
        half = (len(array) + 1) // 2
        other = self._helper.submit(self._run, array[half:])
        first = self._run(array[:half])
        return [torch.from_numpy(np.concatenate(p)) for p in zip(first, other.result(), strict=True)]

    def _run(self, array: np.ndarray) -> list[np.ndarray]:
        return self.session.run(self.outputs, {"x": array})  # type: ignore[no-any-return]


def onnx_encoder(
    encoder: nn.Module, threads: int = 1, example_size: tuple[int, int] = (256, 192)
) -> OnnxEncoder:
    """``encoder`` (a torch module taking ``(B, 3, H, W)`` and returning its feature maps) as an
    :class:`OnnxEncoder` of ``threads`` intra-op threads; ``example_size`` ``(W, H)``: the traced
    input (any size runs afterwards; the padding of "same" convolutions is traced as constants,
    so the sizes the estimator uses, multiples of 32, give torch's numbers; any other size runs
    on ``encoder`` itself)."""
    example = torch.rand(1, 3, example_size[1], example_size[0])
    encoder = encoder.eval().float()
    return OnnxEncoder(_onnx_bytes(encoder, example), threads, fallback=encoder)
