"""Writing a synthetic dataset to disk: parallel, resumable, never leaving half-written samples.

Layout of ``DIR`` (the manifest format of :mod:`uprightnet.data.manifest`)::

    DIR/synth.json           the seed and the full generator config (a resumed run must match it)
    DIR/images/000123.png    RGB (or .jpg)
    DIR/normals/000123.npy   float16 (H, W, 3) camera-frame normals, zero off the mask
    DIR/depth/000123.npy     float16 (H, W) metres, with ``write_depth``
    DIR/meta/000123.json     the sample's manifest entry, written last: its presence marks it done
    DIR/manifest.json        all finished entries, written at the end (and on resume)

Every file is written under a temporary name and renamed into place, so an interrupted run leaves
no partial sample; running the same command again renders only what is missing.
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import os
import queue
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uprightnet.data.manifest import CONVENTION, Entry, pitch_roll_deg, write_json_atomic, write_manifest
from uprightnet.data.synthetic.config import SynthConfig
from uprightnet.io import atomic_write

log = logging.getLogger(__name__)


class DatasetMismatchError(ValueError):
    """The folder already holds a dataset made with another seed or configuration."""


@dataclass
class WriteReport:
    written: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)


def sample_id(index: int) -> str:
    return f"{index:06d}"


def write_sample(out: Path, config: SynthConfig, seed: int, index: int) -> Entry:
    """Render sample ``index`` and write its files into ``out``; returns its manifest entry."""
    from PIL import Image

    from uprightnet.data.synthetic.sample import render_sample

    sample = render_sample(config, seed, index)
    sid = sample_id(index)
    ext = "jpg" if config.image_format == "jpg" else "png"
    image_rel, normals_rel = f"images/{sid}.{ext}", f"normals/{sid}.npy"
    atomic_write(
        out / image_rel,
        lambda p: Image.fromarray(sample.image).save(
            p, format="JPEG" if ext == "jpg" else "PNG", **({"quality": 95} if ext == "jpg" else {})
        ),
    )
    atomic_write(out / normals_rel, lambda p: np.save(p, sample.normals.astype(np.float16)))
    depth_rel = None
    if config.write_depth:
        depth_rel = f"depth/{sid}.npy"
        atomic_write(out / depth_rel, lambda p: np.save(p, sample.depth.astype(np.float16)))
    pitch, roll = pitch_roll_deg(sample.up)
    entry = Entry(
        id=sid,
        image=image_rel,
        width=config.width,
        height=config.height,
        K=sample.K,
        up=sample.up,
        pitch_deg=pitch,
        roll_deg=roll,
        indoor=config.scene == "rooms",
        normals=normals_rel,
        depth=depth_rel,
        params={"seed": seed, "index": index, **sample.params},
    )
    write_json_atomic(out / "meta" / f"{sid}.json", entry.to_json())
    return entry


def _header(config: SynthConfig, seed: int) -> dict:
    what = "indoor rooms" if config.scene == "rooms" else "streets"
    return {
        "name": f"uprightnet-synthetic-{config.scene}",
        "source": f"uprightnet procedural {what}, path-traced (embree + numpy) and denoised (OIDN)",
        "license": "generated data; the poster photographs come from scikit-image's data module",
        "convention": CONVENTION,
        "seed": seed,
        "config": asdict(config),
    }


def _worker_init(ready: Any = None) -> None:
    # Ctrl-C is the parent's to handle (it stops the pool); a worker whose parent was killed
    # ends quietly on the broken pipe instead of printing a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    if sys.platform.startswith("linux"):  # die with the parent, whatever killed it
        import ctypes

        try:
            ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except OSError:  # pragma: no cover (no glibc)
            pass
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass
    if ready is not None:
        ready.put(os.getpid())


_WORKER_START_S = 300.0  # at most this long for a worker to start (import the renderer)


@contextmanager
def _sigint_held() -> Iterator[Callable[[], None]]:
    """Hold Ctrl-C back while the pool starts; the callable yielded lets it through again.

    The forkserver and the workers inherit the blocked signal, so one given while they import the
    renderer cannot print their tracebacks; they ignore it from then on (the forkserver by itself,
    the workers in :func:`_worker_init`). In the parent a Ctrl-C caught meanwhile by another
    thread (torch's) is kept and raised on release, inside the pool's ``with`` once every worker
    has started, so it stops the pool. The resource tracker is started first, as starting it
    unblocks the signal in the caller.
    """
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield lambda: None  # pragma: no cover (Windows, or a pool started off the main thread)
        return
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    previous = signal.default_int_handler if previous is None else previous
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    released = False

    def release() -> None:
        nonlocal released
        if released:
            return
        released = True
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # a pending one is caught now
        signal.signal(signal.SIGINT, previous)
        if caught:
            raise KeyboardInterrupt

    try:
        yield release
    finally:
        release()


def _work(job: tuple[str, SynthConfig, int, int]) -> tuple[int, str | None]:
    out, config, seed, index = job
    try:
        write_sample(Path(out), config, seed, index)
        return index, None
    except Exception as error:  # a failed sample is reported; the batch goes on
        return index, f"{type(error).__name__}: {error}"


def write_dataset(
    out: str | Path,
    config: SynthConfig,
    count: int,
    seed: int,
    workers: int = 1,
    progress: Callable[[Iterator, int], Iterator] | None = None,
    force: bool = False,
) -> WriteReport:
    """Write samples ``0 .. count-1`` of the dataset ``(config, seed)`` into ``out`` (resumable).
    A folder that holds other files but no earlier output of this function is refused (a folder
    of someone's photos) unless ``force``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{out} exists and is not a folder")
    if not force and out.is_dir() and not (out / "synth.json").exists() and any(out.iterdir()):
        raise DatasetMismatchError(
            f"{out} holds other files and no synth output (synth.json): give an empty or new folder "
            "(or --force to write beside them)"
        )
    for sub in ("images", "normals", "meta") + (("depth",) if config.write_depth else ()):
        (out / sub).mkdir(parents=True, exist_ok=True)
    header = _header(config, seed)
    spec_path = out / "synth.json"
    spec = {"seed": seed, "config": header["config"]}
    if spec_path.exists():
        previous = json.loads(spec_path.read_text())
        if isinstance(previous.get("config"), dict):  # written before streets existed: rooms
            previous["config"].setdefault("scene", "rooms")
        if previous != json.loads(json.dumps(spec)):
            raise DatasetMismatchError(
                f"{out} holds a dataset made with another seed or configuration (see {spec_path}); "
                "use another folder"
            )
    else:
        write_json_atomic(spec_path, spec)
    report = WriteReport()
    todo = []
    for i in range(count):
        if (out / "meta" / f"{sample_id(i)}.json").exists():
            report.skipped.append(i)
        else:
            todo.append(i)
    jobs = [(str(out), config, seed, i) for i in todo]
    if workers > 1 and len(jobs) > 1:
        # not "fork": the renderer's thread pools (Embree, OIDN) do not survive a fork
        method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(method)
        if method == "forkserver":
            ctx.set_forkserver_preload(["uprightnet.data.synthetic.sample"])
        ready = ctx.Queue()
        with _sigint_held() as release, ctx.Pool(workers, _worker_init, (ready,)) as pool:
            try:  # every worker up: a Ctrl-C from now on cannot catch one starting
                for _ in range(workers):
                    ready.get(timeout=_WORKER_START_S)
            except queue.Empty:  # pragma: no cover (a worker that slow still joins the pool)
                pass
            release()
            results: Iterator = pool.imap_unordered(_work, jobs)
            for index, error in progress(results, len(jobs)) if progress else results:
                _record(report, index, error)
    else:
        results = map(_work, jobs)
        for index, error in progress(results, len(jobs)) if progress else results:
            _record(report, index, error)
    entries = []
    for i in range(count):
        meta = out / "meta" / f"{sample_id(i)}.json"
        if meta.exists():
            entries.append(Entry.from_json(json.loads(meta.read_text())))
    write_manifest(out, header, entries)
    return report


def _record(report: WriteReport, index: int, error: str | None) -> None:
    if error is None:
        report.written.append(index)
    else:
        report.failed[index] = error
        log.error("sample %d failed: %s", index, error)
