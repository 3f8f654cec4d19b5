"""Batch norms folded into convolutions for inference: the same outputs, no norm left to run."""

import dataclasses

import pytest
import torch
from torch import nn

pytest.importorskip("efficientnet_lite_pytorch")

from uprightnet.lines.focal import intrinsics
from uprightnet.models import ModelConfig, build_model
from uprightnet.models.fusion import fuse_for_inference


def _randomised(model: nn.Module, seed: int = 0) -> nn.Module:
    """Every batch norm given statistics and affine parameters far from the identity's."""
    gen = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, nn.BatchNorm2d):
            n = m.num_features
            m.running_mean.copy_(torch.randn(n, generator=gen) * 0.5)
            m.running_var.copy_(torch.rand(n, generator=gen) * 2 + 0.2)
            with torch.no_grad():
                m.weight.copy_(torch.rand(n, generator=gen) + 0.5)
                m.bias.copy_(torch.randn(n, generator=gen) * 0.3)
    return model.eval()


def _outputs(prediction: object) -> dict[str, torch.Tensor]:
    return {
        f.name: getattr(prediction, f.name)
        for f in dataclasses.fields(prediction)  # type: ignore[arg-type]
        if isinstance(getattr(prediction, f.name), torch.Tensor)
    }


def _count(model: nn.Module, kind: type | str) -> int:
    return sum(
        isinstance(m, kind) if isinstance(kind, type) else type(m).__name__ == kind for m in model.modules()
    )


@pytest.mark.parametrize(
    "config",
    [
        ModelConfig(encoder="efficientnet-lite0", decoder_width=4),
        ModelConfig(encoder="efficientnet-lite0", head="regression"),
        ModelConfig(encoder="efficientnet-lite0", head="orientation"),
        ModelConfig(encoder="resnet18", decoder_width=4),
    ],
    ids=["uprightnet-lite0", "regression-lite0", "orientation-lite0", "uprightnet-r18"],
)
def test_folding_keeps_the_outputs_and_leaves_no_norm(config):
    model = _randomised(build_model(config))
    x = torch.rand(2, 3, 64, 96)
    with torch.no_grad():
        before = _outputs(model(x))
        assert _count(model, nn.BatchNorm2d) > 10
        fused = fuse_for_inference(model)
        after = _outputs(fused(x))
    assert fused is model
    assert _count(model, nn.BatchNorm2d) == 0
    # stride-1 "same" convolutions pad by their own zero padding now (stride 2 still pads apart)
    same = [m for m in model.modules() if type(m).__name__ == "Conv2dDynamicSamePadding"]
    assert all(tuple(m.stride) != (1, 1) or m.kernel_size == (1, 1) for m in same)
    assert before.keys() == after.keys() and before
    for k in before:
        torch.testing.assert_close(after[k], before[k], rtol=1e-4, atol=1e-5)


def test_a_camera_aware_stem_keeps_its_norm_after_the_rays():
    model = _randomised(
        build_model(ModelConfig(encoder="efficientnet-lite0", decoder_width=4, ray_input=True))
    )
    with torch.no_grad():
        model.encoder.ray_conv.weight.normal_()
    x = torch.rand(1, 3, 64, 96)
    K = torch.from_numpy(intrinsics(80.0, 96, 64)).float()[None]
    with torch.no_grad():
        before = model(x, K=K).up
        fuse_for_inference(model)
        after = model(x, K=K).up
    assert _count(model, nn.BatchNorm2d) == 1 and isinstance(model.encoder.stem[1], nn.BatchNorm2d)
    torch.testing.assert_close(after, before, rtol=1e-4, atol=1e-5)


def test_a_model_in_training_is_refused():
    model = build_model(ModelConfig(encoder="efficientnet-lite0", head="orientation"))
    with pytest.raises(ValueError, match="eval mode"):
        fuse_for_inference(model.train())


def test_the_estimator_folds_its_quarter_turn_classifier_and_leaves_the_up_network_as_trained():
    from uprightnet.inference import Estimator

    estimator = Estimator()
    assert _count(estimator.orientation_model, nn.BatchNorm2d) == 0
    assert _count(estimator.model, nn.BatchNorm2d) > 10  # its figures were measured unfolded
