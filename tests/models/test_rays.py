import numpy as np
import pytest
import torch

from tests.helpers import tiny_train_config
from uprightnet.geometry import pixel_rays
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.lines.focal import intrinsics
from uprightnet.models import ModelConfig, UprightNet
from uprightnet.training.loop import Trainer


def test_pixel_rays():
    K = torch.tensor([[100.0, 0, 3.5], [0, 100.0, 1.5], [0, 0, 1]], dtype=torch.float64)
    rays = pixel_rays(K[None], 8, 4)
    assert rays.shape == (1, 3, 4, 8)
    torch.testing.assert_close(rays.norm(dim=1), torch.ones(1, 4, 8, dtype=torch.float64))
    # the ray of pixel (x, y) is K^-1 (x, y, 1) normalised; the principal point looks straight ahead
    x, y = 6, 0
    expected = torch.tensor([(x - 3.5) / 100, (y - 1.5) / 100, 1.0], dtype=torch.float64)
    torch.testing.assert_close(rays[0, :, y, x], expected / expected.norm())


@pytest.mark.parametrize("encoder", ["resnet18", "efficientnet-lite0"])
def test_ray_input_starts_as_the_image_only_network_and_needs_K(encoder):
    norm = "group" if encoder == "resnet18" else "batch"
    plain = UprightNet(ModelConfig(encoder=encoder, decoder_width=4, norm=norm)).eval()
    aware = UprightNet(ModelConfig(encoder=encoder, decoder_width=4, norm=norm, ray_input=True)).eval()
    missing = aware.load_state_dict(plain.state_dict(), strict=False).missing_keys
    assert missing == ["encoder.ray_conv.weight"]
    image = torch.rand(2, 3, 64, 96)
    K = torch.from_numpy(intrinsics(80.0, 96, 64)).float().expand(2, 3, 3)
    with torch.no_grad():
        torch.testing.assert_close(aware(image, K=K).up, plain(image).up)
        with torch.no_grad():
            aware.encoder.ray_conv.weight.normal_()
        assert not torch.allclose(aware(image, K=K).up, plain(image).up)
        assert not torch.allclose(
            aware(image, K=K).up, aware(image, K=K * torch.tensor([2.0, 2.0, 1.0])[:, None]).up
        )
    with pytest.raises(ValueError, match="give it K"):
        aware(image)
    with pytest.raises(ValueError, match="does not take K"):
        plain(image, K=K)


def test_a_camera_aware_network_trains_and_estimates(tmp_path):
    model = ModelConfig(decoder_width=8, norm="group", ray_input=True)
    config = tiny_train_config(tmp_path / "rays", model, max_steps=2)
    Trainer(config).fit()
    image = (np.random.default_rng(0).random((120, 160, 3)) * 255).astype(np.uint8)
    for method in ("network", "hybrid"):
        estimator = Estimator(EstimatorConfig(method=method, model=str(tmp_path / "rays" / "last.pt")))
        for kwargs in ({}, {"fov_deg": 50.0}):
            assert np.isfinite(estimator.estimate(image, **kwargs).up).all()
