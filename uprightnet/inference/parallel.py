"""Many photos on several cores: worker processes, each running :meth:`Estimator.estimate` on one
thread.

On a small CPU one process with torch's threads keeps the cores only partly busy: the line
segments and the line fit run on one thread, and the networks' small inputs split poorly across
threads. Two processes of one thread each estimated about 1.5 times as many photos a second as
one process of two threads on our 2-core host (``python -m benchmarks.hybrid``). The workers are
forked from the calling process once its networks are loaded, so they share its weights (copy on
write) and start at once. Where ``fork`` is not available (macOS and Windows start processes by
``spawn``, which would load every network again in each worker), or the networks run on a GPU,
:meth:`Estimator.estimate_iter` runs in one process instead. Every estimate is still
:meth:`Estimator.estimate`: the same path as one photo at a time. A worker sets torch to one
thread before its first operation (and ONNX Runtime's batches to one thread,
:func:`uprightnet.inference.graphs.split_batches`), finds a photo's segments in turn rather than
in a thread beside the networks (``Estimator.lines_beside_networks``: the other workers keep the
cores busy), and leaves OpenCV's threads alone (``cv2.setNumThreads`` in a forked worker hangs).

Ctrl-C belongs to the calling process: the workers are forked with SIGINT held and then ignore
it, so a Ctrl-C (which a terminal sends to the whole process group) never lands in a worker in
the middle of the pool's queues (that could leave the pool waiting for ever). The caller's
``KeyboardInterrupt`` closes the generator: the photos not yet handed to a worker are dropped,
those already queued are skipped (a shared stop flag), and each worker ends after the photo in
hand. Only a window of ``2 * workers`` photos is ever submitted, so a long list is read as it
goes.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections import deque
from collections.abc import Generator, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, Protocol

from uprightnet.data.images import ImageError

if TYPE_CHECKING:
    from uprightnet.inference.images import ImageLike
    from uprightnet.inference.result import Estimate

__all__ = ["can_fork", "estimate_in_processes", "usable_cores"]


class Estimates(Protocol):
    """What the workers need of an estimator (:class:`~uprightnet.inference.Estimator` is one;
    this module sits below it and names only this)."""

    lines_beside_networks: bool

    def load_networks(self, return_maps: bool = False) -> None: ...

    def estimate(
        self,
        image: ImageLike,
        K: Any = None,
        focal_px: float | None = None,
        fov_deg: float | None = None,
        return_maps: bool = False,
    ) -> Estimate: ...


_FORKED: dict[str, Any] = {}  # the estimator the workers inherit (set in the parent before forking)


def can_fork() -> bool:
    """Whether worker processes can be forked here (Linux; not macOS or Windows)."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def usable_cores() -> int:
    """The cores this process may run on (its affinity where the platform tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on macOS or Windows
        return max(1, os.cpu_count() or 1)


@contextmanager
def _sigint_held() -> Iterator[None]:
    """SIGINT blocked in this thread meanwhile: a process forked here starts with it held, and one
    that arrives meanwhile reaches this process when the block ends, not lost."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _worker_start() -> None:
    """A worker's first step: Ctrl-C is left to the parent, torch and ONNX Runtime on one thread."""
    from uprightnet.inference.graphs import split_batches
    from uprightnet.lazy import torch_loaded

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # held since the fork; now ignored
    torch = torch_loaded()  # where every network is a graph, torch is not loaded: nothing to set
    if torch is not None:
        torch.set_num_threads(1)  # before any torch operation: the parent's threads are not here
    split_batches(False)  # a core each: half a batch in a second thread would only take turns
    _FORKED["estimator"].lines_beside_networks = False  # likewise LSD in a thread of its own


def _estimate(job: tuple[Any, dict[str, Any]]) -> Estimate | Exception | None:
    image, kwargs = job
    if _FORKED["stop"].is_set():
        return None  # the caller has stopped (Ctrl-C, an early close): skipped, never read
    try:
        return _FORKED["estimator"].estimate(image, **kwargs)  # type: ignore[no-any-return]
    except (ImageError, ValueError) as error:
        return error


def _answer(future: Future[Estimate | Exception | None]) -> Estimate | Exception:
    answer = future.result()
    assert answer is not None  # skipped only once the stop flag is set, in the generator's end
    return answer


def estimate_in_processes(
    estimator: Estimates, images: Iterable[ImageLike], workers: int, **kwargs: Any
) -> Generator[Estimate | Exception, None, None]:
    """``estimator.estimate`` (:meth:`Estimator.estimate`) of each image (``kwargs``: its ``K``,
    ``focal_px``, ``fov_deg``, ``return_maps``) in ``workers`` forked processes of one thread
    each; yields, in order, an :class:`Estimate` or the :class:`ImageError` / ``ValueError`` of an
    image that could not be used. Needs :func:`can_fork`."""
    if not can_fork():
        raise RuntimeError("worker processes need fork (Linux); use Estimator.estimate_iter")
    estimator.load_networks(return_maps=bool(kwargs.get("return_maps")))  # loaded once, shared
    context = multiprocessing.get_context("fork")
    _FORKED.update(estimator=estimator, stop=context.Event())
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_start)
    pending: deque[Future[Estimate | Exception | None]] = deque()
    try:
        for image in images:
            with _sigint_held():  # a submit may fork the workers (all of them at the first, by fork)
                pending.append(pool.submit(_estimate, (image, kwargs)))
            if len(pending) >= 2 * workers:
                yield _answer(pending.popleft())
        while pending:
            yield _answer(pending.popleft())
    finally:
        _FORKED["stop"].set()  # whatever is still queued is skipped
        pool.shutdown(wait=True, cancel_futures=True)
        _FORKED.clear()
