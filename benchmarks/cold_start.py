"""Cold start: ``uprightnet predict`` in a new process, one photo and a folder.

Run: ``python -m benchmarks.cold_start [--repeats 5] [--folder DIR --count 12] [--tree DIR ...]``.
Each run is a new Python process calling the command line's entry point (what the ``uprightnet``
script runs): import, networks, the photos. Prints, per source tree (``--tree``: another
checkout, e.g. a ``git worktree`` of the previous release, run with its own ``uprightnet``; the
runs of the trees interleaved so that a shared host's load falls on all alike), the median
seconds for one photo (the first of ``--folder``, by default ``../shared/realdata/yud_train``,
with ``--focal-px 674.918``), for ``--count`` photos, the cost a photo of the folder beyond the
first, and whether the process imported torch. The graphs or encoders are cached before the
timed runs (a first run exports them once).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import header

CHILD = (
    "import sys\n"
    "from uprightnet.cli.main import main\n"
    "rc = main(sys.argv[1:])\n"
    "sys.stderr.write('\\ntorch loaded: %s\\n' % ('torch' in sys.modules))\n"
    "sys.exit(rc)\n"
)


def run(tree: Path, args: list[str]) -> tuple[float, bool]:
    """Seconds of one ``uprightnet ARGS`` in a new process run from ``tree``, and whether it
    imported torch."""
    t = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, *args],
        cwd=tree,
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, "PYTHONPATH": str(tree)},
    )
    seconds = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: uprightnet {' '.join(args)} failed: {proc.stderr.strip()[-400:]}")
    return seconds, "torch loaded: True" in proc.stderr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--folder", default="../shared/realdata/yud_train/images")
    parser.add_argument("--count", type=int, default=12)
    parser.add_argument("--focal-px", default="674.918")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--tree", action="append", default=[], help="another checkout to run beside this one")
    args = parser.parse_args()
    photos = sorted(Path(args.folder).resolve().glob("*.jpg"))[: args.count]
    if len(photos) < 2:
        raise SystemExit(f"{args.folder}: need at least 2 photos")
    trees = [Path.cwd(), *(Path(t).resolve() for t in args.tree)]
    print(header(f"cold start: uprightnet predict in a new process, {len(photos)} photos of {args.folder}"))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "photos"
        folder.mkdir()
        for p in photos:
            (folder / p.name).symlink_to(p)
        one = ["predict", str(photos[0]), "--focal-px", args.focal_px]
        many = ["predict", str(folder), "--json", "--focal-px", args.focal_px]
        for tree in trees:  # the exports, once, outside the timings
            run(tree, one)
        times: dict[Path, dict[str, list[float]]] = {t: {"one": [], "many": []} for t in trees}
        torch_loaded: dict[Path, bool] = {}
        for _ in range(args.repeats):
            for tree in trees:
                seconds, loaded = run(tree, one)
                times[tree]["one"].append(seconds)
                torch_loaded[tree] = loaded
                times[tree]["many"].append(run(tree, many)[0])
    n = len(photos)
    print(f"| tree | one photo, s | {n} photos, s | a photo beyond the first, ms | torch imported |")
    print("|---|---|---|---|---|")
    for tree in trees:
        one_s, many_s = (statistics.median(times[tree][k]) for k in ("one", "many"))
        marginal = 1000 * (many_s - one_s) / (len(photos) - 1)
        print(f"| {tree} | {one_s:.2f} | {many_s:.2f} | {marginal:.0f} | {torch_loaded[tree]} |")


if __name__ == "__main__":
    main()
