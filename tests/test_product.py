"""The product verbs: predict, straighten and export, as a user runs them."""

import json
import math

import numpy as np
import pytest
from PIL import Image, ImageCms

from uprightnet.cli.main import main
from uprightnet.examples import example_path, example_truth
from uprightnet.inference import Estimator, turns


def test_predict_example_prints_angles_and_writes_the_overlay(tmp_path, capsys):
    assert main(["predict", "--example", "--viz", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    truth = example_truth()
    assert "pitch" in out and "roll" in out and "true pitch" in out
    pitch = float(out.split("pitch")[1].split("+-")[0])
    assert abs(pitch - truth["pitch_deg"]) < 1.0
    assert (tmp_path / "room.overlay.jpg").exists() and (tmp_path / "room.maps.png").exists()
    assert Image.open(tmp_path / "room.overlay.jpg").size == (640, 480)
    # the maps: three panels, each under its caption (dark text on a white strip)
    maps = np.asarray(Image.open(tmp_path / "room.maps.png").convert("L"))
    third = maps.shape[1] // 3
    for i in range(3):
        strip, panel = maps[:26, i * third : (i + 1) * third - 4], maps[30:, i * third : (i + 1) * third - 4]
        assert strip.max() == 255 and (strip < 128).mean() > 0.02  # text on white
        assert panel.std() > 5  # a map, not an empty strip


def test_the_maps_captions_name_each_panel():
    from uprightnet.visualize import MAP_CAPTIONS, maps_panel

    rng = np.random.default_rng(0)
    maps = {"frames": rng.uniform(-1, 1, (9, 24, 32)), "layout": rng.uniform(-1, 1, (3, 24, 32))}
    maps["weights"] = rng.uniform(0, 2, (3, 24, 32))
    sheet = maps_panel(maps)
    assert sheet.size[0] >= 3 * 240 and sheet.size[1] > 24 * 8  # upscaled so that the captions fit
    assert [title.split()[0] for title, _ in MAP_CAPTIONS] == ["surface", "layout", "weights"]


def test_predict_folder_json_goes_on_past_bad_files(tmp_path, capsys):
    folder = tmp_path / "my photos"
    folder.mkdir()
    Image.open(example_path()).save(folder / "a.jpg")
    (folder / "b.jpg").write_text("not a photo")
    Image.open(example_path()).resize((320, 240)).save(folder / "c d é.png")
    (folder / "notes.txt").write_text("skipped: not an image suffix")
    assert main(["predict", str(folder), "--json", "--fov-deg", "70", "--no-progress"]) == 1
    captured = capsys.readouterr()
    rows = [json.loads(line) for line in captured.out.splitlines()]
    assert [r["image"].rsplit("/", 1)[-1] for r in rows] == ["a.jpg", "b.jpg", "c d é.png"]
    assert "error" in rows[1] and "b.jpg" in rows[1]["error"]
    for r in (rows[0], rows[2]):
        assert r["focal_source"] == "given" and math.isfinite(r["pitch_deg"])
        assert {"up", "horizon", "sigma_deg", "weak"} <= set(r)
    assert rows[0]["focal_px"] == pytest.approx(320 / math.tan(math.radians(35)), rel=1e-4)
    assert "1 of 3 images failed" in captured.err


def test_viz_outputs_of_files_with_one_stem_do_not_overwrite_each_other(tmp_path, capsys):
    from pathlib import Path

    from uprightnet.cli.common import output_paths

    def names(files, folder=Path("out")):
        planned = output_paths(files, folder, lambda path, name: (name + ".overlay.jpg",))
        return {path: outs[0].name.removesuffix(".overlay.jpg") for path, outs in planned.items()}

    assert names([Path("a/x.jpg"), Path("a/x.png"), Path("a/b/x.jpg"), Path("a/y.jpg"), Path("a/x.jpg")]) == {
        Path("a/x.jpg"): "x.jpg",
        Path("a/x.png"): "x.png",
        Path("a/b/x.jpg"): "b__x.jpg",
        Path("a/y.jpg"): "y",
    }
    flat_alike = names([Path("a__b/x.jpg"), Path("a/b/x.jpg")])  # both a__b__x.jpg written flat
    assert list(flat_alike.values()) == ["a__b__x.jpg", "a__b__x-2.jpg"]
    case_alike = names([Path("a/X.jpg"), Path("a/x.png")])  # one stem on a case-insensitive disk
    assert list(case_alike.values()) == ["X.jpg", "x.png"]
    folder = tmp_path / "photos"
    (folder / "sub").mkdir(parents=True)
    for path in (folder / "room.jpg", folder / "sub" / "room.jpg"):
        path.write_bytes(example_path().read_bytes())
    viz = tmp_path / "viz"
    assert main(["predict", str(folder), "--viz", str(viz), "--no-progress", "--method", "network"]) == 0
    overlays = sorted(p.name for p in viz.glob("*.overlay.jpg"))
    assert overlays == ["room.jpg.overlay.jpg", "sub__room.jpg.overlay.jpg"]


def test_predict_stops_quietly_when_its_reader_goes_away(tmp_path):
    import subprocess
    import sys

    folder = tmp_path / "photos"
    folder.mkdir()
    for i in range(8):
        (folder / f"room{i}.jpg").write_bytes(example_path().read_bytes())
    command = [
        sys.executable,
        "-m",
        "uprightnet.cli.main",
        "predict",
        str(folder),
        "--no-progress",
        "--workers",
        "2",
    ]
    run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert run.stdout is not None and run.stdout.readline().startswith(str(folder).encode())
    run.stdout.close()  # as `| head -1` does
    _, err = run.communicate(timeout=120)
    assert run.returncode == 141 and b"Traceback" not in err, err.decode()


def test_predict_reports_a_sideways_photo_unless_told_not_to_look(tmp_path, capsys, monkeypatch):
    photo = tmp_path / "sideways.png"
    Image.fromarray(np.rot90(np.asarray(Image.open(example_path())), 1).copy()).save(photo)
    monkeypatch.setattr(
        Estimator,
        "turn_probabilities",
        lambda self, rgb, times=None, views=None, centre=None, looks=4, side=None: np.eye(4)[1],
    )
    rows = []
    for flags in ([], ["--no-turns"]):
        assert main(["predict", str(photo), "--json", "--no-progress", *flags]) == 0
        rows.append(json.loads(capsys.readouterr().out))
    assert [r["turned"] for r in rows] == [1, 0]
    # found: the roll of the photo as it is, -90 deg plus the example's own roll
    assert abs(rows[0]["roll_deg"] - (example_truth()["roll_deg"] - 90)) < 2.0


def test_predict_and_straighten_say_when_the_orientation_is_in_doubt(tmp_path, capsys, monkeypatch):
    # the turn decision (classifier, network head and prior together) leaves it in doubt
    monkeypatch.setattr(turns, "combine_turn_probabilities", lambda *a, **k: np.array([0.3, 0.1, 0.0, 0.6]))
    assert main(["predict", str(example_path()), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "note: orientation in doubt: upright 0.30, turned 90 deg clockwise 0.60" in out
    assert main(["predict", str(example_path()), "--csv"]) == 0
    row = capsys.readouterr().out.splitlines()[1]
    assert row.endswith(",0,True,")  # turned, orientation_doubt, no error
    assert main(["straighten", str(example_path()), "-o", str(tmp_path / "s.jpg")]) == 0
    assert "note: orientation in doubt" in capsys.readouterr().out
    assert main(["predict", str(example_path()), "--no-progress", "--no-turns"]) == 0
    assert "orientation in doubt" not in capsys.readouterr().out


def test_predict_csv_and_bad_arguments(tmp_path, capsys):
    assert main(["predict", str(example_path()), "--csv", "--focal-px", "437"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("image,pitch_deg,roll_deg") and len(lines) == 2
    for bad in (["--focal-px", "0"], ["--focal-px", "-3"], ["--focal-px", "nan"], ["--fov-deg", "200"]):
        with pytest.raises(SystemExit) as info:
            main(["predict", str(example_path()), *bad])
        assert info.value.code == 2
    assert main(["predict", str(example_path()), "--workers", "0"]) == 2
    assert "--workers must be at least 1" in capsys.readouterr().err
    assert main(["predict", str(tmp_path / "missing.jpg")]) == 1
    assert "no such file" in capsys.readouterr().err
    assert main(["predict"]) == 2


def test_straighten_levels_the_photo_and_keeps_metadata(tmp_path, capsys):
    truth = example_truth()
    src = tmp_path / "in.jpg"
    exif = Image.Exif()
    exif[0x010F] = "uprightnet test camera"  # Make
    icc = ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB")).tobytes()
    Image.open(example_path()).save(src, exif=exif.tobytes(), icc_profile=icc, quality=95)
    out = tmp_path / "level.jpg"
    K = np.array(truth["K"])
    assert main(["straighten", str(src), "-o", str(out), "--focal-px", str(K[0, 0]), "--crop", "none"]) == 0
    assert "->" in capsys.readouterr().out
    result = Image.open(out)
    assert result.getexif().get(0x010F) == "uprightnet test camera"
    assert result.info.get("icc_profile") == icc
    # the straightened photo, with the same K, is level
    level = Estimator(method="lines").estimate(np.asarray(result.convert("RGB")), K=K)
    assert abs(level.pitch_deg) < 1.5 and abs(level.roll_deg) < 1.0
    # roll only: the horizon is level, the pitch stays
    out2 = tmp_path / "roll.png"
    assert main(["straighten", str(src), "-o", str(out2), "--focal-px", str(K[0, 0]), "--roll-only"]) == 0
    assert Image.open(out2).size[0] < 640  # cropped to valid pixels


def test_straighten_bad_output_is_one_line(tmp_path, capsys):
    assert main(["straighten", str(example_path()), "-o", str(tmp_path / "nope" / "x.jpg")]) == 2
    assert main(["straighten", str(example_path()), "-o", str(tmp_path / "x.unknown")]) == 2
    assert main(["straighten", str(tmp_path / "missing.jpg"), "-o", str(tmp_path / "x.jpg")]) == 2
    photo = tmp_path / "photo.jpg"
    photo.write_bytes(example_path().read_bytes())
    assert main(["straighten", str(photo), "-o", str(tmp_path / "." / "photo.jpg")]) == 2
    assert photo.read_bytes() == example_path().read_bytes()  # the original is kept
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("uprightnet straighten: error:") for line in err)


def test_straighten_many_photos_into_a_folder_goes_on_past_a_bad_one(tmp_path, capsys):
    folder = tmp_path / "photos"
    (folder / "sub").mkdir(parents=True)
    for path in (folder / "room.jpg", folder / "sub" / "room.jpg"):
        path.write_bytes(example_path().read_bytes())
    Image.open(example_path()).save(folder / "other.png")
    (folder / "broken.jpg").write_bytes(b"\xff\xd8 not really")
    out = tmp_path / "level"  # made by the verb
    args = ["straighten", str(folder), "-o", str(out), "--no-progress", "--method", "network"]
    assert main(args) == 1
    captured = capsys.readouterr()
    written = sorted(p.name for p in out.iterdir())
    assert written == ["other.png", "room.jpg", "sub__room.jpg"], written
    assert all(Image.open(out / name).size[0] < 640 for name in written)  # levelled and cropped
    assert "broken.jpg" in captured.err and "1 of 4 images failed" in captured.err
    assert len(captured.out.splitlines()) == 3
    # one photo into an existing folder: under its own name; several into one image: refused
    assert main(["straighten", str(folder / "other.png"), "-o", str(out), "--method", "network"]) == 0
    assert (
        main(
            ["straighten", str(folder / "other.png"), str(folder / "room.jpg"), "-o", str(tmp_path / "x.jpg")]
        )
        == 2
    )
    assert "give a folder" in capsys.readouterr().err


@pytest.mark.parametrize("checkpoint", [None, "real-lite0-turns"])
def test_export_onnx_matches_torch(tmp_path, capsys, checkpoint):
    """The default network (a regression: ``up`` itself) and an UprightNet (maps, solved outside)."""
    ort = pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    import torch

    from uprightnet.inference import prepare_image
    from uprightnet.models.uprightnet import solve_from_maps
    from uprightnet.registry import load_model

    path = tmp_path / "net.onnx"
    args = ["export", "--onnx", str(path)] + (["--checkpoint", checkpoint] if checkpoint else [])
    assert main(args) == 0
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    names = [o.name for o in session.get_outputs()]
    assert names == (["up"] if checkpoint is None else ["frames", "layout", "weights"])
    model = load_model(checkpoint)
    photo = np.asarray(Image.open(example_path()).convert("RGB"))
    for area in (256 * 192, 320 * 224):
        x = torch.from_numpy(prepare_image(photo, area).copy()).permute(2, 0, 1)[None].float() / 255
        outs = session.run(None, {"image": x.numpy()})
        if checkpoint is None:
            up_onnx = torch.nn.functional.normalize(torch.from_numpy(outs[0]), dim=-1)
        else:
            up_onnx = solve_from_maps(*(torch.from_numpy(m) for m in outs))
        with torch.no_grad():
            up_torch = model(x).up
        a, b = up_onnx.double().reshape(3), up_torch.double().reshape(3)
        # atan2 in float64: acos of a float32 dot product cannot tell less than 0.02 deg (one ulp)
        angle = math.degrees(math.atan2(float(torch.linalg.cross(a, b).norm()), float(a @ b)))
        assert angle < 0.01


def test_export_refuses_a_classifier_in_one_line(tmp_path, capsys):
    pytest.importorskip("onnx")
    assert main(["export", "--onnx", str(tmp_path / "c.onnx"), "--checkpoint", "orientation-lite1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ONNX export covers" in err[0]
    assert not (tmp_path / "c.onnx").exists()


def test_predict_fuzz_folder_never_tracebacks(tmp_path, capsys):
    """Random bytes and mutated headers through predict: one JSON line each, exit 1, no traceback."""
    import random

    rng = random.Random(1)
    good = example_path().read_bytes()
    folder = tmp_path / "fuzz"
    folder.mkdir()
    (folder / "000-good.jpg").write_bytes(good)
    for k in range(12):
        data = bytearray(good[:2000] if k % 2 else bytes(rng.getrandbits(8) for _ in range(200)))
        for _ in range(8):
            data[rng.randrange(len(data))] = rng.getrandbits(8)
        (folder / f"{k + 1:03d}.{'jpg' if k % 3 else 'png'}").write_bytes(bytes(data))
    assert main(["predict", str(folder), "--json", "--no-progress", "--method", "lines"]) == 1
    captured = capsys.readouterr()
    rows = [json.loads(line) for line in captured.out.splitlines()]
    assert len(rows) == 13 and "error" not in rows[0] and "Traceback" not in captured.err
    assert sum("error" in r for r in rows) >= 10


def test_straighten_writes_a_weak_estimate_unchanged_unless_forced(tmp_path, capsys):
    """A photo with no lines to go by: the estimate is weak, so the photo is written as it is,
    with a note and a count; ``--force`` applies the estimate."""
    rng = np.random.default_rng(3)
    blank = np.clip(128 + rng.normal(0, 2, (240, 320, 3)), 0, 255).astype(np.uint8)
    src = tmp_path / "in" / "blank.png"
    src.parent.mkdir()
    Image.fromarray(blank).save(src)
    out = tmp_path / "out"
    assert main(["straighten", str(src.parent), "-o", str(out), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "unchanged" in captured.out and "weak estimate" in captured.out
    assert "1 of 1 photos written unchanged" in captured.err
    np.testing.assert_array_equal(np.asarray(Image.open(out / "blank.png")), blank)
    forced = tmp_path / "forced.png"
    assert main(["straighten", str(src), "-o", str(forced), "--force"]) == 0
    assert "unchanged" not in capsys.readouterr().out
    assert np.asarray(Image.open(forced)).shape != blank.shape  # warped and cropped
