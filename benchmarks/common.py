"""Shared benchmark helpers: a header naming the commit and machine, a repeat timer and a turned photo."""

from __future__ import annotations

import os
import platform
import subprocess
import time
from collections.abc import Callable

import numpy as np
import torch

from uprightnet.geometry import quarter_turn


def header(title: str) -> str:
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
        ).stdout.strip()
    except OSError:
        commit = "unknown"
    return (
        f"# {title}\n# commit {commit or 'unknown'} | {platform.processor() or platform.machine()} | "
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
