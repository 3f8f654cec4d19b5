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
:func:`uprightnet.inference.runtime.split_batches`), and leaves OpenCV's threads alone
(``cv2.setNumThreads`` in a forked worker hangs).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Generator, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import TYPE_CHECKING, Any

from uprightnet.data.images import ImageError

if TYPE_CHECKING:
    from uprightnet.inference.estimator import Estimator
    from uprightnet.inference.images import ImageLike
    from uprightnet.inference.result import Estimate

__all__ = ["can_fork", "estimate_in_processes", "usable_cores"]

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


def _one_thread() -> None:
    import torch

    from uprightnet.inference.runtime import split_batches

    torch.set_num_threads(1)  # before any torch operation: the parent's threads are not here
    split_batches(False)  # a core each: half a batch in a second thread would only take turns


def _estimate(job: tuple[Any, dict[str, Any]]) -> Estimate | Exception:
    image, kwargs = job
    try:
        return _FORKED["estimator"].estimate(image, **kwargs)  # type: ignore[no-any-return]
    except (ImageError, ValueError) as error:
        return error


def estimate_in_processes(
    estimator: Estimator, images: Iterable[ImageLike], workers: int, **kwargs: Any
) -> Generator[Estimate | Exception, None, None]:
    """:meth:`Estimator.estimate` of each image (``kwargs``: its ``K``, ``focal_px``, ``fov_deg``,
    ``return_maps``) in ``workers`` forked processes of one thread each; yields, in order, an
    :class:`Estimate` or the :class:`ImageError` / ``ValueError`` of an image that could not be
    used. Needs :func:`can_fork`."""
    if not can_fork():
        raise RuntimeError("worker processes need fork (Linux); use Estimator.estimate_iter")
    estimator.load_networks(return_maps=bool(kwargs.get("return_maps")))  # loaded once, shared
    _FORKED["estimator"] = estimator
    context = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_one_thread)
    try:
        yield from pool.map(_estimate, ((image, kwargs) for image in images))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _FORKED.clear()
