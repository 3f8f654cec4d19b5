"""The reliability issue's defects, each reproduced: bad input gets one line, nothing done is lost."""

import csv
import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from tests.training.test_train import tiny_config
from uprightnet.cli.main import main
from uprightnet.data.manifest import ManifestError, read_manifest
from uprightnet.examples import example_path, example_truth
from uprightnet.geometry import pitch_roll_from_up, solve_up
from uprightnet.training.loop import Trainer


def one_line_error(capsys, verb: str) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"uprightnet {verb}: error:"), err
    assert "Traceback" not in err
    return err


@pytest.fixture
def photo_set(tmp_path):
    """A manifest set of three copies of the example photo (with its true K and up)."""
    root = tmp_path / "set"
    (root / "images").mkdir(parents=True)
    truth = example_truth()
    entries = []
    for i in range(3):
        shutil.copy(example_path(), root / "images" / f"{i}.jpg")
        entries.append(
            {
                "id": f"im{i}",
                "image": f"images/{i}.jpg",
                "width": 640,
                "height": 480,
                "K": truth["K"],
                "up": truth["up"],
                "pitch_deg": truth["pitch_deg"],
                "roll_deg": truth["roll_deg"],
            }
        )
    (root / "manifest.json").write_text(json.dumps({"name": "t", "entries": entries}))
    return root


def set_entries(root: Path, change) -> None:
    data = json.loads((root / "manifest.json").read_text())
    change(data["entries"])
    (root / "manifest.json").write_text(json.dumps(data))


# 1, 4: a bad image does not lose the other predictions; they are written as they go and resumed
def test_evaluate_keeps_going_and_resumes(photo_set, tmp_path, capsys):
    (photo_set / "images" / "1.jpg").write_bytes(b"II*\x00garbage tiff header")
    out = tmp_path / "ev"
    assert (
        main(["evaluate", "--data", str(photo_set), "--method", "lines", "--out", str(out), "--no-progress"])
        == 1
    )
    err = capsys.readouterr().err
    assert err.count("im1") == 1  # reported once
    rows = list(csv.DictReader((out / "predictions.csv").open()))
    assert [r["id"] for r in rows] == ["im0", "im2"]
    # an interrupted run: the partial file is picked up and only the missing images run
    (out / "predictions.csv").rename(out / "predictions.csv.partial")
    shutil.copy(example_path(), photo_set / "images" / "1.jpg")
    assert (
        main(["evaluate", "--data", str(photo_set), "--method", "lines", "--out", str(out), "--no-progress"])
        == 0
    )
    rows = list(csv.DictReader((out / "predictions.csv").open()))
    assert sorted(r["id"] for r in rows) == ["im0", "im1", "im2"]
    assert not (out / "predictions.csv.partial").exists()


def test_evaluate_unwritable_out_fails_first(photo_set, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["evaluate", "--data", str(photo_set), "--out", str(blocker / "sub")]) == 2
    assert "cannot write" in one_line_error(capsys, "evaluate")


# 6: manifests are validated where they are read
@pytest.mark.parametrize(
    "change, message",
    [
        (lambda es: es[0].update(up=[float("nan"), 0, 0]), "finite unit"),
        (lambda es: es[0].update(up=[0, 0, 0]), "finite unit"),
        (lambda es: es[1].update(id="im0"), "duplicate id"),
        (lambda es: es[0].update(width=0), "positive"),
        (lambda es: es[0].update(K=[[0, 0, 1], [0, 0, 1], [0, 0, 1]]), "K must"),
        (lambda es: es[0].update(K=[1, 2, 3]), "bad manifest entry"),
    ],
)
def test_bad_manifests_are_refused(photo_set, tmp_path, capsys, change, message):
    set_entries(photo_set, change)
    with pytest.raises(ManifestError, match=message):
        read_manifest(photo_set)
    assert main(["evaluate", "--data", str(photo_set), "--out", str(tmp_path / "o")]) == 2
    assert message in one_line_error(capsys, "evaluate")


def test_paths_may_not_leave_the_set_and_empty_sets_fail(photo_set, tmp_path, capsys):
    set_entries(photo_set, lambda es: es[0].update(image="../../etc/passwd"))
    assert (
        main(
            [
                "evaluate",
                "--data",
                str(photo_set),
                "--method",
                "lines",
                "--out",
                str(tmp_path / "o"),
                "--no-progress",
            ]
        )
        == 1
    )
    assert "leaves the set folder" in capsys.readouterr().err
    set_entries(photo_set, lambda es: es.clear())
    assert main(["evaluate", "--data", str(photo_set), "--out", str(tmp_path / "o2")]) == 2
    assert "no entries" in one_line_error(capsys, "evaluate")


def test_score_only_without_matches_or_with_a_malformed_csv(photo_set, tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "predictions.csv").write_text("id,pitch_deg,roll_deg,up_x,up_y,up_z\nother,0,0,0,-1,0\n")
    assert main(["evaluate", "--data", str(photo_set), "--out", str(out), "--score-only"]) == 2
    assert "no prediction" in one_line_error(capsys, "evaluate")
    (out / "predictions.csv").write_text("id,pitch_deg,roll_deg,up_x,up_y,up_z\nim0,0,0,zero,-1,0\n")
    assert main(["evaluate", "--data", str(photo_set), "--out", str(out), "--score-only"]) == 2
    assert "malformed" in one_line_error(capsys, "evaluate")


# 7: configuration holes are one-line errors
@pytest.mark.parametrize(
    "override, message",
    [
        ("optim.batch_size=0", "batch_size must be at least 1"),
        ("optim.batch_size=-4", "batch_size must be at least 1"),
        ("optim.epochs=-1", "epochs must be at least 1"),
        ("model=5", "model must be a mapping"),
        ("device=tpu", "unknown device"),
        ("optim.lr=-1", "lr must be a positive"),
    ],
)
def test_train_config_holes(capsys, override, message):
    assert main(["train", "configs/smoke.yaml", override]) == 2
    assert message in one_line_error(capsys, "train")


def test_train_refuses_a_photo_or_an_empty_config(tmp_path, capsys):
    from uprightnet.examples import example_path

    assert main(["train", str(example_path())]) == 2
    assert "is not a YAML config file" in one_line_error(capsys, "train")
    for text in ("{}", "", "# nothing set\n"):
        empty = tmp_path / "empty.yaml"
        empty.write_text(text)
        assert main(["train", str(empty), f"out={tmp_path / 'run'}"]) == 2
        assert "sets nothing: a run needs at least its data" in one_line_error(capsys, "train")
    assert not (tmp_path / "run").exists() and not Path("runs/default").exists()


def test_evaluate_names_a_missing_folder(tmp_path, capsys):
    missing = tmp_path / "nonexistent"
    assert main(["evaluate", "--data", str(missing), "--out", str(tmp_path / "o")]) == 2
    assert f"the dataset folder {missing} does not exist" in one_line_error(capsys, "evaluate")


@pytest.mark.parametrize("verb", ["predict", "straighten"])
@pytest.mark.parametrize("fov", ["179", "0.5", "170.5"])
def test_a_field_of_view_off_the_1_to_170_degrees_is_refused(tmp_path, capsys, verb, fov):
    from uprightnet.examples import example_path

    argv = [verb, str(example_path()), "--fov-deg", fov] + (
        ["-o", str(tmp_path / "o.jpg")] if verb == "straighten" else []
    )
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2 and "a field of view must be 1-170 degrees" in capsys.readouterr().err
    assert not (tmp_path / "o.jpg").exists()


def test_the_api_takes_the_same_fields_of_view():
    from uprightnet.examples import example_path
    from uprightnet.inference import Estimator

    estimator = Estimator(method="lines")
    with pytest.raises(ValueError, match="fov_deg must be 1-170 degrees"):
        estimator.estimate(example_path(), fov_deg=179.0)
    assert estimator.estimate(example_path(), fov_deg=170.0).focal_px > 0


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_missing_cuda_is_named_not_the_checkpoint(photo_set, tmp_path, capsys):
    assert main(["evaluate", "--data", str(photo_set), "--device", "cuda", "--out", str(tmp_path / "o")]) == 2
    assert "CUDA is not available" in one_line_error(capsys, "evaluate")


# 8: nonsense camera ranges
@pytest.mark.parametrize(
    "argv, message",
    [
        (["synth", "--count", "1", "--vfov=0,0"], "vfov range must lie within"),
        (["synth", "--count", "1", "--vfov=179,180"], "vfov range must lie within"),
        (["synth", "--count", "1", "--pitch=-100,100"], "pitch range must lie within"),
        (["pano-crops", "--panos", ".", "--hfov=0,0"], "hfov range must lie within"),
        (["pano-crops", "--panos", ".", "--hfov=10,200"], "hfov range must lie within"),
    ],
)
def test_camera_ranges(tmp_path, capsys, argv, message):
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    assert message in one_line_error(capsys, argv[0])


# 9: unwritable outputs and broken checkpoints are one line
def test_unwritable_out_for_synth_and_train(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert (
        main(["synth", "--out", str(blocker / "s"), "--count", "1", "--size", "32x32", "--no-progress"]) == 2
    )
    one_line_error(capsys, "synth")
    assert main(["train", "configs/smoke.yaml", f"out={blocker / 'run'}"]) == 2
    one_line_error(capsys, "train")


def test_checkpoint_whose_config_does_not_match_its_tensors(tmp_path, capsys):
    from uprightnet.checkpoints import load_checkpoint, save_checkpoint

    state = load_checkpoint(Path("uprightnet/weights/uprightnet-synthetic-r18.pt"))
    state["model_config"] = {**state["model_config"], "decoder_width": 8}
    bad = tmp_path / "bad.pt"
    save_checkpoint(bad, {k: v for k, v in state.items() if k != "format"})
    assert main(["predict", str(example_path()), "--checkpoint", str(bad)]) == 2
    assert "does not match its weights" in one_line_error(capsys, "predict")


@pytest.mark.parametrize("verb", ["predict", "straighten", "evaluate"])
def test_a_file_that_is_no_checkpoint_is_one_line_for_every_verb(photo_set, tmp_path, capsys, verb):
    bad = tmp_path / "notes.pt"
    bad.write_text("not a checkpoint")
    args = {
        "predict": [str(example_path())],
        "straighten": [str(example_path()), "-o", str(tmp_path / "s.jpg")],
        "evaluate": ["--data", str(photo_set), "--out", str(tmp_path / "o")],
    }[verb]
    assert main([verb, *args, "--checkpoint", str(bad)]) == 2
    message = one_line_error(capsys, verb)
    assert "notes.pt is not a readable uprightnet checkpoint" in message
    assert not (tmp_path / "s.jpg").exists() and not (tmp_path / "o" / "predictions.csv").exists()


# 10: resume hygiene
def test_resume_hygiene(tmp_path, caplog):
    run = tmp_path / "run"
    Trainer(tiny_config(run, max_steps=2)).fit()
    (run / ".last.tmp999.pt").write_bytes(b"half a checkpoint")  # a save killed half-way
    with (run / "train.csv").open("a") as f:  # a row logged after the checkpoint, before a kill
        f.write("99,0,0.1" + ",0" * 6 + "\n")
    config = tiny_config(run, max_steps=3)
    from dataclasses import replace

    config = replace(config, optim=replace(config.optim, lr=config.optim.lr * 2))
    with caplog.at_level(logging.WARNING):
        Trainer(config).fit()
    assert not (run / ".last.tmp999.pt").exists()
    steps = [int(r["step"]) for r in csv.DictReader((run / "train.csv").open())]
    assert steps == sorted(set(steps)) and 99 not in steps
    assert "optim.lr" in caplog.text


def test_two_runs_in_one_folder_are_refused(tmp_path):
    import fcntl

    from uprightnet.training.loop import RunLockedError

    run = tmp_path / "run"
    run.mkdir()
    with (run / ".lock").open("a") as holder:
        fcntl.flock(holder, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(RunLockedError, match="another run"):
            Trainer(tiny_config(run, max_steps=1)).fit()


# 11: solver and API edges
def test_solver_edges():
    frames = torch.linalg.qr(torch.randn(2, 50, 3, 3, dtype=torch.float64))[0]
    up = torch.tensor([0.1, -0.99, 0.05], dtype=torch.float64)
    up = up / up.norm()
    layout = torch.einsum("bnki,k->bni", frames, up)
    frames[0, 3, 0, 0] = float("nan")
    layout[1, 7, 2] = float("inf")
    out = solve_up(frames, layout)
    assert torch.isfinite(out).all() and torch.allclose(out, up.expand(2, 3), atol=1e-8)
    empty = solve_up(torch.zeros(4, 0, 3, 3), torch.zeros(4, 0, 3))
    assert torch.equal(empty, torch.tensor([0.0, -1.0, 0.0]).expand(4, 3))
    pitch, roll = pitch_roll_from_up(torch.zeros(3))
    assert float(pitch) == 0 and float(roll) == 0


@pytest.mark.parametrize("name", [None, "real-lite0-turns", "orientation-lite1"])
def test_model_input_checks(name):
    """Every shipped kind (the default regression, UprightNet, the quarter-turn classifier)."""
    from uprightnet.registry import load_model

    model = load_model(name)
    run = model.turn_logits if name == "orientation-lite1" else (lambda image: model(image).up)
    x = torch.rand(1, 3, 64, 64)
    with pytest.raises(TypeError, match="float"):
        run((x * 255).to(torch.uint8))
    with pytest.raises(TypeError, match="float"):
        run((x * 255).int())
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        run(x[:, :2])
    with torch.no_grad():
        torch.testing.assert_close(run(x.double()).float(), run(x).float(), atol=1e-4, rtol=0)


# 12: small things
def test_verbose_after_the_verb_and_help_texts(capsys):
    from uprightnet.cli.main import build_parser

    assert main(["horizon", "-v", "--pitch", "0", "--roll", "0", "--focal", "500", "--size", "64x48"]) == 0
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "verb")
    for name, verb in sub.choices.items():
        for action in verb._actions:
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"


def test_horizon_at_ninety_degrees(capsys):
    assert (
        main(["horizon", "--pitch", "90", "--roll", "0", "--focal", "500", "--size", "640x480", "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["horizon_line"] is None and "infinity" in out["horizon"]
    assert out["vertical_vanishing_point"] == [319.5, 239.5]


def test_progress_in_a_log(capsys):
    from uprightnet.cli.common import _plain_progress

    items = list(_plain_progress(range(5), 5, "x", every=0.0))
    assert items == list(range(5))
    assert capsys.readouterr().err.count("x: ") == 5


def test_no_pillow_bomb_warning_reaches_the_user(tmp_path, recwarn):
    from uprightnet.data.images import ImageError, load_image

    path = tmp_path / "wide.png"
    Image.new("RGB", (300, 100)).save(path)
    with pytest.raises(ImageError):
        load_image(path, max_pixels=1000)
    assert not [w for w in recwarn if "DecompressionBomb" in str(w.category)]
    assert np.asarray(load_image(path).rgb).shape == (100, 300, 3)


def test_disk_full_during_a_save(tmp_path, capsys, monkeypatch):
    import errno

    import uprightnet.checkpoints as checkpoint

    def full(obj, path):
        Path(path).write_bytes(b"partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(checkpoint.torch, "save", full)
    run = tmp_path / "run"
    argv = ["train", "configs/smoke.yaml", f"out={run}", "data.workers=0", "progress=false"]
    assert main(argv) == 2
    assert "No space left" in one_line_error(capsys, "train")
    assert not list(run.glob(".*tmp*"))  # the partial file is removed


def test_interrupted_synth_leaves_no_worker_tracebacks(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "s"
    cmd = [
        sys.executable,
        "-m",
        "uprightnet.cli.main",
        "synth",
        "--out",
        str(out),
        "--count",
        "50",
        "--size",
        "64x48",
        "--spp",
        "1",
        "--workers",
        "2",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "meta").exists():
        time.sleep(0.2)
    time.sleep(3.0)  # the workers are rendering
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group, as in a terminal
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert "interrupted" in err


def test_the_command_line_parses_its_arguments_without_loading_torch():
    import subprocess
    import sys

    code = (
        "import sys, uprightnet, uprightnet.cli.main as m; m.build_parser();"
        "print(sorted(n for n in ('torch', 'numpy', 'PIL') if n in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stdout + out.stderr


def test_ctrl_c_while_a_verb_loads_torch_is_one_line(monkeypatch, capsys):
    import builtins

    real_import = builtins.__import__

    def interrupted_import(name, *args, **kwargs):
        if name == "torch":
            raise KeyboardInterrupt  # what a Ctrl-C during torch's first, slow import raises
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", interrupted_import)
    code = main(["horizon", "--pitch", "5", "--roll", "2", "--focal", "500", "--size", "640x480"])
    monkeypatch.setattr(builtins, "__import__", real_import)
    err = capsys.readouterr().err.strip()
    assert code == 130 and err == "uprightnet horizon: interrupted", err


def test_the_package_names_load_on_first_use():
    import uprightnet

    assert set(uprightnet.__all__) == {*uprightnet._EXPORTS, "__version__"}
    assert set(uprightnet.__all__) <= set(dir(uprightnet))
    for name in uprightnet.__all__:
        assert getattr(uprightnet, name) is not None
    assert uprightnet.solve_up is solve_up
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        uprightnet.nonexistent  # noqa: B018


def test_evaluate_bomb_limit_flag(photo_set, tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["evaluate", "--data", str(photo_set), "--method", "lines", "--no-progress", "--out", str(out)]
    assert (
        main([*argv, "--max-pixels", "1000"]) == 2
    )  # every photo over the limit: each reported, then an error
    err = capsys.readouterr().err
    assert err.count("over the limit") == 3 and "Traceback" not in err and "no prediction" in err
    assert main([*argv, "--max-pixels", "1000000"]) == 0


def test_synth_refuses_a_folder_of_other_files(tmp_path, capsys):
    photos = tmp_path / "my photos"
    photos.mkdir()
    (photos / "holiday.jpg").write_bytes(b"not ours")
    argv = ["synth", "--out", str(photos), "--count", "1", "--size", "32x24", "--spp", "1", "--no-progress"]
    assert main(argv) == 2
    assert "holds other files and no synth output" in one_line_error(capsys, "synth")
    assert sorted(p.name for p in photos.iterdir()) == ["holiday.jpg"]
    assert main([*argv, "--force"]) == 0
    assert (photos / "synth.json").exists() and (photos / "holiday.jpg").read_bytes() == b"not ours"
    assert main(argv) == 0  # a synth output now: resumed, as always


def test_ctrl_c_ends_a_busy_predict_batch_and_keeps_what_was_done(tmp_path):
    """Ctrl-C in the middle of a batch in worker processes: the run ends at once with exit 130 and
    one line, and every answer printed before it is a whole JSON line (before: 22.6 s to end)."""
    import json
    import os
    import shutil
    import signal
    import subprocess
    import sys
    import time

    from uprightnet.examples import example_path

    folder = tmp_path / "photos"
    folder.mkdir()
    for i in range(40):
        shutil.copyfile(example_path(), folder / f"p{i:02d}.jpg")
    answers = tmp_path / "answers.jsonl"
    cmd = [sys.executable, "-m", "uprightnet.cli.main", "predict", str(folder), "--json", "--workers", "2"]
    with answers.open("w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.PIPE, text=True, start_new_session=True)
        deadline = time.time() + 120
        while time.time() < deadline and answers.stat().st_size == 0 and proc.poll() is None:
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group, as in a terminal
        sent = time.monotonic()
        _, err = proc.communicate(timeout=60)
        ended = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].endswith("interrupted") and "Traceback" not in err, err
    lines = answers.read_text().splitlines()
    assert 1 <= len(lines) < 40
    assert all("pitch_deg" in json.loads(line) for line in lines)
    print(f"ended {ended:.2f} s after the signal")  # the issue asks for 2 s; shown with -s, not asserted


def test_lines_along_the_rows_support_a_likely_quarter_turn_and_nothing_else():
    from dataclasses import replace

    from uprightnet.inference import EstimatorConfig
    from uprightnet.inference.turns import axis_line_strength, line_supported_turn

    config = replace(EstimatorConfig(), turn_line_support=(0.6, 0.7))
    rows = np.array([[0, 100.0 + 40 * i, 600, 102.0 + 40 * i] for i in range(8)])  # along the rows
    columns = rows[:, [1, 0, 3, 2]]  # the same segments along the columns
    strength_rows = axis_line_strength(rows, 640, 480)
    assert strength_rows[1] > 4 and strength_rows[0] == 0
    probs = np.array([0.2, 0.75, 0.0, 0.05])
    assert line_supported_turn(probs, strength_rows, config) == 1
    assert line_supported_turn(probs[[0, 3, 2, 1]], strength_rows, config) == 3
    assert line_supported_turn(probs, axis_line_strength(columns, 640, 480), config) == 0  # looks upright
    assert (
        line_supported_turn(np.array([0.4, 0.55, 0.0, 0.05]), strength_rows, config) == 0
    )  # not likely enough
    assert line_supported_turn(probs, strength_rows, EstimatorConfig()) == 0  # off by default


def test_the_estimator_makes_the_line_supported_turn_only_when_asked(monkeypatch):
    from dataclasses import replace

    from uprightnet.data.images import load_image
    from uprightnet.examples import example_path
    from uprightnet.inference import Estimator, EstimatorConfig

    sideways = np.ascontiguousarray(np.rot90(load_image(example_path()).rgb, 1))  # verticals along rows
    unsure = np.array([0.2, 0.05, 0.0, 0.75])  # the decision's answer: turned, but below the threshold

    def decide(self, rgb, head, times):
        return 0, unsure

    monkeypatch.setattr(Estimator, "_turn_decision", decide)
    turned = Estimator(replace(EstimatorConfig(), turn_line_support=(0.6, 0.7))).estimate(sideways)
    kept = Estimator(EstimatorConfig()).estimate(sideways)
    assert turned.turned == 3 and turned.orientation_doubt
    assert kept.turned == 0
