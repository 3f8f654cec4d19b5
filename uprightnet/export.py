"""ONNX export of an up-vector network; UprightNet's solver stays in torch / numpy.

The exported graph takes ``image`` ``(B, 3, H, W)`` float32 RGB in [0, 1] (batch, height and width
dynamic; multiples of 32 avoid rounding). An UprightNet's returns ``frames`` ``(B, 9, H, W)``,
``layout`` ``(B, 3, H, W)`` and ``weights`` ``(B, 3, H, W)``, exactly :meth:`UprightNet.maps`;
the up vector is :func:`uprightnet.models.solve_from_maps` of them, in float32 or better, as in
torch. The pitch and roll regression (the default network) returns ``up`` ``(B, 3)`` itself.
"""

from __future__ import annotations

import logging
from pathlib import Path

import torch
from torch import Tensor, nn

__all__ = ["export_onnx"]

log = logging.getLogger(__name__)


class _Up(nn.Module):
    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, image: Tensor) -> Tensor:
        return self.model(image).up  # type: ignore[no-any-return]


class _Maps(nn.Module):
    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, image: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        return self.model.maps(image)  # type: ignore[no-any-return, operator]


def export_onnx(
    model: nn.Module, path: str | Path, size: tuple[int, int] = (256, 192), opset: int = 17
) -> Path:
    """Write ``model`` as an ONNX file (atomically) and return its path: an UprightNet's maps, or
    a regression network's up vector.

    Args:
        model: an :class:`~uprightnet.models.UprightNet` or a ``head=regression``
            :class:`~uprightnet.models.baselines.BaselineNet` (exported in eval mode, float32).
        path: the ``.onnx`` file.
        size: ``(width, height)`` of the example input used for tracing.
        opset: the ONNX opset.
    """
    from uprightnet.io import atomic_write

    head = getattr(getattr(model, "config", None), "head", None)
    if hasattr(model, "maps"):
        if getattr(model, "takes_intrinsics", False):
            raise ValueError("ONNX export of a camera-aware network (model.ray_input) is not supported yet")
        wrapper: nn.Module = _Maps(model)
        outputs = ["frames", "layout", "weights"]
    elif head == "regression":
        wrapper, outputs = _Up(model), ["up"]
    else:
        raise ValueError(f"ONNX export covers UprightNet and the regression network, not a {head!r} network")
    wrapper = wrapper.eval().float()
    example = torch.rand(1, 3, size[1], size[0])
    dims = {0: "batch", 2: "height", 3: "width"}
    axes = {"image": dims, **{k: ({0: "batch"} if k == "up" else dims) for k in outputs}}

    from uprightnet.inference.runtime import to_onnx

    data = to_onnx(wrapper, example, "image", outputs, axes, opset)
    path = Path(path)
    atomic_write(path, lambda tmp: tmp.write_bytes(data))
    return path
