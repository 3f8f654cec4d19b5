import os
import socket
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.multiprocessing as mp

from tests.helpers import tiny_train_config
from uprightnet.cli.train import load_train_config
from uprightnet.config import ConfigError, apply_overrides, from_dict, to_dict
from uprightnet.models import ModelConfig
from uprightnet.training.config import DataConfig, TrainConfig
from uprightnet.training.loop import EpochBatches, Trainer
from uprightnet.training.turns import turned_squares

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("preset", sorted(p.name for p in (ROOT / "configs").glob("*.yaml")))
def test_every_preset_loads(preset):
    config = load_train_config(str(ROOT / "configs" / preset), [])
    assert isinstance(config, TrainConfig)
    assert from_dict(TrainConfig, to_dict(config)) == config  # the saved form round-trips


def test_paper_preset_has_the_papers_settings():
    c = load_train_config(str(ROOT / "configs" / "paper.yaml"), [])
    assert (c.model.encoder, c.model.decoder_width, c.model.pretrained) == ("resnet50", 64, True)
    assert (c.optim.lr, c.optim.batch_size, c.optim.lr_half_every) == (4e-4, 8, 5)
    assert (c.data.width, c.data.height, c.data.fov_crop) == (384, 288, (35.0, 45.0))


def test_config_rejects_unknown_keys_and_bad_types():
    with pytest.raises(ConfigError, match="unknown key"):
        from_dict(TrainConfig, {"optim": {"learning_rate": 1.0}})
    with pytest.raises(ConfigError, match="must be"):
        from_dict(TrainConfig, {"optim": {"batch_size": "eight"}})
    with pytest.raises(ConfigError):
        from_dict(TrainConfig, {"model": {"encoder": "vgg16"}})
    data = apply_overrides(
        {"optim": {"lr": 1.0}}, ["optim.lr=2e-4", "model.encoder=resnet34", "data.fov_crop=null"]
    )
    c = from_dict(TrainConfig, data)
    assert c.optim.lr == 2e-4 and c.model.encoder == "resnet34" and c.data.fov_crop is None
    with pytest.raises(ConfigError):
        apply_overrides({}, ["no_equals_sign"])


def test_epoch_batches_split_global_batches_between_processes():
    one = list(EpochBatches(20, 4, 0, 1, seed=3, epoch=1))
    halves = [list(EpochBatches(20, 4, r, 2, seed=3, epoch=1)) for r in range(2)]
    assert len(one) == 5
    for b, batch in enumerate(one):
        assert halves[0][b] + halves[1][b] == batch
    assert list(EpochBatches(20, 4, 0, 1, seed=3, epoch=1, start=2)) == one[2:]
    assert one != list(EpochBatches(20, 4, 0, 1, seed=3, epoch=2))
    with pytest.raises(ValueError):
        EpochBatches(20, 3, 0, 2, seed=0, epoch=0)


def tiny_config(out, **optim) -> TrainConfig:
    return tiny_train_config(out, **optim)


def test_two_step_smoke_and_loss_goes_down(tmp_path):
    trainer = Trainer(tiny_config(tmp_path / "run", lr=1e-3, max_steps=2))
    metrics = trainer.fit()
    assert trainer.step == 2 and (tmp_path / "run" / "last.pt").exists()
    assert (tmp_path / "run" / "train.csv").read_text().count("\n") >= 2
    assert {"loss", "pose", "frame", "grad"} <= set(metrics)
    # a few more steps on the same 8 images: the loss comes down
    batch = next(iter(torch.utils.data.DataLoader(trainer.train_set, batch_size=4)))
    losses = [trainer.train_step(batch)["loss"] for _ in range(16)]
    assert sum(losses[-2:]) / 2 < 0.9 * sum(losses[:2]) / 2


def params(trainer: Trainer) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in trainer.model.state_dict().items()}


def test_resume_after_interruption_continues_identically(tmp_path):
    straight = Trainer(tiny_config(tmp_path / "a", max_steps=4))
    straight.fit()
    interrupted = Trainer(tiny_config(tmp_path / "b", max_steps=3))  # stops mid-epoch 1
    interrupted.fit()
    resumed = Trainer(tiny_config(tmp_path / "b", max_steps=4))  # a new process would do the same
    resumed.fit()
    assert resumed.step == 4 and resumed.epoch == straight.epoch
    for key, value in params(straight).items():
        torch.testing.assert_close(params(resumed)[key], value, rtol=0, atol=0, msg=key)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ddp_worker(rank: int, world: int, port: int, out: str, result: str) -> None:
    import torch.distributed as dist

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    dist.init_process_group("gloo", rank=rank, world_size=world)
    trainer = Trainer(tiny_config(out, max_steps=2, lr=1e-2, optimizer="sgd"), rank=rank, world=world)
    trainer.fit()
    if rank == 0:
        torch.save(params(trainer), result)
    dist.destroy_process_group()


def test_ddp_two_gloo_processes_equal_one_process(tmp_path):
    torch.set_num_threads(1)
    # SGD: Adam's first steps are +-lr wherever a gradient is tiny, whatever its rounding, which
    # would make the comparison meaningless for parameters with near-zero gradients
    single = Trainer(tiny_config(tmp_path / "single", max_steps=2, lr=1e-2, optimizer="sgd"))
    single.fit()
    result = tmp_path / "ddp.pt"
    mp.spawn(_ddp_worker, args=(2, _free_port(), str(tmp_path / "ddp"), str(result)), nprocs=2, join=True)
    ddp = torch.load(result, weights_only=True)
    for key, value in params(single).items():
        torch.testing.assert_close(ddp[key], value, rtol=1e-4, atol=1e-5, msg=key)
    assert any((ddp[k] - v).abs().max() > 0 for k, v in params(Trainer(tiny_config(tmp_path / "x"))).items())


def test_resume_refuses_another_model(tmp_path):
    Trainer(tiny_config(tmp_path / "r", max_steps=1)).fit()
    other = tiny_config(tmp_path / "r", max_steps=2)
    other = replace(other, model=replace(other.model, decoder_width=4))
    with pytest.raises(ValueError, match="another run folder"):
        Trainer(other).fit()


def test_turned_squares_turn_square_crops_like_numpy():
    images = torch.rand(3, 3, 6, 10)
    squares, turns = turned_squares(images, torch.tensor([0, 1, 3]))
    assert squares.shape == (3, 3, 6, 6) and turns.tolist() == [0, 1, 3]
    for i, k in enumerate([0, 1, 3]):
        centre = images[i, :, :, 2:8].numpy()
        expected = np.rot90(centre, k, axes=(1, 2))
        np.testing.assert_array_equal(squares[i].numpy(), expected)
    squares, turns = turned_squares(torch.rand(64, 3, 4, 5), generator=torch.Generator().manual_seed(0))
    assert squares.shape == (64, 3, 4, 4) and set(turns.tolist()) == {0, 1, 2, 3}


def turns_config(out, **optim) -> TrainConfig:
    base = tiny_config(out, **optim)
    return replace(
        base,
        model=replace(base.model, orientation_head=True),
        loss=replace(base.loss, turns=1.0),
    )


def test_turn_loss_trains_the_orientation_head(tmp_path):
    trainer = Trainer(turns_config(tmp_path / "t", lr=3e-3, max_steps=1))
    metrics = trainer.fit()
    assert {"turn", "turn_acc"} <= set(metrics)
    batch = next(iter(torch.utils.data.DataLoader(trainer.train_set, batch_size=8)))
    torch.manual_seed(0)
    turn = [trainer.train_step(batch)["turn"] for _ in range(30)]
    assert sum(turn[-5:]) / 5 < 0.7 * sum(turn[:5]) / 5  # ln 4 = 1.39 at chance
    pred = trainer.model.eval()(batch["image"])
    assert pred.orientation is not None and pred.orientation.shape == (8, 4)


def test_turn_loss_needs_a_head_and_a_model_without_one_has_none(tmp_path):
    with pytest.raises(ValueError, match="orientation_head"):
        replace(tiny_config(tmp_path), loss=replace(tiny_config(tmp_path).loss, turns=0.5))
    model = Trainer(tiny_config(tmp_path / "n")).model.eval()
    assert model(torch.rand(1, 3, 32, 64)).orientation is None
    with pytest.raises(ValueError, match="orientation head"):
        model.turn_logits(torch.rand(1, 3, 32, 32))


def test_init_starts_from_a_checkpoint_and_adds_a_new_head(tmp_path):
    source = Trainer(tiny_config(tmp_path / "src", max_steps=1))
    source.fit()
    config = replace(turns_config(tmp_path / "dst", max_steps=1), init=str(tmp_path / "src" / "last.pt"))
    started = Trainer(config)
    started.init_from(config.init)
    for key, value in params(source).items():
        torch.testing.assert_close(params(started)[key], value, rtol=0, atol=0, msg=key)
    assert "orientation.weight" in params(started)
    Trainer(config).fit()  # and a run with init gets going
    wrong = replace(config, model=replace(config.model, decoder_width=4), out=str(tmp_path / "w"))
    with pytest.raises(ValueError, match="do not fit"):
        Trainer(wrong).fit()


def test_augmented_squares_are_mirrored_or_not_then_turned_and_stay_images():
    torch.manual_seed(0)
    images = torch.rand(32, 3, 6, 8)
    squares, turns = turned_squares(images, generator=torch.Generator().manual_seed(1), augment=True)
    assert squares.shape == (32, 3, 6, 6) and squares.min() >= 0 and squares.max() <= 1

    def likeness(a, b):
        return float(torch.corrcoef(torch.stack((a.flatten(), b.flatten())))[0, 1])

    mirrored = 0
    for i in range(32):
        upright = torch.rot90(squares[i], -int(turns[i]), dims=(1, 2))
        crops = [images[i, :, :, x : x + 6] for x in range(3)]  # the crop is one of these
        plain = max(likeness(upright, c) for c in crops)
        flipped = max(likeness(upright, c.flip(2)) for c in crops)
        assert max(plain, flipped) > 0.8 > min(plain, flipped)  # jittered, clipped, still the crop
        mirrored += flipped > plain
    assert 4 < mirrored < 28  # about half


def test_every_ablation_variant_is_a_valid_config_of_its_own():
    from benchmarks.ablations import VARIANTS
    from uprightnet.config import load_yaml

    base = load_yaml("configs/compare.yaml")
    seen = set()
    for name, overrides in VARIANTS.items():
        config = from_dict(TrainConfig, apply_overrides(base, overrides), where=name)
        key = repr(to_dict(config))
        assert key not in seen, f"{name} repeats another variant"
        seen.add(key)
    assert repr(to_dict(from_dict(TrainConfig, base))) in seen  # "uprightnet" is the base itself


def test_init_adds_a_spatial_head_that_starts_at_zero(tmp_path):
    head = ModelConfig(decoder_width=8, norm="group", head="regression")
    source = Trainer(tiny_train_config(tmp_path / "src", head, max_steps=1))
    source.fit()
    spatial = replace(head, spatial_head=4)
    config = replace(
        tiny_train_config(tmp_path / "dst", spatial, max_steps=1), init=str(tmp_path / "src" / "last.pt")
    )
    started = Trainer(config)
    started.init_from(config.init)
    assert float(started.model.spatial["angles"].weight.detach().abs().sum()) == 0.0
    image = torch.rand(2, 3, 32, 64)
    with torch.no_grad():
        torch.testing.assert_close(started.model.eval()(image).up, source.model.eval()(image).up)


def test_mixed_squares_are_two_upright_scenes_side_by_side_then_turned():
    # each image one grey level, brighter towards its top (a gravity cue of its own)
    levels = torch.tensor([0.1, 0.4, 0.7])
    ramp = torch.linspace(0.2, 0.0, 10).view(1, 10, 1)
    images = (levels.view(3, 1, 1, 1) + ramp).expand(3, 3, 10, 10).clone()
    squares, turns = turned_squares(images, generator=torch.Generator().manual_seed(2), mix=1.0)
    for i in range(3):
        upright = torch.rot90(squares[i], -int(turns[i]), dims=(1, 2))
        torch.testing.assert_close(upright[:, :, -1], images[i, :, :, -1])  # its own right side
        left = upright[:, :, 0]
        other = [j for j in range(3) if torch.allclose(left, images[j, :, :, 0])]
        assert other and other[0] != i  # another scene on the left, standing as upright
        cut = int((upright[0, 0] == images[other[0], 0, 0, 0]).sum())
        assert 3 <= cut <= 7
    kept, _ = turned_squares(images, torch.zeros(3, dtype=torch.long), mix=0.0)
    torch.testing.assert_close(kept, images)
    with pytest.raises(ValueError, match="turn_mix"):
        DataConfig(turn_mix=1.5)
