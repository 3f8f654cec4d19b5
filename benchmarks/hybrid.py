"""Speed of one estimate on a 640x480 photo, split by stage: decode, resize, network, lines, solver.

Run: ``python -m benchmarks.hybrid [--image PHOTO] [--method hybrid] [--repeats 20] [--no-k]
[--mirror always|weak|never] [--checkpoint NAME] [--second-model NAME] [--lsd-strips N]
[--upscale F] [--lines-max-pixels N] [--exif-turned]``.
Without ``--image`` it uses the first photo of ``../shared/realdata/yud_train`` (640x480) when that
folder exists, else a synthetic room rendered on the spot. Prints the median milliseconds of each
stage (from :attr:`uprightnet.inference.Estimate.timings`, so the stages are exactly those of the
API and the CLI), the end-to-end median, and the images per second of a sequential run and of a
batch through :meth:`~uprightnet.inference.Estimator.estimate_iter` in one process (decode and
LSD of the next photo overlap the network) and in one worker process a core (``workers``), which
is what ``uprightnet predict`` runs.
Targets (line issue): end to end at most 120 ms, lines at most 25 ms, on this 2-core CPU.
``--upscale 6.3`` times a 12-megapixel copy of the photo (``K`` scaled alike), as a phone takes;
``--lines-max-pixels 0`` searches it at full resolution. ``--exif-turned`` stores the photo turned
by a quarter-turn with the EXIF orientation tag (6) that turns it back, as a phone held upright
writes it: the estimator takes the tag's word and does not ask the quarter-turn classifier.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import header, network_line
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.inference.parallel import usable_cores
from uprightnet.methods import MIRRORS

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
        )
        estimator = Estimator(config)
        given = None if args.no_k or K is None else np.asarray(K)
        for _ in range(3):  # warm-up (model load, first-call allocations)
            est = estimator.estimate(image, K=given)
        print(network_line(estimator))
        stages: dict[str, list[float]] = {}
        totals = []
        start_all = time.perf_counter()
        for _ in range(args.repeats):
            start = time.perf_counter()
            est = estimator.estimate(image, K=given)
            totals.append(time.perf_counter() - start)
            for k, seconds in est.timings.items():
                stages.setdefault(k, []).append(seconds)
        elapsed = time.perf_counter() - start_all
        start = time.perf_counter()  # while the photo is still there (a rendered one is in tmp)
        results = list(estimator.estimate_iter([image] * args.repeats, K=given))
        rate = len(results) / (time.perf_counter() - start)
        start = time.perf_counter()
        results += list(estimator.estimate_iter([image] * args.repeats, K=given, workers=cores))
        rate_processes = args.repeats / (time.perf_counter() - start)
        failed = [r for r in results if isinstance(r, Exception)]
        if failed:
            raise SystemExit(f"estimate_iter failed: {failed[0]}")
    print(f"# image {image.name} {est.width}x{est.height}, focal {est.focal_px:.1f} px ({est.focal_source})")
    print("| stage | median ms |")
    print("|---|---|")
    for k, values in stages.items():
        print(f"| {k} | {1000 * statistics.median(values):.1f} |")
    print(f"| end to end | {1000 * statistics.median(totals):.1f} |")
    print(f"images per second, one after another: {args.repeats / elapsed:.1f}")
    print(f"images per second, a batch through estimate_iter (one process, both cores): {rate:.1f}")
    print(f"images per second, a batch in {cores} worker processes (what predict runs): {rate_processes:.1f}")


if __name__ == "__main__":
    main()
