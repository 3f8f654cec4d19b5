"""Torch's side of ONNX Runtime: the networks' encoders, and the export of whole networks.

Where a network has a whole graph (:mod:`uprightnet.inference.graphs`: the default up-vector
network and the quarter-turn classifier), :func:`export_graph` makes it once; the estimate then
runs without torch. Every other network running in float32 on the CPU has its encoder here.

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
machine busy with other work does not stall them (:class:`uprightnet.inference.graphs.Batched`).
"""

from __future__ import annotations

import hashlib
import io
import logging
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from uprightnet.inference.graphs import TOLERANCE, Batched, Role, cache_dir, session

__all__ = ["OnnxEncoder", "export_graph", "onnx_encoder", "to_onnx"]

log = logging.getLogger(__name__)

OPSET = 17
STAGES = 5
"""An encoder's feature maps, strides 2 to 32 (:class:`uprightnet.models.uprightnet.LiteEncoder`)."""
MULTIPLE = 32
"""Input sides that the exported graph runs as torch does (the estimator's inputs always are)."""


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


def to_onnx(
    module: nn.Module,
    example: Tensor,
    input_name: str,
    output_names: list[str],
    dynamic_axes: dict[str, dict[int, str]],
    opset: int = OPSET,
) -> bytes:
    """``module`` (eval mode) traced on ``example`` as ONNX bytes: torch's exporter (TorchScript
    tracing), its tracer's warnings kept from the user. The one call of the exporter here and in
    :func:`uprightnet.export.export_onnx`."""
    buffer = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the tracer's warnings are not the user's business
        torch.onnx.export(
            module,
            (example,),
            buffer,  # type: ignore[arg-type]  # a file object is taken as well as a path
            input_names=[input_name],
            output_names=output_names,
            dynamic_axes=dynamic_axes,
            opset_version=opset,
            dynamo=False,
        )
    return buffer.getvalue()


def _export(encoder: nn.Module, example: Tensor) -> bytes:
    """``encoder`` (eval mode, float32) as ONNX bytes, batch, height and width dynamic."""
    names = [f"stage{i}" for i in range(STAGES)]
    dims = {0: "batch", 2: "height", 3: "width"}
    axes = {"x": dims, **dict.fromkeys(names, dims)}
    return to_onnx(_Stages(encoder).eval(), example.float().contiguous(), "x", names, axes)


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
        self.batched = Batched(data, threads)
        self.session = self.batched.session

    def forward(self, x: Tensor, rays: Tensor | None = None) -> list[Tensor]:
        if rays is not None:
            raise ValueError("an ONNX encoder takes the image alone")
        if self.fallback is not None and (x.shape[-1] % MULTIPLE or x.shape[-2] % MULTIPLE):
            return list(self.fallback(x))
        return [torch.from_numpy(a) for a in self.batched.run(x.detach().float().cpu().numpy())]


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


class _WholeNetwork(nn.Module):
    """What a graph computes (:mod:`uprightnet.inference.graphs`): an up-vector network's up
    vectors (and their pitch and roll standard deviations, where it gives them), or a quarter-turn
    classifier's logits."""

    def __init__(self, model: nn.Module, role: Role) -> None:
        super().__init__()
        self.model = model
        self.role = role

    def outputs(self) -> list[str]:
        """The graph's output names: ``logits``; ``up``, and ``sigma`` for a network that says how
        sure it is (``model.uncertainty``)."""
        if self.role == "turns":
            return ["logits"]
        says_how_sure = getattr(getattr(self.model, "config", None), "uncertainty", False)
        return ["up", "sigma"] if says_how_sure else ["up"]

    def forward(self, x: Tensor) -> Tensor | tuple[Tensor, Tensor]:
        if self.role == "turns":
            return self.model.turn_logits(x).float()  # type: ignore[operator,no-any-return]
        pred = self.model(x)
        if getattr(pred, "orientation", None) is not None:
            raise ValueError("an up-vector network with an orientation head has no graph")
        sigma = getattr(pred, "sigma", None)
        return pred.up.float() if sigma is None else (pred.up.float(), sigma.float())


def export_graph(checkpoint: Path, role: Role, size: tuple[int, int]) -> bytes | None:
    """The graph of ``checkpoint``'s network in ``role`` for inputs ``(B, 3, H, W)`` of ``size =
    (W, H)`` as ONNX bytes, checked against torch on two random batches; ``None`` where the
    network has none: one that takes ``K``, an up-vector network with an orientation head (or a
    solver the exporter cannot trace), a graph whose numbers differ from torch's by more than
    :data:`~uprightnet.inference.graphs.TOLERANCE`."""
    from uprightnet.registry import load_model

    model = load_model(str(checkpoint)).float().eval()
    if getattr(model, "takes_intrinsics", False) or (role == "turns" and not hasattr(model, "turn_logits")):
        return None
    whole = _WholeNetwork(model, role).eval()
    names = whole.outputs()
    w, h = size
    generator = torch.Generator().manual_seed(0)
    checks = [torch.rand(n, 3, h, w, generator=generator) for n in (2, 1)]
    try:
        with torch.no_grad():
            axes = {k: {0: "batch"} for k in ["x", *names]}
            data = to_onnx(whole, checks[0], "x", names, axes)
            run = session(data, 1)
            for x in checks:
                ours = whole(x)
                ours = ours if isinstance(ours, tuple) else (ours,)
                theirs = run.run(names, {"x": x.numpy()})
                gap = max(float(np.abs(a - b.numpy()).max()) for a, b in zip(theirs, ours, strict=True))
                if not gap <= TOLERANCE:
                    log.warning(
                        "the %s graph of %s differs from torch by %.2g: torch runs it", role, checkpoint, gap
                    )
                    return None
    except Exception as error:  # a network the exporter cannot take: torch runs it
        log.debug("no %s graph for %s: %s", role, checkpoint, error)
        return None
    return data
