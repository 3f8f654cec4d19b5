"""Many photos into Parquet, resumable, on this machine's cores or a Ray cluster.

Input (:func:`read_jobs`): a folder (walked for images as ``predict`` walks it), a glob, a text file
of paths (one a line; ``#`` comments; relative paths from the file's folder), or a Parquet or CSV
table with a ``path`` column and optionally ``focal_px``, ``fov_deg`` or ``K`` (nine numbers,
row-major; in a CSV as JSON) per photo, which override the run's ``--focal-px`` / ``--fov-deg``.

Output: ``OUT_DIR/part-*.parquet``, one file a batch of :attr:`BatchConfig.batch_size` photos,
each row the fields of ``predict --json`` (:meth:`uprightnet.inference.Estimate.to_json`) with
the photo's ``path`` (absolute), ``size`` and ``mtime_ns``, and ``error`` (null, or why the photo
could not be estimated: such a row has no estimate, and no photo is ever left out). Each part is
written to a temporary name and renamed, so a part on disk is whole. :func:`read_results` reads
them back, one row a photo (the latest where a changed photo was estimated again), sorted by path.

Resume: a run first reads the ``path``, ``size`` and ``mtime_ns`` of every part already in
``OUT_DIR`` and skips the photos found there unchanged; a run killed (even by SIGKILL) loses at
most the batch each worker had in hand.

Engines (:attr:`BatchConfig.engine`): ``local`` runs :meth:`~uprightnet.inference.Estimator.estimate_iter`
in worker processes of one thread each (as ``predict``); ``ray`` maps Ray Data batches over an
actor pool, one actor (one thread, the networks loaded once) a worker, each writing its own parts
(``ray.init(address=...)`` joins a running cluster; ``OUT_DIR`` must then be a folder every node
sees). Both run :meth:`~uprightnet.inference.Estimator.estimate`: the same answers as ``predict``.
Needs ``pyarrow`` (the ``batch`` extra) and, for ``ray``, Ray Data (the ``ray`` extra).
"""

from __future__ import annotations

from uprightnet.lazy import lazy_getattr

_EXPORTS = {
    **{n: "uprightnet.batch.config" for n in ("ENGINES", "BatchConfig", "BatchError")},
    **{
        n: "uprightnet.batch.engine"
        for n in ("BatchReport", "Job", "jobs_of", "read_jobs", "read_results", "run_batch", "schema")
    },
}
"""Public name -> its module (loaded on first use: the command line reads the config alone)."""

__all__ = sorted(_EXPORTS)


__getattr__ = lazy_getattr("uprightnet.batch", _EXPORTS, globals())
