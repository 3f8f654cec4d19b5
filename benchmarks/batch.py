"""predict-batch: photos a second of the local and the Ray engine on this machine, and Ray's overhead.

Run: ``python -m benchmarks.batch [--photos DIR ...] [--count 200] [--workers 2] [--batch-size 16]``.
Without ``--photos`` it takes the first ``--count`` photos of ``data/val_crops`` (``uprightnet
pano-crops --panos ../shared/realdata/panos_train --split val --per-pano 8 --seed 5 --out
data/val_crops``) and ``../shared/realdata/pano_crops_dev`` (640x480 crops of real panoramas). Each
engine writes into a fresh folder (``--fov-deg 60``, so no focal search); prints for each the wall
time, photos a second, and for Ray the time to start its local cluster and the actors' first
batch apart from the steady rate; then the seconds one photo takes on one thread in this process
(the per-photo cost a cluster multiplies), with the CPU, precision and threads in the header.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from benchmarks.common import header, network_line
from uprightnet.batch.config import BatchConfig
from uprightnet.batch.engine import jobs_of, run_batch
from uprightnet.inference import Estimator
from uprightnet.io import image_files

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [ROOT / "data" / "val_crops", ROOT.parent / "shared" / "realdata" / "pano_crops_dev"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--photos", nargs="+", default=[str(p) for p in DEFAULT if p.exists()])
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--batch-size", type=int, default=BatchConfig.batch_size)
    parser.add_argument("--engines", nargs="+", default=["local", "ray"])
    args = parser.parse_args()
    files = list(image_files(args.photos))[: args.count]
    if not files:
        raise SystemExit("no photos: give --photos")
    estimator = Estimator()
    estimator.load_networks()
    print(header(f"predict-batch: {len(files)} photos, {args.workers} workers, batches of {args.batch_size}"))
    print(network_line(estimator))
    jobs = jobs_of(files)
    print("| engine | seconds | photos/s | notes |")
    print("|---|---|---|---|")
    for engine in args.engines:
        config = BatchConfig(engine=engine, workers=args.workers, batch_size=args.batch_size, fov_deg=60.0)
        with tempfile.TemporaryDirectory() as out:
            note = ""
            if engine == "ray":
                import ray

                start = time.perf_counter()
                ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
                startup = time.perf_counter() - start
                first = jobs[: args.workers * args.batch_size]
                warm = run_batch(first, Path(out) / "warm", estimator, config)
                note = (
                    f"local cluster start {startup:.1f} s (not in the figure); a first run of {len(first)} "
                    f"photos {warm.seconds:.1f} s; the figure includes its actors' start (networks loaded)"
                )
            report = run_batch(jobs, Path(out) / "run", estimator, config)
            if engine == "ray":
                ray.shutdown()
            rate = (report.estimated + report.errors) / report.seconds
            print(f"| {engine} | {report.seconds:.1f} | {rate:.1f} | {note} |")
    start = time.perf_counter()
    sample = files[:20]
    for path in sample:
        estimator.estimate(path, fov_deg=60.0)
    each = (time.perf_counter() - start) / len(sample)
    print(f"\none photo on one thread in this process: {each * 1000:.0f} ms ({1 / each:.1f} photos/s a core)")


if __name__ == "__main__":
    main()
