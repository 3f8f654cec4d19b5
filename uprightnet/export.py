"""ONNX export of the network (its per-pixel maps); the solver stays in torch / numpy.

The exported graph takes ``image`` ``(B, 3, H, W)`` float32 RGB in [0, 1] (batch, height and width
dynamic; multiples of 32 avoid rounding) and returns ``frames`` ``(B, 9, H, W)``, ``layout``
``(B, 3, H, W)`` and ``weights`` ``(B, 3, H, W)``, exactly :meth:`UprightNet.maps`; the up vector
is :func:`uprightnet.models.solve_from_maps` of them, in float32 or better, as in torch.
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

import torch
from torch import Tensor, nn

__all__ = ["export_onnx"]

log = logging.getLogger(__name__)


class _Maps(nn.Module):
    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, image: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        return self.model.maps(image)  # type: ignore[no-any-return, operator]


def export_onnx(
    model: nn.Module, path: str | Path, size: tuple[int, int] = (256, 192), opset: int = 17
) -> Path:
    """Write ``model``'s maps as an ONNX file (atomically) and return its path.

    Args:
        model: an :class:`~uprightnet.models.UprightNet` (exported in eval mode, float32).
        path: the ``.onnx`` file.
        size: ``(width, height)`` of the example input used for tracing.
        opset: the ONNX opset.
    """
    from uprightnet.io import atomic_write

    if not hasattr(model, "maps"):
        raise ValueError("ONNX export covers UprightNet networks (per-pixel maps), not the baselines")
    if getattr(model, "takes_intrinsics", False):
        raise ValueError("ONNX export of a camera-aware network (model.ray_input) is not supported yet")
    wrapper = _Maps(model).eval().float()
    example = torch.rand(1, 3, size[1], size[0])
    dims = {0: "batch", 2: "height", 3: "width"}

    def write(tmp: Path) -> None:
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")  # the exporter's tracer warnings are not the user's business
            torch.onnx.export(
                wrapper,
                (example,),
                str(tmp),
                input_names=["image"],
                output_names=["frames", "layout", "weights"],
                dynamic_axes={"image": dims, "frames": dims, "layout": dims, "weights": dims},
                opset_version=opset,
                dynamo=False,
            )

    path = Path(path)
    atomic_write(path, write)
    return path
