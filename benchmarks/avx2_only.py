"""Run a command as on an AVX2-only x86-64 CPU, every library of it included: ONNX Runtime too.

Run: ``python -m benchmarks.avx2_only [--check] [--] COMMAND...``, e.g.
``python -m benchmarks.avx2_only python -m benchmarks.hybrid --repeats 10 --busy 1``.

``ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2`` hold torch and oneDNN to AVX2 on a CPU with
AVX-512, but ONNX Runtime, which runs the default networks, has no such switch: its kernels
(MLAS) ask the CPU itself. This asks Linux to make the CPUID instruction fault (CPUID faulting,
``arch_prctl(ARCH_SET_CPUID)``, on CPUs and kernels that have it: the ``cpuid_fault`` flag) and
answers it from a small preloaded library (``benchmarks/avx2_only.c``, built here with the C
compiler on first use) with the real CPU's answer less AVX-512, AMX, AVX-VNNI and the other
extensions an AMD EPYC of the Zen 2 generation lacks. ONNX Runtime, oneDNN, torch and numpy then
all pick their AVX2 kernels, and child processes (workers, ``--busy``) inherit it. What it does
not change: the core, its clock, caches and memory stay this machine's, so the figures are those
of an AVX2 instruction set on this core, not of another CPU.

``--check`` prints what torch, numpy and ONNX Runtime's threads see under it, and exits.
Linux only; x86-64 only.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

SOURCE = Path(__file__).with_suffix(".c")

CHECK = """
import numpy as np, torch
from numpy._core._multiarray_umath import __cpu_features__ as f
wide = {k: v for k, v in torch.cpu.get_capabilities().items() if "512" in k or "amx" in k}
print("torch capability:", torch.backends.cpu.get_cpu_capability())
print("torch's AVX-512 and AMX features:", wide)
print("numpy AVX512F:", f.get("AVX512F"), "AVX2:", f.get("AVX2"))
"""


def cache_dir() -> Path:
    root = os.environ.get("UPRIGHTNET_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "uprightnet"
    )
    return Path(root)


def build() -> Path:
    """The preloaded library, built from :data:`SOURCE` once per version of it."""
    text = SOURCE.read_bytes()
    out = cache_dir() / f"avx2_only-{hashlib.sha256(text).hexdigest()[:12]}.so"
    if out.exists():
        return out
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise SystemExit("avx2_only: no C compiler (cc or gcc) to build benchmarks/avx2_only.c")
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        part = Path(tmp) / out.name
        subprocess.run(
            [compiler, "-O2", "-shared", "-fPIC", "-o", str(part), str(SOURCE), "-ldl"], check=True
        )
        os.replace(part, out)  # atomic: a concurrent build never sees half a library
    return out


def _has_cpuid_faulting() -> bool:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            return any(line.startswith("flags") and "cpuid_fault" in line.split() for line in f)
    except OSError:
        return False


def environment(library: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["LD_PRELOAD"] = " ".join(p for p in (str(library), env.get("LD_PRELOAD", "")) if p)
    return env


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="print what torch and numpy see, then exit")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="the command to run")
    args = parser.parse_args(argv)
    if not sys.platform.startswith("linux"):
        raise SystemExit("avx2_only: Linux only (CPUID faulting)")
    if not _has_cpuid_faulting():
        raise SystemExit("avx2_only: this CPU or kernel has no CPUID faulting (no cpuid_fault flag)")
    command = [c for c in args.command if c != "--"] if args.command[:1] == ["--"] else args.command
    if args.check:
        command = [sys.executable, "-c", CHECK]
    if not command:
        parser.error("a command to run, or --check")
    env = environment(build())
    return subprocess.run(command, env=env, check=False).returncode


if __name__ == "__main__":
    sys.exit(main())
