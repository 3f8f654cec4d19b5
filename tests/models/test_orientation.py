"""The quarter-turn classifier alone (model.head=orientation): its model, its training, and the
four-turn combination the estimator asks it with."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from tests.helpers import tiny_train_config
from uprightnet.models import ModelConfig, build_model
from uprightnet.models.orientation import OrientationNet, OrientationPrediction, turn_probabilities
from uprightnet.training.config import LossConfig
from uprightnet.training.loop import Trainer, validation_score


def classifier_config(out, **optim):
    base = tiny_train_config(out, **optim)
    return replace(base, model=ModelConfig(head="orientation", norm="group"), loss=LossConfig(turns=1.0))


def test_the_classifier_is_built_from_its_head_and_sees_the_centre_square():
    torch.manual_seed(0)
    model = build_model(ModelConfig(head="orientation")).eval()
    assert isinstance(model, OrientationNet) and not model.takes_intrinsics
    image = torch.rand(2, 3, 64, 96)
    pred = model(image)
    assert isinstance(pred, OrientationPrediction) and pred.orientation.shape == (2, 4)
    torch.testing.assert_close(pred.orientation, model.turn_logits(image[..., 16:80]))
    with pytest.raises(TypeError, match="float"):
        model.turn_logits(torch.zeros(1, 3, 32, 32, dtype=torch.uint8))


def test_a_classifier_takes_neither_the_other_heads_nor_a_run_without_the_turn_loss(tmp_path):
    with pytest.raises(ValueError, match="orientation_head"):
        ModelConfig(head="orientation", orientation_head=True)
    with pytest.raises(ValueError, match=r"loss\.turns"):
        replace(classifier_config(tmp_path), loss=LossConfig(turns=0.0))


@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_four_turn_answer_turns_with_the_square(k):
    torch.manual_seed(1)
    model = build_model(ModelConfig(head="orientation")).eval()
    with torch.no_grad():
        model.orientation.weight.mul_(50)  # a confident, far from uniform, random classifier
        square = torch.rand(2, 3, 64, 64)
        probs = turn_probabilities(model, square)
        turned = turn_probabilities(model, torch.rot90(square, k, dims=(2, 3)))
    assert probs.shape == (2, 4)
    torch.testing.assert_close(probs.sum(1), torch.ones(2, dtype=probs.dtype))
    assert probs.max() > 0.5  # not the uniform answer a wrong combination would give
    # turned by t, then by k more: turned by t + k
    torch.testing.assert_close(turned, torch.roll(probs, k, dims=1), rtol=1e-4, atol=1e-6)


def test_one_look_is_the_classifiers_own_answer_and_two_looks_the_mean_of_opposite_turns():
    torch.manual_seed(2)
    model = build_model(ModelConfig(head="orientation")).eval()
    with torch.no_grad():
        model.orientation.weight.mul_(50)
        square = torch.rand(2, 3, 64, 64)
        one = turn_probabilities(model, square, looks=1)
        torch.testing.assert_close(one, torch.softmax(model.turn_logits(square).double(), 1))
        two = turn_probabilities(model, square, looks=2)
        upside = torch.log_softmax(model.turn_logits(torch.rot90(square, 2, dims=(2, 3))).double(), 1)
        mean = (torch.log(one) + torch.roll(upside, 2, dims=1)) / 2  # the upside-down look, turned back
        torch.testing.assert_close(two, torch.softmax(mean, 1))
    with pytest.raises(ValueError, match="looks"):
        turn_probabilities(model, square, looks=3)


def test_a_classifier_trains_on_turned_squares_and_keeps_its_best_by_accuracy(tmp_path):
    config = classifier_config(tmp_path / "o", lr=3e-3, epochs=2)
    config = replace(config, data=replace(config.data, val="synthetic", val_limit=8))
    trainer = Trainer(config)
    metrics = trainer.fit()
    assert "val_turn_acc" in metrics and "val_angle_mean_deg" not in metrics
    assert {"loss", "turn", "turn_acc"} <= set(metrics) and "angle_deg" not in metrics
    assert (tmp_path / "o" / "best.pt").exists()
    assert math.isclose(validation_score(metrics), 1 - metrics["val_turn_acc"])
    batch = next(iter(torch.utils.data.DataLoader(trainer.train_set, batch_size=8)))
    torch.manual_seed(0)
    turn = [trainer.train_step(batch)["turn"] for _ in range(30)]
    assert sum(turn[-5:]) / 5 < 0.7 * sum(turn[:5]) / 5  # ln 4 = 1.39 at chance


def test_the_estimator_asks_the_classifier_about_the_photos_centre_square(tmp_path, monkeypatch):
    from uprightnet.checkpoints import save_checkpoint
    from uprightnet.config import to_dict
    from uprightnet.inference import Estimator, EstimatorConfig

    torch.manual_seed(2)
    config = ModelConfig(head="orientation")
    model = build_model(config)
    with torch.no_grad():
        model.orientation.weight.mul_(50)
    path = tmp_path / "orientation.pt"
    save_checkpoint(path, {"model": model.state_dict(), "model_config": to_dict(config)})
    estimator = Estimator(EstimatorConfig(orientation_model=str(path), orientation_side=64, precision="fp32"))
    rng = np.random.default_rng(0)
    photo = rng.integers(0, 255, (64, 96, 3), dtype=np.uint8)
    times: dict[str, float] = {}
    probs = estimator.turn_probabilities(photo, times)
    assert probs.shape == (4,) and "orientation" in times
    for k in (1, 2, 3):
        turned = estimator.turn_probabilities(np.ascontiguousarray(np.rot90(photo, k)))
        np.testing.assert_allclose(turned, np.roll(probs, k), rtol=1e-4, atol=1e-6)
    # the centre square's answer, given, is taken as it is: the same as asking all three squares
    centre = estimator.turn_probabilities(photo, views=1)
    assert not np.allclose(centre, probs, atol=1e-3)  # the side squares change the answer
    reused = estimator.turn_probabilities(photo, views=3, centre=centre)
    np.testing.assert_allclose(reused, estimator.turn_probabilities(photo, views=3), rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="quarter-turn classifier"):
        _ = Estimator(EstimatorConfig(model=str(path))).model


@pytest.mark.parametrize("hw", [(7, 7), (6, 6), (5, 9), (1, 3)])
def test_grid_pool_is_adaptive_average_pooling_at_any_size(hw):
    """A 224-pixel square gives a 7 x 7 map: its cells overlap, as adaptive pooling's do."""
    from uprightnet.models.uprightnet import grid_pool

    x = torch.randn(3, 8, *hw, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(grid_pool(x), torch.nn.functional.adaptive_avg_pool2d(x, 2).flatten(1))
