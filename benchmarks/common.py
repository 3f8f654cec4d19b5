"""Shared benchmark helpers: a header naming the commit and machine (its CPU, capability and
bfloat16), the networks' precision and runtime, a repeat timer, a turned photo, and an
``uprightnet evaluate`` run kept on disk with its seconds a photo, the sets of photos the
quarter-turn benchmarks turn (:func:`photo_set`), a photo's segments as the estimator finds them
(:func:`photo_segments`), and each photo's error by id with issue 39's count of the photos
where a method is more than 3 deg further from the truth than another (:func:`errors_by_id`,
:func:`worse_than`)."""

from __future__ import annotations

import csv
import os
import platform
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from uprightnet.geometry import quarter_turn


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what :mod:`platform` says)."""
    try:
        for line in open("/proc/cpuinfo", encoding="utf-8"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_line() -> str:
    """The CPU, its vector capability as torch sees it and whether it runs bfloat16 natively:
    what every timing here depends on."""
    from uprightnet.precision import cpu_infers_bf16, cpu_runs_bf16, onednn_isa_cap

    capability = torch.backends.cpu.get_cpu_capability()
    isa = onednn_isa_cap()
    native = "no native bf16"
    if cpu_runs_bf16():
        native = "native bf16, AMX" if cpu_infers_bf16() else "native bf16, no AMX"
    return f"{cpu_model()} | capability {capability}{f' (oneDNN {isa})' if isa else ''} | {native}"


def network_line(estimator) -> str:
    """The precision, runtime and threads that ``estimator`` (networks loaded) runs its networks with."""
    from uprightnet.precision import autocast_dtype

    config = estimator.config
    dtype = autocast_dtype(config.precision, config.device)
    precision = "float32" if dtype is None else str(dtype).removeprefix("torch.")
    held = estimator.networks.runtimes()
    runtimes = ", ".join(f"{role} {how}" for role, how in sorted(held.items())) or "none loaded"
    return (
        f"# networks: precision {config.precision} -> {precision}, runtime {config.runtime} -> {runtimes}, "
        f"{config.threads} thread(s) for torch and ONNX Runtime during an estimate (EstimatorConfig.threads)"
    )


def header(title: str) -> str:
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
        ).stdout.strip()
    except OSError:
        commit = "unknown"
    return (
        f"# {title}\n# commit {commit or 'unknown'} | {cpu_line()} | "
        f"{os.cpu_count()} CPUs | torch {torch.__version__} | threads {torch.get_num_threads()}"
    )


def time_call(fn: Callable[[], object], repeats: int = 20, warmup: int = 3) -> float:
    """Median wall-clock seconds of ``fn()`` over ``repeats`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    times.sort()
    return times[len(times) // 2]


def turned_photo(rgb: np.ndarray, K: np.ndarray, turn: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An ``(H, W, 3)`` photo turned by ``turn`` quarter-turns counter-clockwise (``numpy.rot90``),
    with its ``(3, 3)`` intrinsics turned alike, and the ``(3, 3)`` rotation ``R`` that takes its
    camera-frame vectors into the turned camera's (``up_turned = R up``)."""
    h, w = rgb.shape[:2]
    K_t, R, _ = (m.numpy() for m in quarter_turn(torch.from_numpy(K), w, h, turn))
    return np.ascontiguousarray(np.rot90(rgb, turn)), K_t, R


@dataclass
class PhotoSet:
    """Photos to turn: ``name``, their ``paths``, which count in a strict tally (``strict``: all
    but an upright-photos set's ambiguous ones), their ``(3, 3)`` intrinsics and up vectors
    (``None`` for a set with no truth)."""

    name: str
    paths: list[Path]
    strict: np.ndarray
    K: list[np.ndarray] | None
    up: list[np.ndarray] | None


def photo_set(spec: str) -> PhotoSet:
    """A set in the manifest format (``FOLDER``), or a split of an upright-photos folder
    (``FOLDER:val``, ``FOLDER:train``, ``FOLDER:all``; :mod:`uprightnet.data.photos`)."""
    from uprightnet.data.manifest import read_manifest, resolve_image_path
    from uprightnet.data.photos import read_photos

    folder, _, split = spec.partition(":")
    if split:
        entries = read_photos(folder, split)
        paths = [Path(folder) / e["image"] for e in entries]
        strict = np.array([not e.get("ambiguous", False) for e in entries])
        return PhotoSet(f"{Path(folder).name}:{split}", paths, strict, None, None)
    _, manifest = read_manifest(folder)
    paths = [resolve_image_path(folder, e) for e in manifest]
    K, up = [e.K for e in manifest], [e.up for e in manifest]
    return PhotoSet(Path(folder).name, paths, np.ones(len(paths), bool), K, up)


def evaluated(data: str, folder: Path, options: list[str], force: bool = False) -> Path:
    """``folder``, holding ``uprightnet evaluate --data DATA OPTIONS`` (run unless its
    ``metrics.json`` is there already, or ``force``; an interrupted run resumes)."""
    from uprightnet.cli.main import main as cli

    if force or not (folder / "metrics.json").exists():
        cli(evaluate_args(data, folder, options))
    return folder


def evaluate_args(data: str, folder: Path, options: list[str]) -> list[str]:
    """The command line of ``uprightnet evaluate --data DATA OPTIONS`` into ``folder`` (after the
    program's name), as :func:`evaluated` runs it."""
    return ["evaluate", "--data", data, *options, "--out", str(folder), "--no-progress"]


def seconds_per_photo(folder: Path) -> float:
    """The mean seconds a photo of an ``uprightnet evaluate`` run (its ``predictions.csv``)."""
    with (folder / "predictions.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    return sum(float(r["seconds"]) for r in rows) / max(len(rows), 1)


def photo_segments(path: str | Path) -> tuple[np.ndarray, int, int]:
    """A photo's ``(N, 4)`` line segments found as the estimator finds them
    (:attr:`~uprightnet.inference.EstimatorConfig.lines_max_pixels`), its width and height."""
    from uprightnet.data.images import load_image
    from uprightnet.inference import EstimatorConfig
    from uprightnet.lines.detect import detect_segments

    rgb = load_image(path).rgb
    return detect_segments(rgb, max_pixels=EstimatorConfig.lines_max_pixels), rgb.shape[1], rgb.shape[0]


def errors_by_id(predictions: str | Path, folder: str | Path) -> dict[str, float]:
    """Each photo's angular error (degrees) in a ``predictions.csv``, by id, against the set's
    manifest (:func:`uprightnet.evaluation.run.matched_errors`)."""
    from uprightnet.evaluation.run import matched_errors

    scored, _, errors = matched_errors(predictions, folder)
    return angles_by_id(scored, errors)


def angles_by_id(scored: list[Any], errors: dict[str, np.ndarray]) -> dict[str, float]:
    """:func:`~uprightnet.evaluation.run.matched_errors`'s entries and errors as each photo's
    angular error (degrees) by id."""
    return {e.id: float(a) for e, a in zip(scored, errors["angle"], strict=True)}


def worse_than(errors: dict[str, float], reference: dict[str, float], by: float = 3.0) -> list[str]:
    """The ids, sorted, of the photos ``errors`` has more than ``by`` degrees above ``reference``
    (issue 39's measure: the hybrid against the network alone)."""
    return sorted(k for k, e in errors.items() if e > reference[k] + by)
