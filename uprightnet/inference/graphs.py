"""Whole networks on ONNX Runtime, without torch: the default estimate's networks as two graphs.

Where the networks run in float32 on the CPU (:attr:`EstimatorConfig.runtime` ``auto`` or
``onnx``, and :func:`uprightnet.precision.float32_on_cpu`), the up-vector network's whole forward
pass (image in ``[0, 1]`` -> unit up vectors) and the quarter-turn classifier's (squares ->
logits) each run as one ONNX graph (:class:`Graph`). A graph is exported once with torch from
the checkpoint, for one input size (its padding and pooling are traced for that size), checked
against torch on two inputs (within :data:`TOLERANCE`; a network whose graph differs, or one
that takes ``K``, is marked as having none and runs in torch), and kept in
``cache_dir()/graphs``, named by a digest of the checkpoint file, of the code that builds
networks (``uprightnet/models``), of the role and of the size. A later process loads the graph
and never imports torch: importing it is 1.6 s of the 2.9 s a cold ``uprightnet predict`` took.

Sessions run ``threads`` intra-op threads that never spin while they wait (a busy machine loses
nothing to them); a batch of two or more runs as two halves at once, one in a second thread
(:class:`ProcessThread`), except in a worker process that has one core to itself
(:func:`split_batches`). Torch's side of the exports is :mod:`uprightnet.inference.runtime`.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

__all__ = [
    "GRAPH_VERSION",
    "Graph",
    "ProcessThread",
    "cache_dir",
    "graph_path",
    "load_graph",
    "onnx_available",
    "onnxruntime_available",
    "split_batches",
]

log = logging.getLogger(__name__)
T = TypeVar("T")

Role = Literal["up", "turns"]
GRAPH_VERSION = 2
"""Bumped when what a graph computes changes (its inputs, outputs or export)."""
TOLERANCE = 1e-4
"""The largest difference from torch's outputs on the export's check for a graph to be used."""
_MODELS_DIR = Path(__file__).resolve().parent.parent / "models"


def onnxruntime_available() -> bool:
    """Whether ONNX Runtime is installed (it runs graphs; exporting one needs ``onnx`` too)."""
    import importlib.util

    return importlib.util.find_spec("onnxruntime") is not None


def onnx_available() -> bool:
    """Whether ONNX Runtime and the ``onnx`` package (which torch's exporter needs) are installed.

    ``onnx`` is only looked for, not imported (importing it takes 0.7 s, and a graph already in
    the cache never needs it): the exporter imports it when it runs."""
    import importlib.util

    return onnxruntime_available() and importlib.util.find_spec("onnx") is not None


def cache_dir() -> Path:
    """Where exported graphs and encoders are kept: ``$UPRIGHTNET_CACHE``, else
    ``$XDG_CACHE_HOME/uprightnet``, else ``~/.cache/uprightnet``."""
    if os.environ.get("UPRIGHTNET_CACHE"):
        return Path(os.environ["UPRIGHTNET_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "uprightnet"


@functools.cache
def _code_digest() -> str:
    """A digest of the source of ``uprightnet/models`` (what builds the networks that are exported)."""
    h = hashlib.sha256()
    for path in sorted(_MODELS_DIR.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


@functools.cache
def _file_digest(path: Path, size: int, mtime_ns: int) -> str:
    """A digest of the file's bytes (kept per size and modification time: read once a process)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def graph_path(checkpoint: Path, role: Role, size: tuple[int, int]) -> Path:
    """Where the graph of ``checkpoint``'s network in ``role`` for inputs of ``size = (W, H)``
    is kept (a ``.none`` file beside it marks a network that has none)."""
    stat = checkpoint.stat()
    h = hashlib.sha256(f"v{GRAPH_VERSION}|{role}|{size[0]}x{size[1]}|".encode())
    h.update(_file_digest(checkpoint.resolve(), stat.st_size, stat.st_mtime_ns).encode())
    h.update(_code_digest().encode())
    return cache_dir() / "graphs" / f"{role}-{size[0]}x{size[1]}-{h.hexdigest()[:24]}.onnx"


class ProcessThread:
    """One helper thread of this process's own, made on first use, and made again in a process
    forked from this one (a pool inherited across a fork has no thread behind it)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._pool: tuple[int, ThreadPoolExecutor] | None = None  # (its process, the pool)

    def submit(self, fn: Callable[..., T], *args: Any) -> Future[T]:
        """``fn(*args)`` on the thread."""
        if self._pool is None or self._pool[0] != os.getpid():
            self._pool = (os.getpid(), ThreadPoolExecutor(1, thread_name_prefix=self.name))
        return self._pool[1].submit(fn, *args)


_SPLIT = {"on": True}


def split_batches(on: bool) -> None:
    """Whether this process's sessions run a batch as two halves in two threads (on by default;
    off in a worker process that has one core to itself)."""
    _SPLIT["on"] = on


def session(data: bytes, threads: int) -> Any:
    """An ONNX Runtime CPU session of the model ``data`` on ``threads`` intra-op threads that
    never spin while they wait."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    options.log_severity_level = 3
    return ort.InferenceSession(data, options, providers=["CPUExecutionProvider"])


class Batched:
    """A session's run on a batch: ``(B, ...)`` float32 input ``x`` -> its outputs, a batch of
    two or more as two halves at once (see the module)."""

    def __init__(self, data: bytes, threads: int = 1) -> None:
        self.session = session(data, threads)
        self.outputs = [o.name for o in self.session.get_outputs()]
        self._helper = ProcessThread("uprightnet-onnx")

    def run(self, array: np.ndarray) -> list[np.ndarray]:
        array = np.ascontiguousarray(array, dtype=np.float32)
        if len(array) < 2 or not _SPLIT["on"]:
            return self._run(array)
        half = (len(array) + 1) // 2
        other = self._helper.submit(self._run, array[half:])
        first = self._run(array[:half])
        return [np.concatenate(p) for p in zip(first, other.result(), strict=True)]

    def _run(self, array: np.ndarray) -> list[np.ndarray]:
        return self.session.run(self.outputs, {"x": array})  # type: ignore[no-any-return]


class Graph(Batched):
    """One network's whole forward pass for inputs of one size: ``(B, 3, H, W)`` float32 RGB in
    ``[0, 1]`` -> ``{"up": (B, 3)}`` (an up-vector network; unit vectors, float64; with ``"sigma":
    (B, 2)``, the pitch and roll standard deviations in radians, for one that gives them) or
    ``{"logits": (B, 4)}`` (a quarter-turn classifier), as torch computes them."""

    def __init__(self, data: bytes, size: tuple[int, int], threads: int = 1) -> None:
        super().__init__(data, threads)
        self.size = size

    def __call__(self, x: np.ndarray) -> dict[str, np.ndarray]:
        if x.ndim != 4 or (x.shape[-1], x.shape[-2]) != self.size:
            raise ValueError(f"this graph takes (B, 3, {self.size[1]}, {self.size[0]}), got {x.shape}")
        out = dict(zip(self.outputs, self.run(x), strict=True))
        if "up" in out:
            up = out["up"].astype(np.float64)
            out["up"] = up / np.linalg.norm(up, axis=-1, keepdims=True)
        if "sigma" in out:
            out["sigma"] = out["sigma"].astype(np.float64)
        return out


Export = Callable[[Path, Role, tuple[int, int]], bytes | None]


def load_graph(
    checkpoint: Path, role: Role, size: tuple[int, int], threads: int = 1, export: Export | None = None
) -> Graph | None:
    """The graph of ``checkpoint``'s network in ``role`` for inputs of ``size = (W, H)``: from the
    cache, else made by ``export`` (torch's: :func:`uprightnet.inference.runtime.export_graph`)
    and cached; ``None`` for a network that has none, where ONNX Runtime (or, to export, ``onnx``)
    is missing, or where the graph is not cached and no ``export`` is given."""
    if not onnxruntime_available():
        return None
    path = graph_path(checkpoint, role, size)
    none = path.with_suffix(".none")
    if none.exists():
        return None
    try:
        data: bytes | None = path.read_bytes()
    except OSError:
        data = None
    if data is not None:
        try:
            return Graph(data, size, threads)
        except Exception as error:  # a damaged file (a full disk, say): made again below
            log.warning("the cached graph %s cannot be read (%s): exporting it again", path, error)
    if export is None or not onnx_available():
        return None
    from uprightnet.io import atomic_write

    exported = export(checkpoint, role, size)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if exported is None:
            atomic_write(none, lambda tmp: tmp.write_bytes(b""))
        else:
            blob = exported
            atomic_write(path, lambda tmp: tmp.write_bytes(blob))
    except OSError as error:  # a read-only home: export again next time
        log.debug("could not cache the graph at %s: %s", path, error)
    return None if exported is None else Graph(exported, size, threads)
