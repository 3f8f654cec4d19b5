"""predict-batch: inputs, Parquet parts, resume after a kill, the local and Ray engines."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pq = pytest.importorskip("pyarrow.parquet")

from tests.helpers import cube_room_panorama  # noqa: E402
from uprightnet.batch import BatchConfig, BatchError, read_jobs, read_results, run_batch  # noqa: E402


@pytest.fixture(scope="module")
def photos(tmp_path_factory) -> Path:
    """40 views (240x180 JPEGs) of a cube room at random pitch and roll, one of them not a photo."""
    from PIL import Image

    from uprightnet.data.panorama import crop_panorama, crop_rotation
    from uprightnet.geometry import centred_intrinsics, focal_for_fov

    folder = tmp_path_factory.mktemp("photos")
    room = cube_room_panorama(1024, 512, seed=5)
    rng = np.random.default_rng(2)
    K = centred_intrinsics(focal_for_fov(math.radians(60), 240), 240, 180).numpy()
    for i in range(39):
        R = crop_rotation(
            rng.uniform(-3, 3), math.radians(rng.uniform(-15, 15)), math.radians(rng.uniform(-10, 10))
        )
        Image.fromarray(crop_panorama(room, K, R, (240, 180))).save(folder / f"view{i:02d}.jpg", quality=90)
    (folder / "view39.jpg").write_bytes(b"not a jpeg at all")
    return folder


def cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "uprightnet.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=600,
        **kwargs,
    )


@pytest.fixture(scope="module")
def predicted(photos) -> dict[str, dict]:
    """``predict --json`` of the photos, by absolute path."""
    result = cli("predict", str(photos), "--json", "--fov-deg", "60", "--workers", "2")
    assert result.returncode == 1  # the one bad file
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    return {os.path.abspath(r["image"]): r for r in rows}


def assert_same_as_predict(table, predicted: dict[str, dict]) -> None:
    rows = table.to_pylist()
    assert [r["path"] for r in rows] == sorted(predicted)  # every photo once, keyed and sorted by path
    for row in rows:
        expected = predicted[row["path"]]
        if "error" in expected:
            assert row["error"] and row["pitch_deg"] is None
            continue
        assert row["error"] is None
        for key in ("pitch_deg", "roll_deg"):
            assert abs(row[key] - expected[key]) <= 1e-6
        assert row["focal_source"] == expected["focal_source"] and row["weak"] == expected["weak"]
        np.testing.assert_allclose(row["up"], expected["up"], atol=1e-9)


def test_the_local_engine_writes_what_predict_json_prints(photos, predicted, tmp_path):
    out = tmp_path / "out"
    result = cli("predict-batch", str(photos), "-o", str(out), "--fov-deg", "60", "--batch-size", "8")
    assert result.returncode == 1 and "1 of 40 photos failed" in result.stderr
    assert len(list(out.glob("part-*.parquet"))) == 5 and not list(out.glob(".*"))
    assert_same_as_predict(read_results(out), predicted)
    again = cli("predict-batch", str(photos), "-o", str(out), "--fov-deg", "60")
    assert "40 already done" in again.stdout and len(list(out.glob("part-*.parquet"))) == 5


def test_the_ray_engine_writes_the_same_rows(photos, predicted, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    report = run_batch(photos, out, config=BatchConfig(engine="ray", workers=2, batch_size=10, fov_deg=60))
    assert (report.estimated, report.errors, len(report.parts)) == (39, 1, 4)
    assert_same_as_predict(read_results(out), predicted)


def test_a_killed_run_resumes_and_every_photo_is_there_once(photos, predicted, tmp_path):
    out = tmp_path / "killed"
    args = [sys.executable, "-m", "uprightnet.cli.main", "predict-batch", str(photos), "-o", str(out)]
    args += ["--fov-deg", "60", "--batch-size", "4", "--workers", "2"]
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 300
    while len(list(out.glob("part-*.parquet"))) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the run and its workers, mid-batch
    proc.wait()
    before = len(read_results(out))
    assert 8 <= before < 40
    result = cli("predict-batch", str(photos), "-o", str(out), "--fov-deg", "60", "--batch-size", "4")
    assert f"{before} already done" in result.stdout
    table = read_results(out)
    assert len(table) == 40
    total_rows = sum(pq.read_table(p).num_rows for p in out.glob("part-*.parquet"))
    assert total_rows == 40  # none estimated twice
    assert_same_as_predict(table, predicted)


def test_inputs_a_list_a_glob_and_a_table_with_focal_lengths(photos, tmp_path):
    import pyarrow as pa

    names = sorted(p.name for p in photos.glob("*.jpg"))
    listing = photos / "list.txt"
    listing.write_text("# three photos\n" + "\n".join(names[:3]) + "\n" + names[0] + "\n")
    jobs = read_jobs(listing)
    assert [Path(j.path).name for j in jobs] == names[:3]  # each once
    assert len(read_jobs(str(photos / "view0*.jpg"))) == 10
    table = tmp_path / "photos.parquet"
    K = [200.0, 0, 119.5, 0, 200.0, 89.5, 0, 0, 1]
    pq.write_table(
        pa.table(
            {
                "path": [str(photos / n) for n in names[:3]],
                "focal_px": [150.0, None, None],
                "K": [None, K, None],
            }
        ),
        table,
    )
    jobs = read_jobs(table)
    assert jobs[0].focal_px == 150.0 and jobs[1].K == tuple(K) and jobs[2].focal_px is None
    out = tmp_path / "out"
    run_batch(table, out, config=BatchConfig(workers=1, fov_deg=60))
    rows = {Path(r["path"]).name: r for r in read_results(out).to_pylist()}
    assert rows[names[0]]["focal_px"] == 150.0 and rows[names[1]]["focal_px"] == 200.0
    assert rows[names[2]]["focal_px"] == pytest.approx(240 / 2 / math.tan(math.radians(30)), abs=0.01)
    with pytest.raises(BatchError, match="path"):
        bad = tmp_path / "bad.csv"
        bad.write_text("file\na.jpg\n")
        read_jobs(bad)
    with pytest.raises(BatchError, match="no such"):
        read_jobs(tmp_path / "missing")


def test_a_photo_changed_since_is_estimated_again(photos, tmp_path):
    from shutil import copy

    folder = tmp_path / "few"
    folder.mkdir()
    for name in ("view00.jpg", "view01.jpg"):
        copy(photos / name, folder / name)
    out = tmp_path / "out"
    assert run_batch(folder, out, config=BatchConfig(workers=1)).estimated == 2
    copy(photos / "view02.jpg", folder / "view01.jpg")  # another photo under the same name
    os.utime(folder / "view01.jpg", ns=(time.time_ns(), time.time_ns() + 10**9))
    report = run_batch(folder, out, config=BatchConfig(workers=1))
    assert (report.skipped, report.estimated) == (1, 1)
    table = read_results(out)
    assert len(table) == 2 and os.path.getsize(folder / "view01.jpg") in table.column("size").to_pylist()


def test_a_killed_ray_run_resumes_and_every_photo_is_there_once(photos, predicted, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray-killed"
    common = ["--fov-deg", "60", "--batch-size", "4", "--workers", "2", "--engine", "ray"]
    args = [
        sys.executable,
        "-m",
        "uprightnet.cli.main",
        "predict-batch",
        str(photos),
        "-o",
        str(out),
        *common,
    ]
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 300
    while len(list(out.glob("part-*.parquet"))) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver mid-run; its cluster's processes then end
    proc.wait()
    stable, last = 0, -1
    while stable < 30 and time.monotonic() < deadline:  # until no part has come for 3 s
        count = len(list(out.glob("part-*.parquet")))
        stable, last = (stable + 1, last) if count == last else (0, count)
        time.sleep(0.1)
    before = len(read_results(out))
    assert 8 <= before < 40
    result = cli("predict-batch", str(photos), "-o", str(out), *common)
    assert f"{before} already done" in result.stdout, result.stdout + result.stderr
    total_rows = sum(pq.read_table(p).num_rows for p in out.glob("part-*.parquet"))
    assert total_rows == 40  # none estimated twice
    assert_same_as_predict(read_results(out), predicted)
