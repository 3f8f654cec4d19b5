"""benchmarks.avx2_only: a process under it sees an AVX2-only CPU, and its real faults stay faults."""

from __future__ import annotations

import platform
import shutil
import subprocess
import sys

import pytest

from benchmarks import avx2_only


def _cpu_flags() -> set[str]:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.partition(":")[2].split())
    except OSError:
        pass
    return set()


FLAGS = _cpu_flags()
pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux")
    or platform.machine() != "x86_64"
    or "cpuid_fault" not in FLAGS
    or not (shutil.which("cc") or shutil.which("gcc")),
    reason="needs Linux on x86-64 with CPUID faulting and a C compiler",
)

FEATURES = "from numpy._core._multiarray_umath import __cpu_features__ as f; print(f['AVX512F'], f['AVX2'])"


def _run(code: str, *python_options: str) -> subprocess.CompletedProcess[str]:
    env = avx2_only.environment(avx2_only.build())
    return subprocess.run(
        [sys.executable, *python_options, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


def test_numpy_sees_avx2_and_no_avx512():
    plain = subprocess.run([sys.executable, "-c", FEATURES], capture_output=True, text=True, check=True)
    held = _run(FEATURES)
    assert held.returncode == 0, held.stderr
    assert held.stdout.split() == ["False", plain.stdout.split()[1]]  # AVX2 as the CPU has it


def test_a_real_fault_still_reaches_faulthandler():
    crashed = _run("import ctypes; ctypes.string_at(0)", "-X", "faulthandler")
    assert crashed.returncode == -11
    assert "Fatal Python error: Segmentation fault" in crashed.stderr
