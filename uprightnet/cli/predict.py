"""``uprightnet predict IMAGE_OR_DIR...``: pitch, roll and horizon of photos.

Examples::

    uprightnet predict --example              # our own example room: angles, truth, overlay
    uprightnet predict photo.jpg              # a readable table
    uprightnet predict photos/ --json         # one JSON object per line per image
    uprightnet predict a.jpg --fov-deg 65 --viz out/

Directories are walked for images (jpg, png, tif, bmp, webp, gif); several photos are estimated
in ``--workers`` processes of one thread each (default one per core, where processes can be
forked: :mod:`uprightnet.inference.parallel`), their answers printed in order. Intrinsics: ``--focal-px`` or
``--fov-deg`` if given, else the EXIF focal length (35 mm equivalent), else estimated from the line
segments, else a default field of view; each answer says which (``focal_source``). A file that
cannot be read is reported (``{"image", "error"}`` with ``--json``) and the run goes on; the exit
code is then 1. ``--viz DIR`` writes ``NAME.overlay.jpg`` (the horizon, the vertical segments) and
``NAME.maps.png`` (UprightNet's normals, layout and weights: the network's own, or, for the default
regression network, those of ``EstimatorConfig.maps_model``); ``NAME`` is the file's stem, or
where two files of the run share it, its path below the run's common folder with ``__`` for ``/``
(``sub__a.jpg``), with ``-2``, ``-3`` ... where a name would be taken
(:func:`uprightnet.cli.common.output_paths`).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from uprightnet.cli.common import (
    CliError,
    add_intrinsics_arguments,
    add_look_arguments,
    add_method_arguments,
    build_estimator,
    output_paths,
    progress,
    verb_parser,
)
from uprightnet.io import image_files as walk

CSV_FIELDS = (
    "image",
    "pitch_deg",
    "roll_deg",
    "sigma_pitch_deg",
    "sigma_roll_deg",
    "focal_px",
    "focal_source",
    "weak",
    "reason",
    "turned",
    "orientation_doubt",
    "error",
)


def add_parser(sub: Any) -> None:

    p = verb_parser(sub, "predict", "pitch, roll and horizon of photos", __doc__)
    p.add_argument("images", nargs="*", help="image files or folders")
    p.add_argument("--example", action="store_true", help="run on the example room shipped with uprightnet")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="one JSON object per line per image")
    fmt.add_argument("--csv", action="store_true", help="CSV with a header")
    add_intrinsics_arguments(p)
    add_method_arguments(p)
    add_look_arguments(p)
    p.add_argument("--viz", default=None, metavar="DIR", help="write overlays and network maps here")
    p.add_argument("--device", default="cpu", help="torch device of the network (default cpu)")
    p.add_argument(
        "--max-pixels", type=int, default=None, help="refuse larger images (default Pillow's limit)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes for several photos, one thread each (default: one per core; 1: one process)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress output")
    p.set_defaults(run=run)


def _table_row(name: str, est: Any) -> str:
    sp, sr = est.sigma_deg
    notes = [est.reason] if est.reason and not est.weak else []
    notes += [est.orientation_note] if est.orientation_doubt else []
    flag = f"  weak: {est.reason}" if est.weak else ""
    flag += f"  note: {'; '.join(notes)}" if notes else ""
    return (
        f"{name}: pitch {est.pitch_deg:+7.2f} +- {sp:4.2f} deg, roll {est.roll_deg:+7.2f} +- {sr:4.2f} deg, "
        f"focal {est.focal_px:.0f} px ({est.focal_source}){flag}"
    )


def run(args: argparse.Namespace) -> int:
    from uprightnet.examples import example_path
    from uprightnet.inference.parallel import usable_cores

    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers must be at least 1, got {args.workers}")
    inputs = list(args.images)
    if args.example:
        inputs.insert(0, str(example_path()))
    if not inputs:
        raise CliError("give image files or folders, or --example")
    viz = Path(args.viz) if args.viz else None
    if viz is not None:
        try:
            viz.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise CliError(f"cannot create --viz folder {viz}: {error.strerror or error}") from None
    estimator = build_estimator(args)
    files = list(walk(inputs))
    if not files:
        raise CliError("no images found in " + ", ".join(inputs))
    names = output_paths(files, viz, _viz_names) if viz is not None else {}
    writer = csv.DictWriter(sys.stdout, CSV_FIELDS) if args.csv else None
    if writer:
        writer.writeheader()
    workers = min(args.workers or usable_cores(), len(files))
    results = estimator.estimate_iter(
        files, focal_px=args.focal_px, fov_deg=args.fov_deg, return_maps=viz is not None, workers=workers
    )
    shown = progress(results, not args.no_progress and len(files) > 3, total=len(files), desc="predict")
    try:
        failed = _report(args, files, shown, names, writer, viz)
    finally:
        results.close()  # an early stop (Ctrl-C, a closed pipe): the workers' queue is dropped, not run
    if failed:
        print(f"uprightnet predict: {failed} of {len(files)} images failed", file=sys.stderr)
    return 1 if failed else 0


def _report(
    args: argparse.Namespace,
    files: list[Path],
    shown: Iterable[Any],
    names: dict[Path, tuple[Path, ...]],
    writer: csv.DictWriter[str] | None,
    viz: Path | None,
) -> int:
    """Print (and draw) each estimate as it comes; the number of files that failed."""
    from uprightnet.examples import example_path, example_truth

    failed = 0
    for path, est in zip(files, shown, strict=True):
        if isinstance(est, Exception):
            failed += 1
            message = str(est)
            if args.json:
                print(json.dumps({"image": str(path), "error": message}), flush=True)
            elif writer:
                writer.writerow({"image": str(path), "error": message})
            else:
                print(f"{path}: error: {message}", file=sys.stderr, flush=True)
            continue
        if args.json:
            print(json.dumps(est.to_json()), flush=True)
        elif writer:
            j = est.to_json()
            sigma = {"sigma_pitch_deg": j["sigma_deg"][0], "sigma_roll_deg": j["sigma_deg"][1]}
            writer.writerow({k: j.get(k) for k in CSV_FIELDS if k in j} | sigma)
        else:
            print(_table_row(str(path), est), flush=True)
        if args.example and str(path) == str(example_path()) and not (args.json or writer):
            truth = example_truth()
            pitch, roll = truth["pitch_deg"], truth["roll_deg"]
            print(f"  (the example's true pitch {pitch:+.2f}, roll {roll:+.2f} deg)")
        if viz is not None:
            _write_viz(names[path], est)
    return failed


def _viz_names(path: Path, name: str) -> tuple[str, str]:
    """The file names of a photo's ``--viz`` outputs: its overlay and its maps."""
    return f"{name}.overlay.jpg", f"{name}.maps.png"


def _write_viz(paths: tuple[Path, ...], est: Any) -> None:
    from uprightnet.visualize import maps_panel, overlay

    overlay_path, maps_path = paths
    overlay(est.pixels, est).save(overlay_path, quality=90)  # decoded once, by the estimate
    if est.maps is not None:
        maps_panel(est.maps).save(maps_path)
