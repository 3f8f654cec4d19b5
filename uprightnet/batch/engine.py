"""The batch itself: inputs, Parquet parts, resume, the engines (:mod:`uprightnet.batch`)."""

from __future__ import annotations

import csv
import glob
import itertools
import json
import math
import os
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uprightnet.batch.config import BatchConfig, BatchError
from uprightnet.inference import Estimate, Estimator, EstimatorConfig
from uprightnet.io import atomic_write, image_files

__all__ = ["BatchReport", "Job", "jobs_of", "read_jobs", "read_results", "run_batch"]


@dataclass(frozen=True)
class Job:
    """One photo to estimate, with what the input said of its camera."""

    path: str  # absolute
    size: int  # bytes; -1 where the file cannot be read
    mtime_ns: int
    focal_px: float | None = None
    fov_deg: float | None = None
    K: tuple[float, ...] | None = None  # nine numbers, row-major

    @property
    def key(self) -> tuple[str, int, int]:
        return (self.path, self.size, self.mtime_ns)


@dataclass
class BatchReport:
    """What a run did."""

    total: int  # photos in the input
    skipped: int  # found done in OUT_DIR
    estimated: int = 0
    errors: int = 0
    parts: list[str] = field(default_factory=list)
    seconds: float = 0.0


def _job(path: str | Path, row: dict[str, Any] | None = None) -> Job:
    p = os.path.abspath(path)
    try:
        stat = os.stat(p)
        size, mtime = stat.st_size, stat.st_mtime_ns
    except OSError:
        size, mtime = -1, 0
    row = row or {}

    def number(name: str) -> float | None:
        value = row.get(name)
        if value is None or value == "" or (isinstance(value, float) and math.isnan(value)):
            return None
        return float(value)

    K = row.get("K")
    if isinstance(K, str):
        K = json.loads(K) if K.strip() else None
    if K is not None:
        K = tuple(float(v) for v in np.asarray(K, dtype=np.float64).reshape(-1))
        if len(K) != 9:
            raise BatchError(f"{path}: K must have nine numbers, got {len(K)}")
    return Job(p, size, mtime, number("focal_px"), number("fov_deg"), K)


def read_jobs(source: str | Path) -> list[Job]:
    """The photos of an input (the module's docstring), in its order, each once."""
    text = str(source)
    path = Path(text)
    jobs: list[Job]
    if path.is_dir():
        jobs = [_job(p) for p in image_files([path])]
    elif any(c in text for c in "*?[") and not path.exists():
        jobs = [_job(p) for p in sorted(glob.glob(text, recursive=True)) if Path(p).is_file()]
    elif path.suffix.lower() == ".parquet":
        jobs = _table_jobs(_parquet_rows(path), path.parent)
    elif path.suffix.lower() == ".csv":
        with open(path, newline="", encoding="utf-8") as handle:
            jobs = _table_jobs(list(csv.DictReader(handle)), path.parent)
    elif path.suffix.lower() in (".txt", ".lst", ".list"):
        lines = [line.strip() for line in path.read_text(encoding="utf-8").splitlines()]
        jobs = [_job(path.parent / line) for line in lines if line and not line.startswith("#")]
    elif path.is_file():
        jobs = [_job(path)]
    else:
        raise BatchError(f"{source}: no such file, folder or pattern")
    first: dict[str, Job] = {}
    for job in jobs:
        first.setdefault(job.path, job)  # a photo listed twice is estimated once
    if not first:
        raise BatchError(f"{source}: no photos found")
    return list(first.values())


def _parquet_rows(path: Path) -> list[dict[str, Any]]:
    pq = _pyarrow_parquet()
    try:
        return pq.read_table(path).to_pylist()  # type: ignore[no-any-return]
    except Exception as error:  # pyarrow raises several kinds for a bad file
        raise BatchError(f"{path}: not a Parquet table ({type(error).__name__})") from None


def _table_jobs(rows: list[dict[str, Any]], folder: Path) -> list[Job]:
    if rows and "path" not in rows[0]:
        raise BatchError(f"the input table needs a 'path' column (it has {', '.join(rows[0])})")
    return [_job(folder / str(r["path"]), r) for r in rows if r.get("path")]


def _pyarrow() -> Any:
    try:
        import pyarrow
    except ImportError:  # pragma: no cover - the extra is missing
        raise BatchError('predict-batch needs pyarrow: pip install "uprightnet[batch]"') from None
    return pyarrow


def _pyarrow_parquet() -> Any:
    _pyarrow()
    import pyarrow.parquet as pq

    return pq


def schema() -> Any:
    """The Parquet schema of a part: ``predict --json``'s fields, the file's identity, ``error``."""
    pa = _pyarrow()
    floats = pa.list_(pa.float64())
    return pa.schema(
        [
            ("path", pa.string()),
            ("size", pa.int64()),
            ("mtime_ns", pa.int64()),
            ("error", pa.string()),
            ("image", pa.string()),
            ("pitch_deg", pa.float64()),
            ("roll_deg", pa.float64()),
            ("up", floats),
            ("horizon", floats),
            ("vertical_vp", floats),
            ("focal_px", pa.float64()),
            ("focal_source", pa.string()),
            ("fov_deg", pa.float64()),
            ("sigma_fov_deg", pa.float64()),
            ("sigma_deg", floats),
            ("network_sigma_deg", floats),
            ("weak", pa.bool_()),
            ("reason", pa.string()),
            ("method", pa.string()),
            ("n_vertical", pa.int64()),
            ("n_vanishing", pa.int64()),
            ("turned", pa.int64()),
            ("turn_probabilities", floats),
            ("orientation_doubt", pa.bool_()),
            ("exif_orientation", pa.int64()),
            ("width", pa.int64()),
            ("height", pa.int64()),
        ]
    )


def result_row(job: Job, result: Estimate | Exception) -> dict[str, Any]:
    """A part's row for one photo: its estimate's ``to_json`` or its error."""
    row: dict[str, Any] = {"path": job.path, "size": job.size, "mtime_ns": job.mtime_ns}
    if isinstance(result, Exception):
        return row | {"error": str(result) or type(result).__name__, "image": job.path}
    return row | {"error": None} | result.to_json()


def write_part(out_dir: Path, rows: list[dict[str, Any]]) -> str:
    """Write ``rows`` as one part (atomically); returns its file name."""
    pa, pq = _pyarrow(), _pyarrow_parquet()
    names = schema().names
    table = pa.Table.from_pylist([{k: r.get(k) for k in names} for r in rows], schema=schema())
    name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
    atomic_write(out_dir / name, lambda tmp: pq.write_table(table, tmp))
    return name


def _parts(out_dir: Path) -> list[Path]:
    return sorted(out_dir.glob("part-*.parquet"))


def done_keys(out_dir: Path) -> set[tuple[str, int, int]]:
    """``(path, size, mtime_ns)`` of every photo in ``out_dir``'s parts."""
    pq = _pyarrow_parquet()
    keys: set[tuple[str, int, int]] = set()
    for part in _parts(out_dir):
        table = pq.read_table(part, columns=["path", "size", "mtime_ns"]).to_pydict()
        keys.update(zip(table["path"], table["size"], table["mtime_ns"], strict=True))
    return keys


def read_results(out_dir: str | Path) -> Any:
    """Every photo's row of ``out_dir`` (a ``pyarrow.Table``): the latest part's where a photo
    was estimated again, sorted by path."""
    pa, pq = _pyarrow(), _pyarrow_parquet()
    parts = _parts(Path(out_dir))
    if not parts:
        return schema().empty_table()
    latest: dict[str, dict[str, Any]] = {}
    for part in parts:  # in the order written (the names start with the time)
        for row in pq.read_table(part).to_pylist():
            latest[row["path"]] = row
    return pa.Table.from_pylist([latest[p] for p in sorted(latest)], schema=schema())


def _intrinsics(job: Job, config: BatchConfig) -> dict[str, Any]:
    if job.K is not None:
        return {"K": np.asarray(job.K, dtype=np.float64).reshape(3, 3)}
    if job.focal_px is not None or job.fov_deg is not None:
        return {"focal_px": job.focal_px, "fov_deg": job.fov_deg}
    return {"focal_px": config.focal_px, "fov_deg": config.fov_deg}


def _rows(
    estimator: Estimator, jobs: list[Job], config: BatchConfig, workers: int
) -> Iterator[dict[str, Any]]:
    """Each job's row (:func:`result_row`), in order, through
    :meth:`~uprightnet.inference.Estimator.estimate_iter`: one call for each run of consecutive
    jobs that give their camera alike (it takes one ``K``, focal length or field of view)."""
    for _, run in itertools.groupby(jobs, key=lambda j: (j.K, j.focal_px, j.fov_deg)):
        group = list(run)
        options = _intrinsics(group[0], config)
        results = estimator.estimate_iter([j.path for j in group], workers=workers, **options)
        try:
            for job, result in zip(group, results, strict=True):
                yield result_row(job, result)
        finally:
            results.close()


def run_batch(
    source: str | Path | list[Job],
    out_dir: str | Path,
    estimator: Estimator | None = None,
    config: BatchConfig | None = None,
    progress: Callable[[int], None] | None = None,
) -> BatchReport:
    """Estimate every photo of ``source`` not already in ``out_dir`` into Parquet parts (the
    module's docstring). ``progress`` is called with the photos each part holds."""
    config = config or BatchConfig()
    start = time.perf_counter()
    jobs = source if isinstance(source, list) else read_jobs(source)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise BatchError(f"{out}: not a folder")
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob(".part-*.tmp*.parquet"):  # a killed run's part in the making
        stale.unlink(missing_ok=True)
    done = done_keys(out)
    pending = [j for j in jobs if j.key not in done]
    report = BatchReport(total=len(jobs), skipped=len(jobs) - len(pending))
    if pending:
        estimator = estimator or Estimator()
        run = _run_ray if config.engine == "ray" else _run_local
        run(pending, out, estimator, config, report, progress)
    report.seconds = time.perf_counter() - start
    return report


def _counts(rows: list[dict[str, Any]]) -> tuple[int, int]:
    """``(estimated, errors)`` among a part's rows."""
    errors = sum(r["error"] is not None for r in rows)
    return len(rows) - errors, errors


def _record(report: BatchReport, name: str, estimated: int, errors: int) -> None:
    report.parts.append(name)
    report.estimated += estimated
    report.errors += errors


def _run_local(
    jobs: list[Job],
    out: Path,
    estimator: Estimator,
    config: BatchConfig,
    report: BatchReport,
    progress: Callable[[int], None] | None,
) -> None:
    from uprightnet.inference.parallel import usable_cores

    workers = min(config.workers or usable_cores(), len(jobs))
    rows: list[dict[str, Any]] = []

    def flush() -> None:
        if rows:
            _record(report, write_part(out, rows), *_counts(rows))
            if progress is not None:
                progress(len(rows))
            rows.clear()

    for row in _rows(estimator, jobs, config, workers):
        rows.append(row)
        if len(rows) >= config.batch_size:
            flush()
    flush()


class _RayWorker:
    """A Ray Data actor: the networks loaded once, one thread; estimates a batch and writes it as
    one part, returning only its counts."""

    def __init__(self, estimator_config: EstimatorConfig, out_dir: str, batch: dict[str, Any]) -> None:
        import torch

        torch.set_num_threads(1)
        self.estimator = Estimator(estimator_config, threads=1)
        self.estimator.load_networks()
        self.out = Path(out_dir)
        self.config = BatchConfig(**batch)

    def __call__(self, batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        jobs = []
        for text in batch["job"]:
            fields = json.loads(str(text))
            jobs.append(Job(**{**fields, "K": tuple(fields["K"]) if fields["K"] else None}))
        rows = list(_rows(self.estimator, jobs, self.config, workers=1))  # one thread: the actor's CPU
        estimated, errors = _counts(rows)
        name = write_part(self.out, rows)
        return {"part": np.array([name]), "estimated": np.array([estimated]), "errors": np.array([errors])}


def _run_ray(
    jobs: list[Job],
    out: Path,
    estimator: Estimator,
    config: BatchConfig,
    report: BatchReport,
    progress: Callable[[int], None] | None,
) -> None:
    try:
        import ray
    except ImportError:
        raise BatchError('--engine ray needs Ray Data: pip install "uprightnet[ray]"') from None
    started = not ray.is_initialized()
    if started:
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if config.address:
            options["address"] = config.address
        elif config.workers:
            options["num_cpus"] = config.workers
        ray.init(**options)
    try:
        ctx = ray.data.DataContext.get_current()
        ctx.enable_progress_bars = False
        workers = config.workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        # one JSON string a photo: Ray's columns would guess types (a column of None is float32)
        items = [{"job": json.dumps(asdict(j))} for j in jobs]
        batch = {"batch_size": config.batch_size, "focal_px": config.focal_px, "fov_deg": config.fov_deg}
        source: Any = ray.data.from_items(
            items, override_num_blocks=max(1, math.ceil(len(items) / config.batch_size))
        )
        done = source.map_batches(
            _RayWorker,
            fn_constructor_kwargs={
                "estimator_config": estimator.config,
                "out_dir": str(out.resolve()),
                "batch": batch,
            },
            batch_size=config.batch_size,
            concurrency=min(workers, len(items)),
            num_cpus=1,
            batch_format="numpy",
        )
        for result in done.iter_rows():
            _record(report, str(result["part"]), int(result["estimated"]), int(result["errors"]))
            if progress is not None:
                progress(int(result["estimated"]) + int(result["errors"]))
    finally:
        if started:
            ray.shutdown()


def jobs_of(paths: Iterable[str | Path]) -> list[Job]:
    """Jobs of a list of paths (no per-photo intrinsics)."""
    return [_job(p) for p in paths]
