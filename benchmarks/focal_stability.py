"""How right, and how stable, the focal search is on photos with a known focal length.

Run: ``python -m benchmarks.focal_stability --sets data/val_crops [--drop 0.1] [--trials 4]
[--lsd-strips N] [--limit N] [--prior-weight W]``. For each photo of each set: its LSD segments (as
the estimator finds them) and the network's answer without ``K`` as the prior, then
:func:`uprightnet.lines.focal.search_focal` (with the estimator's default focal length as its
typical one, weighted ``--prior-weight``) on all segments and on ``--trials`` random subsets
that each leave out a ``--drop`` share of them. Prints, per set, the share of photos with a focal
length found, the median and 90th percentile of ``|log(f / f_true)|`` (0.1 is about 10%), the
share within 10% and 20%, the share within one and two of its own sigmas
(:attr:`~uprightnet.lines.focal.FocalEstimate.sigma_log`), and the stability: the share of photos
where some subset's focal length differs from the full set's by more than 10% (or one of the two
finds none). A search whose answer small changes in the segments can flip is what makes the
hybrid without ``K`` change where the segments barely do.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from benchmarks.common import header
from uprightnet.data.images import load_image
from uprightnet.data.manifest import read_manifest, resolve_image_path
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.lines.detect import detect_segments
from uprightnet.lines.focal import FocalSearch, search_focal


def _log_error(f: float | None, truth: float) -> float:
    return math.inf if f is None else abs(math.log(f / truth))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True)
    parser.add_argument("--drop", type=float, default=0.1, help="share of segments each subset leaves out")
    parser.add_argument("--trials", type=int, default=4, help="subsets per photo")
    parser.add_argument("--lsd-strips", type=int, default=EstimatorConfig.lsd_strips)
    parser.add_argument("--limit", type=int, default=None, help="at most this many photos a set")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--prior-weight",
        type=float,
        default=FocalSearch.prior_weight,
        help="the search's weak prior (0: none)",
    )
    args = parser.parse_args()
    config = EstimatorConfig(
        method="network",
        detect_turns=False,
        mirror="never",
        focal=FocalSearch(prior_weight=args.prior_weight),
    )
    network = Estimator(config)
    print(header(f"the focal search: right and stable? (drop {args.drop}, {args.trials} trials)"))
    print(
        f"# LSD in {args.lsd_strips} strip(s); prior: the network's answer without K; "
        f"focal prior weight {args.prior_weight}"
    )
    columns = "set | n | found | median log error | 90th pct | within 10% | within 20% | within 1 / 2 sigma"
    print(f"| {columns} | unstable |")
    print("|---|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(args.seed)
    for folder in map(Path, args.sets):
        _, entries = read_manifest(folder)
        errors, unstable, scores = [], [], []
        for entry in entries[: args.limit]:
            if entry.K is None:
                continue
            rgb = load_image(resolve_image_path(folder, entry)).rgb
            size = (rgb.shape[1], rgb.shape[0])
            segments = detect_segments(rgb, scale=config.lsd_scale, strips=args.lsd_strips)
            prior = network.estimate(rgb).up
            truth = float(np.asarray(entry.K)[1][1])
            sigma = config.prior_sigma_deg
            typical = network.default_focal(*size)
            found_full = search_focal(segments, size, prior, sigma, config.lines, config.focal, typical)
            full = None if found_full is None else found_full.focal
            errors.append(_log_error(full, truth))
            if found_full is not None:
                scores.append(abs(math.log(found_full.focal / truth)) / found_full.sigma_log)
            keep = max(1, round(len(segments) * (1 - args.drop)))
            moved = False
            for _ in range(args.trials):
                subset = (
                    segments[np.sort(rng.choice(len(segments), keep, replace=False))]
                    if len(segments)
                    else segments
                )
                sub = search_focal(subset, size, prior, sigma, config.lines, config.focal, typical)
                f = None if sub is None else sub.focal
                if (f is None) != (full is None) or (
                    f is not None and full is not None and abs(math.log(f / full)) > 0.1
                ):
                    moved = True
            unstable.append(moved)
        e = np.array(errors)
        found = np.isfinite(e)
        fe = e[found]
        med = f"{np.median(fe):.3f}" if len(fe) else "-"
        p90 = f"{np.percentile(fe, 90):.3f}" if len(fe) else "-"
        within = [f"{(e < math.log(r)).mean():.2f}" for r in (1.1, 1.2)]
        z = np.array(scores)
        sigmas = f"{(z < 1).mean():.2f} / {(z < 2).mean():.2f}" if len(z) else "-"
        print(
            f"| {folder.name} | {len(e)} | {found.mean():.2f} | {med} | {p90} | {within[0]} | {within[1]} "
            f"| {sigmas} | {np.mean(unstable):.2f} |"
        )


if __name__ == "__main__":
    main()
