import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from tests.helpers import tiny_train_config
from uprightnet.geometry import horizon_parameters, pitch_roll_from_up
from uprightnet.inference import Estimator, EstimatorConfig, input_intrinsics, prepare_image
from uprightnet.lines.focal import intrinsics
from uprightnet.models import ModelConfig, build_model
from uprightnet.models.baselines import BINS, RANGES, BaselineNet, baseline_losses, bin_centres, bin_index
from uprightnet.training.loop import Trainer

HEADS = ["regression", "deephorizon", "holdgeoffroy"]


def test_bins_cover_their_ranges():
    for name, (lo, hi) in RANGES.items():
        centres = bin_centres(name)
        assert len(centres) == BINS and lo < float(centres[0]) < float(centres[-1]) < hi
        values = torch.linspace(lo, hi, 57)[1:-1]
        idx = bin_index(name, values)
        assert (torch.abs(centres[idx] - values) <= (hi - lo) / BINS / 2 + 1e-6).all()
        assert bin_index(name, torch.tensor([lo - 5.0, hi + 5.0])).tolist() == [0, BINS - 1]


@pytest.mark.parametrize("head", HEADS)
def test_baseline_forward_and_its_horizon(head):
    torch.manual_seed(0)
    model = build_model(ModelConfig(head=head, norm="group")).eval()
    assert isinstance(model, BaselineNet)
    K = torch.from_numpy(intrinsics(200.0, 128, 96)).float().expand(2, 3, 3)
    with torch.no_grad():
        pred = model(torch.rand(2, 3, 96, 128), K=K)
        free = model(torch.rand(2, 3, 96, 128))
    for p in (pred, free):
        assert p.up.shape == (2, 3) and torch.allclose(p.up.norm(dim=1), torch.ones(2), atol=1e-5)
        if head != "regression":
            assert (p.up[:, 1] < 0).all()  # the sky above the horizon
    if head != "regression":  # the up vector has the predicted horizon, through the given K
        slope, offset = horizon_parameters(K.double(), pred.up.double(), 128, 96)
        for name, value in (("slope", slope), ("offset", offset)):
            expected = torch.softmax(pred.outputs[name], 1) @ bin_centres(name)
            torch.testing.assert_close(value.float(), expected, atol=1e-4, rtol=0)
    with pytest.raises(ValueError, match="baseline"):
        from uprightnet.models import UprightNet

        UprightNet(ModelConfig(head=head))


def tiny(out, head):
    return tiny_train_config(out, ModelConfig(decoder_width=8, norm="group", head=head), lr=2e-3, max_steps=1)


@pytest.mark.parametrize("head", HEADS)
def test_baselines_train_with_the_same_machinery(tmp_path, head):
    trainer = Trainer(tiny(tmp_path / head, head))
    metrics = trainer.fit()
    assert math.isfinite(metrics["loss"]) and "angle_deg" in metrics
    batch = next(iter(torch.utils.data.DataLoader(trainer.train_set, batch_size=8)))
    losses = [trainer.train_step(batch)["loss"] for _ in range(20)]
    assert sum(losses[-3:]) / 3 < 0.8 * sum(losses[:3]) / 3
    # and the checkpoint estimates photos through the one inference path, with or without K
    image = (np.random.default_rng(0).random((120, 160, 3)) * 255).astype(np.uint8)
    for method in ("network", "hybrid"):
        estimator = Estimator(EstimatorConfig(method=method, model=str(tmp_path / head / "last.pt")))
        for kwargs in ({}, {"fov_deg": 70.0}):
            est = estimator.estimate(image, **kwargs)
            assert np.isfinite(est.up).all() and est.maps is None


@pytest.mark.parametrize(("w", "h", "aspect"), [(400, 300, None), (300, 400, 4 / 3), (640, 360, 4 / 3)])
def test_input_intrinsics_follow_prepare_image(w, h, aspect):
    """A 3D point drawn as a dot in the photo is where input_intrinsics projects it in the network's
    input (the whole photo, or its centred window of at most ``aspect``)."""
    K = intrinsics(330.0, w, h)
    X = np.array([0.15, -0.1, 2.0])
    p = K @ X
    x, y = p[:2] / p[2]
    photo = np.zeros((h, w, 3), np.uint8)
    photo[round(y) - 3 : round(y) + 4, round(x) - 3 : round(x) + 4] = 255
    small = prepare_image(photo, 256 * 192, aspect=aspect)
    if aspect is not None:  # the centred window of that aspect, as near as sides of 32 allow
        assert small.shape[:2] == (192, 256)
    Ks = input_intrinsics(np.eye(3) @ K, w, h, 256 * 192, aspect=aspect)
    q = Ks @ X
    mass = small[..., 0].astype(float)
    ys, xs = np.mgrid[: small.shape[0], : small.shape[1]]
    found = (xs * mass).sum() / mass.sum(), (ys * mass).sum() / mass.sum()
    assert abs(found[0] - (q[0] / q[2] + (round(x) - x) * Ks[0, 0] / K[0, 0])) < 0.3
    assert abs(found[1] - (q[1] / q[2] + (round(y) - y) * Ks[1, 1] / K[1, 1])) < 0.3


def test_prepare_image_resamples_only_the_window():
    """A photo far wider than 4:3 gives its centred 4:3 window at 256 x 192, without resampling
    the whole photo at that scale first (here that would be 3.7 G pixels), the same pixels as
    resizing the whole photo and cutting the window, within one grey level."""
    from PIL import Image

    from uprightnet.inference.images import _input_geometry

    strip = np.random.default_rng(1).integers(0, 255, (10, 1_000_000, 3), dtype=np.uint8)
    assert prepare_image(strip, 256 * 192, aspect=4 / 3).shape == (192, 256, 3)
    photo = np.random.default_rng(2).integers(0, 255, (360, 640, 3), dtype=np.uint8)
    nw, nh, x0, y0, cw, ch = _input_geometry(360, 640, 256 * 192, 32, 4 / 3)
    whole = np.asarray(Image.fromarray(photo).resize((nw, nh), Image.Resampling.BILINEAR))
    window = whole[y0 : y0 + ch, x0 : x0 + cw].astype(int)
    assert np.abs(prepare_image(photo, 256 * 192, aspect=4 / 3).astype(int) - window).max() <= 1


def test_orientation_head_is_for_uprightnet_only():
    with pytest.raises(ValueError, match="orientation_head"):
        replace(ModelConfig(head="regression"), orientation_head=True)


@pytest.mark.parametrize("representation", ["n", "tb", "ntb"])
def test_a_representation_gives_the_unused_columns_no_weight(representation):
    from uprightnet.models import UprightNet

    model = UprightNet(ModelConfig(decoder_width=4, norm="group", representation=representation)).eval()
    with torch.no_grad():
        pred = model(torch.rand(1, 3, 64, 64))
    for c, name in enumerate("ntb"):
        assert bool((pred.weights[:, c] == 0).all()) == (name not in representation)
    with pytest.raises(ValueError, match="subset"):
        ModelConfig(representation="nn")


def _with_deepest(model, deepest):
    """``model`` whose encoder returns ``deepest`` as its last map, whatever the image."""
    model.encoder.forward = lambda x, *a, **k: [deepest]  # type: ignore[method-assign]
    return model


def test_the_spatial_head_starts_as_the_pooled_one_and_sees_where_things_are():
    torch.manual_seed(0)
    model = build_model(ModelConfig(head="regression", norm="group", spatial_head=4)).eval()
    image = torch.rand(2, 3, 96, 128)
    with torch.no_grad():
        deepest = model.features(image)
        pooled = model.heads["angles"](deepest.mean((2, 3)))
        out = model(image).outputs["angles"]
    torch.testing.assert_close(out, pooled)  # zero at the start: the pooled head alone
    # the same features in another place: the pooled head cannot tell, the spatial one can
    top, bottom = torch.zeros(1, 512, 6, 8), torch.zeros(1, 512, 6, 8)
    top[..., 0, 3], bottom[..., 5, 3] = 1.0, 1.0
    torch.nn.init.normal_(model.spatial["angles"].weight)
    with torch.no_grad():
        a = _with_deepest(model, top)(image[:1]).outputs["angles"]
        b = _with_deepest(model, bottom)(image[:1]).outputs["angles"]
        torch.testing.assert_close(
            model.heads["angles"](top.mean((2, 3))), model.heads["angles"](bottom.mean((2, 3)))
        )
    assert float((a - b).abs().max()) > 1e-3


@pytest.mark.parametrize("size", [(96, 128), (128, 96), (64, 160)])
def test_the_spatial_head_takes_any_input_size(size):
    torch.manual_seed(0)
    model = build_model(ModelConfig(head="regression", norm="group", spatial_head=4)).eval()
    torch.nn.init.normal_(model.spatial["angles"].weight, std=0.01)
    with torch.no_grad():
        up = model(torch.rand(2, 3, *size)).up
    assert up.shape == (2, 3) and torch.isfinite(up).all()


def test_the_spatial_head_is_for_the_baseline_heads():
    for head in ("uprightnet", "orientation"):
        with pytest.raises(ValueError, match="spatial_head"):
            ModelConfig(head=head, spatial_head=8)
    with pytest.raises(ValueError, match="spatial_head"):
        ModelConfig(head="regression", spatial_head=-1)
    assert ModelConfig(head="deephorizon", spatial_head=8).spatial_head == 8


def test_the_uncertainty_head_says_how_sure_and_leaves_the_angles_to_l1():
    torch.manual_seed(0)
    config = ModelConfig(head="regression", norm="group", spatial_head=4, uncertainty=True)
    model = build_model(config).eval()
    image = torch.rand(3, 3, 96, 128)
    with torch.no_grad():
        pred = model(image)
    # a new head: the same scale for every photo, sqrt(2) b with b = 2 deg
    assert pred.sigma is not None and pred.sigma.shape == (3, 2)
    torch.testing.assert_close(pred.sigma, torch.full((3, 2), math.sqrt(2) * math.radians(2.0)))
    up = torch.nn.functional.normalize(torch.randn(3, 3), dim=-1)
    K = torch.eye(3).expand(3, 3, 3)
    model.train()
    pred = model(image)
    losses = baseline_losses(pred, up, K, (128, 96))
    assert set(losses) == {"loss", "l1", "nll"}
    # the likelihood's gradient reaches the scale, never the angles: theirs is L1's alone
    grad_total = torch.autograd.grad(losses["loss"], pred.outputs["angles"], retain_graph=True)[0]
    grad_l1 = torch.autograd.grad(losses["l1"], pred.outputs["angles"], retain_graph=True)[0]
    torch.testing.assert_close(grad_total, grad_l1)
    grad_scale = torch.autograd.grad(losses["nll"], pred.outputs["log_scale"])[0]
    assert float(grad_scale.abs().max()) > 0
    # the Laplace likelihood is least where each b is the mean absolute error of its angle
    model.eval()
    with torch.no_grad():
        angles = model(image).outputs["angles"]
    err = (angles - torch.stack(pitch_roll_from_up(up), 1)).abs().mean(0)

    def nll_at(factor: float) -> float:
        with torch.no_grad():
            model.heads["log_scale"].bias.copy_((err * factor).log())
            return float(baseline_losses(model(image), up, K, (128, 96))["nll"])

    assert nll_at(1.0) < min(nll_at(0.6), nll_at(1.6))


def test_the_uncertainty_head_is_for_the_regression():
    with pytest.raises(ValueError, match="uncertainty"):
        ModelConfig(head="deephorizon", uncertainty=True)
    plain = build_model(ModelConfig(head="regression", norm="group")).eval()
    assert plain(torch.rand(1, 3, 64, 64)).sigma is None
