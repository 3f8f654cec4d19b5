"""Speed of the synthetic-room generator.

Run: ``python -m benchmarks.synth [--count 48] [--workers 2] [--size 256x192]``. Prints the seconds
per stage of one sample (single process, median of a few) and the samples per second that
``write_dataset`` (what ``uprightnet synth`` runs) reaches with the given workers, after the
one-off texture bank is built.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from benchmarks.common import header
from uprightnet.data.synthetic.config import SynthConfig
from uprightnet.data.synthetic.sample import render_sample
from uprightnet.data.synthetic.textures import texture_bank
from uprightnet.data.synthetic.writer import write_dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=48)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--size", default="256x192")
    parser.add_argument("--stage-samples", type=int, default=5)
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    config = SynthConfig(width=w, height=h)
    print(header("synthetic rooms: speed"))
    t0 = time.perf_counter()
    texture_bank()
    print(f"texture bank (once per process tree): {time.perf_counter() - t0:.2f} s")
    stages: dict[str, list[float]] = {}
    for i in range(args.stage_samples):
        sample = render_sample(config, 12345, i)
        for key, value in sample.timings.items():
            stages.setdefault(key, []).append(value)
    print(f"seconds per stage, one process, {w}x{h}, spp {config.spp} (median of {args.stage_samples}):")
    for key, values in stages.items():
        print(f"  {key:10s} {statistics.median(values):.3f}")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        report = write_dataset(tmp, config, args.count, seed=0, workers=args.workers)
        elapsed = time.perf_counter() - t0
    print(f"write_dataset: {len(report.written)} samples with {args.workers} workers in {elapsed:.1f} s")
    print(f"samples per second: {len(report.written) / elapsed:.2f}")


if __name__ == "__main__":
    main()
