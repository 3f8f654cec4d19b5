"""The quarter-turn classifier's glance replayed: how many photos it settles, and what it misses.

Run: ``python -m benchmarks.turn_glance --sets data/val_crops ../shared/realdata/upright_photos:val
../shared/realdata/{pano_crops_dev,yud_train,sunrgbd} --glances 0.9 0.95 0.98 0.99 0.995 0.998
--cache DIR [--glance-sides 160 128]``. With the shipped weights and threshold, for each bar of
:attr:`~uprightnet.inference.EstimatorConfig.turn_glance` (the classifier's one look at the centre
square first; an upright probability of at least the bar settles the photo as upright without the
four looks) the decision of :mod:`benchmarks.turn_decisions` is replayed from saved answers, each
upright photo of each set at 0-3 counter-clockwise quarter-turns, the glance asked of each turned
photo as the estimator asks it. Prints, per bar and set, the share of upright photos settled at a
glance (what the glance saves: three of four classifier passes, and the other views), the share
of turned photos found (1 / 2 / 3 quarter-turns, strict) and its drop from always asking the four
looks, and upright photos turned (a glance can only lower that count). The rule of
docs/experiments/2026-12-24-a-glance-first.md then names the bar it chooses; with
``--glance-sides``, the glance's square is also resized to those sides
(:attr:`~uprightnet.inference.EstimatorConfig.turn_glance_side`), and the rule of
docs/experiments/2026-12-24-a-smaller-glance.md names the side it chooses at the shipped bar;
with ``--rechecks``, ``turn_recheck`` (below which the centre's four looks send for the other
squares) is lowered at the shipped glance (docs/experiments/2026-12-24-fewer-rechecks.md).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.common import PhotoSet, header, photo_set
from benchmarks.turn_decisions import cached_answers, cached_glances, decisions
from uprightnet.inference import EstimatorConfig, combine_turn_probabilities, glance_decision
from uprightnet.registry import DEFAULT_ORIENTATION_MODEL

MAX_TURN_DROP = 0.01
"""The rule: on no set may the share found of one quarter-turn drop by more than this..."""
MAX_MEAN_DROP = 0.005
"""... nor the mean share over the three turns by more than this."""


SETTLED_SHARE = 0.9
"""The rule for a smaller glance: on every set it settles at least this share of what the glance
at the four looks' side settles (at the same bar)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True, help="sets of upright photos")
    parser.add_argument("--model", default=DEFAULT_ORIENTATION_MODEL, help="the quarter-turn classifier")
    parser.add_argument("--glances", type=float, nargs="+", required=True, help="bars of turn_glance")
    parser.add_argument(
        "--glance-sides",
        type=int,
        nargs="+",
        default=[],
        help="smaller glance squares (turn_glance_side), px",
    )
    parser.add_argument(
        "--rechecks",
        type=float,
        nargs="+",
        default=[],
        help="lower turn_recheck values, at the shipped glance",
    )
    parser.add_argument("--cache", type=Path, default=None, help="a folder for the saved answers")
    parser.add_argument(
        "--mirror",
        action="store_true",
        help="the four looks at the mirrored squares too (orientation_mirror)",
    )
    parser.add_argument(
        "--weight", type=float, default=None, help="classifier_turn_weight (default: the shipped)"
    )
    parser.add_argument("--threshold", type=float, default=None, help="turn_threshold (default: the shipped)")
    args = parser.parse_args()
    base = EstimatorConfig()
    if args.weight is not None:
        base = replace(base, classifier_turn_weight=args.weight)
    if args.threshold is not None:
        base = replace(base, turn_threshold=args.threshold)
    side = base.orientation_side
    print(header("the quarter-turn classifier's glance"))
    print(
        f"# model {args.model}, squares of {side} px, mirrored looks {args.mirror}, "
        f"weight {base.classifier_turn_weight:g}, "
        f"threshold {base.turn_threshold:g}, rule: found drops <= {MAX_TURN_DROP} a turn, "
        f"<= {MAX_MEAN_DROP} their mean, on every set"
    )
    sets = {spec: photo_set(spec) for spec in args.sets}
    saved = {s: cached_answers(args.model, sets[s], side, args.cache, args.mirror) for s in args.sets}
    sides = [side, *sorted(set(args.glance_sides) - {side}, reverse=True)]
    glanced = {(g, s): cached_glances(args.model, sets[s], g, args.cache) for g in sides for s in args.sets}
    print(
        "| glance side | glance | set | n strict | settled at a glance (upright) | found 1 / 2 / 3 "
        "| drop 1 / 2 / 3 | upright turned |"
    )
    print("|---|---|---|---|---|---|---|---|")
    always = {s: decisions(replace(base, turn_glance=None), saved[s], None) for s in args.sets}
    passing: dict[int, list[float]] = {g: [] for g in sides}
    settled_at: dict[tuple[int, float, str], float] = {}
    grid = [(side, None)] + [(g, bar) for g in sides for bar in sorted(args.glances)]
    for glance_side, bar in grid:
        config = replace(base, turn_glance=bar)
        ok = True
        for spec in args.sets:
            keep = sets[spec].strict
            looks = glanced[glance_side, spec]
            turns = always[spec] if bar is None else decisions(config, saved[spec], None, glance=looks)
            found = (turns[keep] == np.arange(4)).mean(0)[1:]
            drop = (always[spec][keep] == np.arange(4)).mean(0)[1:] - found
            settled = 0.0
            if bar is not None:
                settled = float(
                    np.mean([glance_decision(g, None, config) is not None for g in looks[keep, 0]])
                )
                settled_at[glance_side, bar, spec] = settled
            false = int((turns[keep, 0] != 0).sum())
            name = "-" if bar is None else f"{bar:g}"
            print(
                f"| {glance_side} | {name} | {sets[spec].name} | {int(keep.sum())} | {settled:.3f} "
                f"| {' / '.join(f'{x:.3f}' for x in found)} | {' / '.join(f'{x:.3f}' for x in drop)} "
                f"| {false} |"
            )
            ok = (
                ok
                and bool(drop.max() <= MAX_TURN_DROP + 1e-12)
                and bool(drop.mean() <= MAX_MEAN_DROP + 1e-12)
            )
        if bar is not None and ok:
            passing[glance_side].append(bar)
    if passing[side]:
        print(
            f"# chosen: turn_glance {min(passing[side]):g} "
            "(the lowest bar within the rule's drops on every set)"
        )
    else:
        print("# chosen: none (every bar misses more turned photos than the rule allows on some set)")
    if len(sides) > 1:  # docs/experiments/2026-12-24-a-smaller-glance.md
        bar = base.turn_glance
        small = [
            g
            for g in sides[1:]
            if bar in passing[g]
            and all(settled_at[g, bar, s] >= SETTLED_SHARE * settled_at[side, bar, s] for s in args.sets)
        ]
        chosen = f"turn_glance_side {min(small)}" if small else f"none ({side} px stays)"
        print(
            f"# smaller glance at bar {bar:g}: {chosen} (within the drops, settling >= "
            f"{SETTLED_SHARE:g} of the {side} px glance's on every set)"
        )
    if args.rechecks:
        rechecks(args.rechecks, base, sets, saved, {s: glanced[side, s] for s in args.sets})


def rechecks(
    values: list[float],
    base: EstimatorConfig,
    sets: dict[str, PhotoSet],
    saved: dict[str, tuple[np.ndarray, np.ndarray]],
    glanced: dict[str, np.ndarray],
) -> None:
    """The rule of docs/experiments/2026-12-24-fewer-rechecks.md: ``turn_recheck`` lowered (the
    other squares asked less often), at the shipped glance, against the shipped decision."""
    print(
        "| recheck | set | upright photos asking the other squares | found 1 / 2 / 3 | drop 1 / 2 / 3 "
        "| upright turned |"
    )
    print("|---|---|---|---|---|---|")
    weights = (base.classifier_turn_weight, base.head_turn_weight)
    shipped = {s: decisions(base, saved[s], None, glance=glanced[s]) for s in sets}
    passing = []
    for value in sorted({base.turn_recheck, *values}, reverse=True):
        config = replace(base, turn_recheck=value)
        ok = True
        for spec, photos in sets.items():
            keep = photos.strict
            turns = decisions(config, saved[spec], None, glance=glanced[spec])
            found = (turns[keep] == np.arange(4)).mean(0)[1:]
            drop = (shipped[spec][keep] == np.arange(4)).mean(0)[1:] - found
            centres = saved[spec][0][keep]
            asking = np.mean(
                [
                    glance_decision(g, None, config) is None
                    and combine_turn_probabilities(c, None, weights, config.turn_prior)[0] < value  # type: ignore[index]
                    for g, c in zip(glanced[spec][keep, 0], centres, strict=True)
                ]
            )
            false = int((turns[keep, 0] != 0).sum())
            print(
                f"| {value:g} | {photos.name} | {asking:.3f} | {' / '.join(f'{x:.3f}' for x in found)} "
                f"| {' / '.join(f'{x:.3f}' for x in drop)} | {false} |"
            )
            ok = ok and false == 0 and bool(drop.max() <= MAX_TURN_DROP + 1e-12)
            ok = ok and bool(drop.mean() <= MAX_MEAN_DROP + 1e-12)
        if ok:
            passing.append(value)
    chosen = f"turn_recheck {min(passing):g}" if passing else "none"
    print(f"# lowest recheck within the drops and with no upright photo turned on every set: {chosen}")


if __name__ == "__main__":
    main()
