"""A network made leaner for inference: batch norms folded into their convolutions.

In eval mode a batch norm is a per-channel affine map, so the convolution before it can absorb
it (``W' = W * g / sqrt(var + eps)``, ``b' = (b - mean) * g / sqrt(var + eps) + beta``): the same
function in exact arithmetic, one pass over the activations fewer per layer. And a TensorFlow-style
"same" convolution of EfficientNet-Lite (``efficientnet-lite-pytorch``) pads its input in a
separate step; with stride 1 and an odd kernel that padding is symmetric, so an ordinary
convolution's own zero padding does it. On this project's 2-core CPU the two together take about
a seventh off a bfloat16 forward pass of EfficientNet-Lite0. The estimator folds its quarter-turn
classifier; its up-vector networks stay as trained (under bfloat16 the folded weights round
differently, and their answers move with it: see :mod:`uprightnet.inference.estimator`).

Only pairs known to run one after the other are folded: consecutive layers of an ``nn.Sequential``
(except a camera-aware stem, whose rays are added between its convolution and its norm), the
convolutions and norms of EfficientNet-Lite's blocks and of torchvision's residual blocks. Nothing
else changes. For inference only: the folded network cannot be trained on as the original.
"""

from __future__ import annotations

from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

__all__ = ["fuse_for_inference"]

# (convolution, norm) attribute pairs of the residual blocks the encoders use, in execution order:
# efficientnet-lite-pytorch's MBConvBlock, torchvision's BasicBlock and Bottleneck
_BLOCK_PAIRS = {
    "MBConvBlock": (("_expand_conv", "_bn0"), ("_depthwise_conv", "_bn1"), ("_project_conv", "_bn2")),
    "BasicBlock": (("conv1", "bn1"), ("conv2", "bn2")),
    "Bottleneck": (("conv1", "bn1"), ("conv2", "bn2"), ("conv3", "bn3")),
}


def _folded(conv: nn.Module, norm: nn.Module) -> nn.Module | None:
    """``conv`` with ``norm`` folded in, or ``None`` where the pair is not a convolution and a
    batch norm with running statistics."""
    if not isinstance(conv, nn.Conv2d) or not isinstance(norm, nn.BatchNorm2d):
        return None
    if norm.running_mean is None or norm.running_var is None:
        return None
    return _plain_padding(fuse_conv_bn_eval(conv, norm))


def _plain_padding(conv: nn.Conv2d) -> nn.Conv2d:
    """An ``efficientnet-lite-pytorch`` dynamic "same" convolution of stride 1, an odd kernel and
    no dilation as an ``nn.Conv2d`` that pads by half its kernel (the same output); any other
    convolution as it is."""
    if type(conv).__name__ != "Conv2dDynamicSamePadding":
        return conv
    kh, kw = conv.kernel_size
    if tuple(conv.stride) != (1, 1) or tuple(conv.dilation) != (1, 1) or kh % 2 == 0 or kw % 2 == 0:
        return conv
    if conv.padding not in ((0, 0), 0):
        return conv
    plain = nn.Conv2d(
        conv.in_channels,
        conv.out_channels,
        (kh, kw),
        padding=(kh // 2, kw // 2),
        groups=conv.groups,
        bias=conv.bias is not None,
    )
    plain.weight = conv.weight
    plain.bias = conv.bias
    return plain.to(conv.weight.device)


def fuse_for_inference(model: nn.Module) -> nn.Module:
    """Fold ``model``'s batch norms into the convolutions before them, in place; returns it.

    ``model`` must be in eval mode (a batch norm in training normalises by the batch, which no
    convolution can absorb). Outputs equal the original's to float rounding (about 1e-6 relative
    in float32; under bfloat16 autocast the folded weights round differently, about 1e-3).

    Raises:
        ValueError: ``model`` is in training mode.
    """
    if model.training:
        raise ValueError("fuse_for_inference needs a model in eval mode (model.eval())")
    skip: set[int] = set()
    for module in model.modules():  # a camera-aware stem adds the rays between conv and norm
        if getattr(module, "ray_conv", None) is not None and isinstance(
            getattr(module, "stem", None), nn.Sequential
        ):
            skip.add(id(module.stem))
    for module in list(model.modules()):
        if isinstance(module, nn.Sequential) and id(module) not in skip:
            for i in range(len(module) - 1):
                folded = _folded(module[i], module[i + 1])
                if folded is not None:
                    module[i], module[i + 1] = folded, nn.Identity()
        for conv_name, norm_name in _BLOCK_PAIRS.get(type(module).__name__, ()):
            conv, norm = getattr(module, conv_name, None), getattr(module, norm_name, None)
            if conv is None or norm is None:
                continue
            folded = _folded(conv, norm)
            if folded is not None:
                setattr(module, conv_name, folded)
                setattr(module, norm_name, nn.Identity())
    return model
