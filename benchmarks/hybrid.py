"""Speed of one estimate on a 640x480 photo, split by stage: decode, resize, network, orientation,
lines, solver; idle, and with other CPU-bound processes beside it.

Run: ``python -m benchmarks.hybrid [--image PHOTO] [--method hybrid] [--repeats 20] [--no-k]
[--mirror always|weak|never] [--checkpoint NAME] [--second-model NAME] [--lsd-strips N]
[--upscale F] [--lines-max-pixels N] [--exif-turned] [--orientation-model NAME]
[--orientation-side PX] [--turn-glance BAR] [--precision auto|fp32|bf16]
[--runtime auto|torch|onnx] [--threads N] [--busy N]``.
Without ``--image`` it uses the first photo of ``../shared/realdata/yud_train`` (640x480, with its
``K``) when that folder exists, else a synthetic room rendered on the spot. The header names the
CPU, its vector capability as torch sees it and whether it runs bfloat16 natively, then the
precision, runtime and threads the networks run with: a figure says nothing about another kind of
CPU. Prints the median milliseconds of each stage (from
:attr:`uprightnet.inference.Estimate.timings`, so the stages are exactly those of the API and the
CLI; LSD runs in a thread beside the networks, so the stages add up to more than the end-to-end
median), the end-to-end median, and the images per second of a sequential run, of a batch through
:meth:`~uprightnet.inference.Estimator.estimate_iter` in one process (decode and LSD of the next
photo overlap the network) and in one worker process a core (``workers``), which is what
``uprightnet predict`` runs (a batch of :data:`BATCH_PHOTOS`, its rate once the workers have
started and with their start). ``--busy 1`` measures it all again with one other CPU-bound process
(``python -c "while 1: pass"``) running: a user's machine is rarely idle.
``--upscale 6.3`` times a 12-megapixel copy of the photo (``K`` scaled alike), as a phone takes;
``--lines-max-pixels 0`` searches it at full resolution. ``--exif-turned`` stores the photo turned
by a quarter-turn with the EXIF orientation tag (6) that turns it back, as a phone held upright
writes it: the estimator takes the tag's word and does not ask the quarter-turn classifier.
``--orientation-model`` and ``--orientation-side`` time another quarter-turn classifier (its
glance is the orientation stage; ``--turn-glance 0`` times its four looks instead).
To see an AVX2-only CPU on one with AVX-512 or AMX: ``python -m benchmarks.avx2_only python -m
benchmarks.hybrid`` holds every library to its AVX2 kernels, ONNX Runtime's included
(:mod:`benchmarks.avx2_only`); ``ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2`` holds torch and
oneDNN only.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from benchmarks.common import header, network_line
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.inference.config import RUNTIMES
from uprightnet.inference.parallel import usable_cores
from uprightnet.methods import MIRRORS
from uprightnet.precision import PRECISIONS

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "realdata" / "yud_train"


def default_image(tmp: Path) -> tuple[Path, np.ndarray]:
    from uprightnet.data.manifest import read_manifest

    if (REAL / "manifest.json").exists():
        _, entries = read_manifest(REAL)
        return REAL / entries[0].image, entries[0].K
    from uprightnet.data.synthetic.config import SynthConfig
    from uprightnet.data.synthetic.writer import write_dataset

    write_dataset(tmp / "room", SynthConfig(width=640, height=480, spp=2), 1, seed=0)
    _, entries = read_manifest(tmp / "room")
    return tmp / "room" / entries[0].image, entries[0].K


def enlarged(image: Path, K: np.ndarray | None, factor: float, tmp: Path) -> tuple[Path, np.ndarray | None]:
    """``image`` enlarged ``factor`` times (bicubic) as a JPEG in ``tmp``, and its ``K`` alike."""
    from PIL import Image

    with Image.open(image) as im:
        size = (round(im.width * factor), round(im.height * factor))
        big = im.convert("RGB").resize(size, Image.Resampling.BICUBIC)
        sx, sy = size[0] / im.width, size[1] / im.height
    path = tmp / f"enlarged-{image.stem}.jpg"
    big.save(path, quality=92)
    if K is None:
        return path, None
    S = np.array([[sx, 0, 0.5 * sx - 0.5], [0, sy, 0.5 * sy - 0.5], [0, 0, 1.0]])  # pixel centres
    return path, S @ np.asarray(K)


def exif_turned(image: Path, tmp: Path) -> Path:
    """``image`` stored turned a quarter counter-clockwise with the EXIF orientation tag 6, which
    turns it back on reading (the same pixels and ``K`` once read)."""
    from PIL import Image

    with Image.open(image) as im:
        stored = im.convert("RGB").transpose(Image.Transpose.ROTATE_90)  # counter-clockwise
    exif = Image.Exif()
    exif[0x0112] = 6  # "rotate 90 clockwise to view"
    path = tmp / f"exif6-{image.stem}.jpg"
    stored.save(path, quality=95, exif=exif.tobytes())
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--image", default=None)
    parser.add_argument("--method", default="hybrid", choices=("network", "lines", "hybrid"))
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--no-k", action="store_true", help="hide K: the focal length is estimated")
    parser.add_argument("--mirror", choices=MIRRORS, default=EstimatorConfig.mirror)
    parser.add_argument("--checkpoint", default=None, help="the network (default: the shipped one)")
    parser.add_argument("--second-model", default=None, help="a second network (default: none)")
    parser.add_argument(
        "--lsd-strips", type=int, default=EstimatorConfig.lsd_strips, help="LSD's strips, one thread each"
    )
    parser.add_argument(
        "--upscale",
        type=float,
        default=1.0,
        help="the photo enlarged this many times (bicubic, K alike) and saved as a JPEG: 6.3 makes "
        "the 640x480 photo a 12-megapixel one, as a phone's",
    )
    parser.add_argument(
        "--lines-max-pixels",
        type=int,
        default=EstimatorConfig.lines_max_pixels,
        help="the lines stage's pixel limit (0: none, full resolution)",
    )
    parser.add_argument(
        "--exif-turned",
        action="store_true",
        help="the photo stored turned, with the EXIF orientation tag that turns it back",
    )
    parser.add_argument(
        "--turn-glance",
        type=float,
        default=EstimatorConfig.turn_glance,
        help="EstimatorConfig.turn_glance (0: none, the classifier's four looks always)",
    )
    parser.add_argument(
        "--orientation-model",
        default=EstimatorConfig.orientation_model,
        help="the quarter-turn classifier (registry name or checkpoint)",
    )
    parser.add_argument(
        "--orientation-side",
        type=int,
        default=EstimatorConfig.orientation_side,
        help="EstimatorConfig.orientation_side: its squares' side, px",
    )
    parser.add_argument("--precision", choices=PRECISIONS, default=EstimatorConfig.precision)
    parser.add_argument("--runtime", choices=RUNTIMES, default=EstimatorConfig.runtime)
    parser.add_argument(
        "--threads", type=int, default=EstimatorConfig.threads, help="EstimatorConfig.threads"
    )
    parser.add_argument(
        "--busy",
        type=int,
        default=0,
        help="measure again with this many other CPU-bound processes running (python -c 'while 1: pass')",
    )
    args = parser.parse_args()
    cores = usable_cores()
    given_k = "no K" if args.no_k else "with K"
    second = f" + {args.second_model}" if args.second_model else ""
    nets = f"network {args.checkpoint or 'default'}{second}"
    strips = f"LSD in {args.lsd_strips} strip{'s' * (args.lsd_strips > 1)}"
    print(header(f"one estimate, method {args.method}, {given_k}, mirror {args.mirror}, {nets}, {strips}"))
    with tempfile.TemporaryDirectory() as tmp:
        if args.image:
            image, K = Path(args.image), None
        else:
            image, K = default_image(Path(tmp))
        if args.upscale != 1.0:
            image, K = enlarged(image, K, args.upscale, Path(tmp))
        if args.exif_turned:
            image = exif_turned(image, Path(tmp))
        config = EstimatorConfig(
            method=args.method,
            mirror=args.mirror,
            model=args.checkpoint,
            second_model=args.second_model,
            lsd_strips=args.lsd_strips,
            lines_max_pixels=args.lines_max_pixels or None,
            precision=args.precision,
            runtime=args.runtime,
            threads=args.threads,
            turn_glance=args.turn_glance or None,
            orientation_model=args.orientation_model,
            orientation_side=args.orientation_side,
        )
        estimator = Estimator(config)
        given = None if args.no_k or K is None else np.asarray(K)
        for _ in range(3):  # warm-up (model load, first-call allocations)
            est = estimator.estimate(image, K=given)
        print(network_line(estimator))
        print(
            f"# quarter-turn classifier: {config.orientation_model}, {config.orientation_side} px squares, "
            f"glance {config.turn_glance or 'none'}"
        )
        print(
            f"# image {image.name} {est.width}x{est.height}, focal {est.focal_px:.1f} px ({est.focal_source})"
        )
        for busy in [0] + ([args.busy] if args.busy else []):
            with busy_processes(busy):
                measure(estimator, image, given, args.repeats, cores, busy)


BATCH_PHOTOS = 60
"""The worker processes' batch (at least ``--repeats``): with 10, as before, their start was a
quarter of the time."""


@contextlib.contextmanager
def busy_processes(count: int) -> Iterator[None]:
    """``count`` other CPU-bound processes (``python -c "while 1: pass"``) running meanwhile."""
    procs = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(count)]
    try:
        time.sleep(0.5 if count else 0.0)
        yield
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def measure(
    estimator: Estimator, image: Path, given: np.ndarray | None, repeats: int, cores: int, busy: int
) -> None:
    """Print the median of each stage and end to end, and the photos a second one after another,
    through ``estimate_iter`` and in one worker process a core."""
    stages: dict[str, list[float]] = {}
    totals = []
    start_all = time.perf_counter()
    for _ in range(repeats):
        start = time.perf_counter()
        est = estimator.estimate(image, K=given)
        totals.append(time.perf_counter() - start)
        for k, seconds in est.timings.items():
            stages.setdefault(k, []).append(seconds)
    elapsed = time.perf_counter() - start_all
    start = time.perf_counter()
    results = list(estimator.estimate_iter([image] * repeats, K=given))
    rate = len(results) / (time.perf_counter() - start)
    # the worker processes' batch: long enough that their start (a fork each) is not the figure
    batch = max(BATCH_PHOTOS, repeats)
    start = time.perf_counter()
    stamps = []
    for result in estimator.estimate_iter([image] * batch, K=given, workers=cores):
        stamps.append(time.perf_counter())
        results.append(result)
    rate_processes = batch / (stamps[-1] - start)
    steady = (batch - 1) / (stamps[-1] - stamps[0])  # from the first answer on
    failed = [r for r in results if isinstance(r, Exception)]
    if failed:
        raise SystemExit(f"estimate_iter failed: {failed[0]}")
    beside = f"{busy} other CPU-bound process{'es' * (busy > 1)} running" if busy else "nothing else running"
    print(f"\n## {beside}")
    print("| stage | median ms |")
    print("|---|---|")
    for k, values in stages.items():
        print(f"| {k} | {1000 * statistics.median(values):.1f} |")
    print(f"| end to end | {1000 * statistics.median(totals):.1f} |")
    print(f"images per second, one after another: {repeats / elapsed:.1f}")
    print(f"images per second, a batch through estimate_iter (one process): {rate:.1f}")
    print(
        f"images per second, a batch of {batch} in {cores} worker processes (what predict runs): "
        f"{steady:.1f} once started ({rate_processes:.1f} with their start)"
    )


if __name__ == "__main__":
    main()
