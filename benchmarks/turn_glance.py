"""The quarter-turn classifier's glance replayed: how many photos it settles, and what it misses.

Run: ``python -m benchmarks.turn_glance --sets data/val_crops ../shared/realdata/upright_photos:val
../shared/realdata/{pano_crops_dev,yud_train,sunrgbd} --glances 0.9 0.95 0.98 0.99 0.995 0.998
--cache DIR``. With the shipped weights and threshold, for each bar of
:attr:`~uprightnet.inference.EstimatorConfig.turn_glance` (the classifier's one look at the centre
square first; an upright probability of at least the bar settles the photo as upright without the
four looks) the decision of :mod:`benchmarks.turn_decisions` is replayed from saved answers, each
upright photo of each set at 0-3 counter-clockwise quarter-turns, the glance asked of each turned
photo as the estimator asks it. Prints, per bar and set, the share of upright photos settled at a
glance (what the glance saves: three of four classifier passes, and the other views), the share
of turned photos found (1 / 2 / 3 quarter-turns, strict) and its drop from always asking the four
looks, and upright photos turned (a glance can only lower that count). The rule of
docs/experiments/2026-12-24-a-glance-first.md then names the bar it chooses.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.common import header, photo_set
from benchmarks.turn_decisions import cached_answers, cached_glances, decisions
from uprightnet.inference import EstimatorConfig, glance_decision
from uprightnet.registry import DEFAULT_ORIENTATION_MODEL

MAX_TURN_DROP = 0.01
"""The rule: on no set may the share found of one quarter-turn drop by more than this..."""
MAX_MEAN_DROP = 0.005
"""... nor the mean share over the three turns by more than this."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True, help="sets of upright photos")
    parser.add_argument("--model", default=DEFAULT_ORIENTATION_MODEL, help="the quarter-turn classifier")
    parser.add_argument("--glances", type=float, nargs="+", required=True, help="bars of turn_glance")
    parser.add_argument("--cache", type=Path, default=None, help="a folder for the saved answers")
    args = parser.parse_args()
    base = EstimatorConfig()
    side = base.orientation_side
    print(header("the quarter-turn classifier's glance"))
    print(
        f"# model {args.model}, squares of {side} px, weight {base.classifier_turn_weight:g}, "
        f"threshold {base.turn_threshold:g}, rule: found drops <= {MAX_TURN_DROP} a turn, "
        f"<= {MAX_MEAN_DROP} their mean, on every set"
    )
    sets = {spec: photo_set(spec) for spec in args.sets}
    saved = {s: cached_answers(args.model, sets[s], side, args.cache) for s in args.sets}
    glanced = {s: cached_glances(args.model, sets[s], side, args.cache) for s in args.sets}
    print(
        "| glance | set | n strict | settled at a glance (upright) | found 1 / 2 / 3 | drop 1 / 2 / 3 "
        "| upright turned |"
    )
    print("|---|---|---|---|---|---|---|")
    always = {s: decisions(replace(base, turn_glance=None), saved[s], None) for s in args.sets}
    passing = []
    for bar in [None, *sorted(args.glances)]:
        config = replace(base, turn_glance=bar)
        ok = True
        for spec in args.sets:
            keep = sets[spec].strict
            turns = (
                always[spec] if bar is None else decisions(config, saved[spec], None, glance=glanced[spec])
            )
            found = (turns[keep] == np.arange(4)).mean(0)[1:]
            drop = (always[spec][keep] == np.arange(4)).mean(0)[1:] - found
            settled = (
                0.0
                if bar is None
                else float(
                    np.mean([glance_decision(g, None, config) is not None for g in glanced[spec][keep, 0]])
                )
            )
            false = int((turns[keep, 0] != 0).sum())
            name = "-" if bar is None else f"{bar:g}"
            print(
                f"| {name} | {sets[spec].name} | {int(keep.sum())} | {settled:.3f} "
                f"| {' / '.join(f'{x:.3f}' for x in found)} | {' / '.join(f'{x:.3f}' for x in drop)} "
                f"| {false} |"
            )
            ok = (
                ok
                and bool(drop.max() <= MAX_TURN_DROP + 1e-12)
                and bool(drop.mean() <= MAX_MEAN_DROP + 1e-12)
            )
        if bar is not None and ok:
            passing.append(bar)
    if passing:
        print(f"# chosen: turn_glance {min(passing):g} (the lowest bar within the rule's drops on every set)")
    else:
        print("# chosen: none (every bar misses more turned photos than the rule allows on some set)")


if __name__ == "__main__":
    main()
