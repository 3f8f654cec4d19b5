import csv
import json
import math

import numpy as np
import pytest
import torch

from uprightnet.cli.main import main
from uprightnet.data.synthetic.config import SynthConfig
from uprightnet.data.synthetic.writer import write_dataset
from uprightnet.evaluation.metrics import auc, errors_deg, summarize
from uprightnet.geometry import up_from_pitch_roll
from uprightnet.inference import prepare_image
from uprightnet.models import ModelConfig
from uprightnet.training.config import DataConfig, OptimConfig, TrainConfig
from uprightnet.training.loop import Trainer


def up_deg(pitch, roll):
    p, r = (torch.tensor(math.radians(v), dtype=torch.float64) for v in (pitch, roll))
    return up_from_pitch_roll(p, r).numpy()


def test_metrics_known_values():
    assert auc(np.array([0.5, 2.0, 20.0]), 1.0) == pytest.approx(1 / 6)
    assert auc(np.zeros(3), 5.0) == 1.0 and auc(np.full(3, 7.0), 5.0) == 0.0
    pred = np.stack([up_deg(10, 179), up_deg(0, 0), up_deg(3, 4)])
    gt = np.stack([up_deg(7, -179), up_deg(0, 0), up_deg(3, 4)])
    e = errors_deg(pred, gt)
    np.testing.assert_allclose(e["pitch"], [3, 0, 0], atol=1e-9)
    np.testing.assert_allclose(e["roll"], [2, 0, 0], atol=1e-9)  # wrapped, not 358
    s = summarize(e)
    assert s["count"] == 3 and s["pitch_mean_deg"] == pytest.approx(1.0)
    assert s["angle_median_deg"] == pytest.approx(0.0, abs=1e-6)


def test_prepare_image_keeps_aspect_and_multiples_of_32():
    img = np.zeros((530, 730, 3), np.uint8)
    out = prepare_image(img)
    assert out.shape[0] % 32 == 0 and out.shape[1] % 32 == 0
    assert abs(out.shape[1] / out.shape[0] - 730 / 530) < 0.2
    assert prepare_image(np.zeros((480, 640, 3), np.uint8)).shape == (192, 256, 3)


@pytest.fixture(scope="module")
def tiny_set_and_checkpoint(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    write_dataset(root / "set", SynthConfig(width=64, height=48, spp=1), 4, seed=2)
    config = TrainConfig(
        model=ModelConfig(decoder_width=8),
        data=DataConfig(train=str(root / "set"), width=64, height=48, fov_crop=None, workers=0, val=None),
        optim=OptimConfig(batch_size=2, max_steps=1),
        out=str(root / "run"),
        precision="fp32",
        progress=False,
    )
    Trainer(config).fit()
    return root / "set", root / "run" / "last.pt"


def test_evaluate_writes_predictions_and_metrics(tiny_set_and_checkpoint, tmp_path, capsys):
    data, ckpt = tiny_set_and_checkpoint
    out = tmp_path / "ev"
    assert (
        main(
            [
                "evaluate",
                "--data",
                str(data),
                "--checkpoint",
                str(ckpt),
                "--out",
                str(out),
                "--no-progress",
                "--method",
                "network",
            ]
        )
        == 0
    )
    table = capsys.readouterr().out
    assert "pitch mean" in table and "angle median" in table
    with (out / "predictions.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["id"] for r in rows] == ["000000", "000001", "000002", "000003"]
    assert list(rows[0])[:6] == ["id", "pitch_deg", "roll_deg", "up_x", "up_y", "up_z"]
    assert {"sigma_pitch_deg", "sigma_roll_deg", "weak", "focal_px", "focal_source"} <= set(rows[0])
    for r in rows:  # the saved angles are those of the saved vector
        up = np.array([float(r["up_x"]), float(r["up_y"]), float(r["up_z"])])
        assert math.degrees(math.asin(up[2])) == pytest.approx(float(r["pitch_deg"]), abs=1e-4)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["all"]["count"] == 4 and {"auc@1", "auc@5", "auc@10", "roll_median_deg"} <= set(
        metrics["all"]
    )
    assert (out / "cdf.png").exists()
    # scoring again from the saved predictions gives the same numbers, with no model run
    (out / "metrics.json").unlink()
    assert main(["evaluate", "--data", str(data), "--out", str(out), "--score-only"]) == 0
    assert json.loads((out / "metrics.json").read_text())["all"] == metrics["all"]


def test_evaluate_no_turns_takes_every_photo_as_upright(tiny_set_and_checkpoint, tmp_path, monkeypatch):
    from uprightnet.inference import Estimator

    data, ckpt = tiny_set_and_checkpoint
    asked = []
    real = Estimator.turn_probabilities

    def spy(self, *args, **kwargs):
        asked.append(1)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Estimator, "turn_probabilities", spy)
    argv = ["evaluate", "--data", str(data), "--checkpoint", str(ckpt), "--no-progress"]
    argv += ["--method", "network"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert len(asked) >= 4  # by default each photo is checked for a quarter-turn (some twice)
    assert json.loads((tmp_path / "a" / "metrics.json").read_text())["detect_turns"] is True
    asked.clear()
    assert main([*argv, "--out", str(tmp_path / "b"), "--no-turns"]) == 0
    assert not asked
    assert json.loads((tmp_path / "b" / "metrics.json").read_text())["detect_turns"] is False


def test_evaluate_mirror_setting_is_used_and_recorded(tiny_set_and_checkpoint, tmp_path):
    data, ckpt = tiny_set_and_checkpoint
    argv = ["evaluate", "--data", str(data), "--checkpoint", str(ckpt), "--no-progress", "--no-turns"]
    argv += ["--method", "network"]
    ups = {}
    for mirror in (None, "never", "always"):
        out = tmp_path / str(mirror)
        assert main([*argv, "--out", str(out)] + (["--mirror", mirror] if mirror else [])) == 0
        assert json.loads((out / "metrics.json").read_text())["mirror"] == (mirror or "weak")
        with (out / "predictions.csv").open() as f:
            ups[mirror] = [(r["up_x"], r["up_y"], r["up_z"]) for r in csv.DictReader(f)]
    assert ups[None] == ups["always"] != ups["never"]  # weak: always for the network method
    with pytest.raises(SystemExit):
        main([*argv, "--out", str(tmp_path / "x"), "--mirror", "sometimes"])


def test_evaluate_goes_on_past_a_bad_image(tiny_set_and_checkpoint, tmp_path, capsys):
    import shutil

    data, ckpt = tiny_set_and_checkpoint
    copy = tmp_path / "set"
    shutil.copytree(data, copy)
    (copy / "images" / "000001.png").write_bytes(b"not an image")
    out = tmp_path / "ev"
    assert (
        main(["evaluate", "--data", str(copy), "--checkpoint", str(ckpt), "--out", str(out), "--no-progress"])
        == 1
    )
    assert "000001" in capsys.readouterr().err
    assert json.loads((out / "metrics.json").read_text())["all"]["count"] == 3


def test_evaluate_bad_inputs_are_one_line_errors(tmp_path, capsys):
    assert main(["evaluate", "--data", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "manifest" in capsys.readouterr().err
    assert (
        main(["evaluate", "--data", str(tmp_path), "--checkpoint", "nope.pt", "--out", str(tmp_path / "o")])
        == 2
    )
