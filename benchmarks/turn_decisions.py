"""The quarter-turn decision replayed over its settings, from each photo's saved classifier answers.

Run: ``python -m benchmarks.turn_decisions --sets ../shared/realdata/upright_photos:val
../shared/realdata/{pano_crops_dev,yud_train,sunrgbd} --weights 1.5 2 2.25 2.5 3 --thresholds 0.9
0.99 0.998`` (a set: a folder in the manifest format, or a split of an upright-photos folder,
:func:`benchmarks.common.photo_set`). Each quarter-turn classifier of ``--models``
(registry names or checkpoints; default the shipped one) is asked once per photo of each set, as
the estimator asks it (:meth:`uprightnet.inference.Estimator.turn_probabilities`: the centre
square, and all ``orientation_views`` squares, or ``--views`` of them). Its four looks at every
turn of a square make its answer for the photo turned by ``t`` the upright photo's answer rolled
by ``t`` (up to resampling), so the answers for every turn come from one pass; the estimator's own decision
(:func:`uprightnet.inference.turn_decision`) is then made for every setting of the grid: the
classifier's weight (``--weights``), a second classifier's answer (over all its views) in the
place of the network's orientation head (``--second-weights``, with two ``--models``), the
threshold and the prior over the turns (``--priors``). Prints, per
setting and set, how many upright photos are turned (of the strict count: an upright-photos set's
ambiguous photos left out; and of all), the share of turned photos found (1, 2, 3 counter-clockwise
quarter-turns, strict) and of turned photos turned the wrong way: swept over the thresholds, the
curve of found against false turns. ``--line-rule`` replays the line evidence beside it (no
quarter-turn of a photo with a strong vertical family as stored unless the decision is sure).
``benchmarks.turns`` measures the same decision end to end, with the estimate's error; this one
sets its weights in seconds once the answers are saved (``--cache``).
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.common import PhotoSet, header, photo_segments, photo_set
from uprightnet.data.images import load_image
from uprightnet.inference import Estimator, EstimatorConfig, glance_decision, turn_decision
from uprightnet.inference.turns import axis_line_strength, line_supported_turn
from uprightnet.registry import DEFAULT_ORIENTATION_MODEL, resolve


def answers(
    model: str, photos: PhotoSet, side: int, mirror: bool = False, views: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 4)`` the classifier's answers for each upright photo's centre square and ``(N, 4)``
    for all its views, as the estimator asks, its squares resized to ``side`` pixels (``mirror``:
    :attr:`~uprightnet.inference.EstimatorConfig.orientation_mirror`; ``views``: how many squares,
    :attr:`~uprightnet.inference.EstimatorConfig.orientation_views` by default)."""
    config = EstimatorConfig(
        method="network", orientation_model=model, orientation_side=side, orientation_mirror=mirror
    )
    if views is not None:
        config = replace(config, orientation_views=views)
    estimator = Estimator(config)
    centres, every = [], []
    for path in photos.paths:
        rgb = load_image(path).rgb
        centre = estimator.turn_probabilities(rgb, views=1)
        centres.append(centre)
        every.append(estimator.turn_probabilities(rgb, centre=centre))
    return np.array(centres), np.array(every)


def glances(model: str, photos: PhotoSet, side: int) -> np.ndarray:
    """``(N, 4, 4)`` the classifier's one look (:attr:`EstimatorConfig.turn_glance`) at the centre
    square of each upright photo turned by 0-3 counter-clockwise quarter-turns, as the estimator
    asks it of the turned photo, the square resized to ``side`` pixels."""
    config = EstimatorConfig(method="network", orientation_model=model, orientation_side=side)
    estimator = Estimator(config)
    out = []
    for path in photos.paths:
        rgb = load_image(path).rgb
        out.append([estimator.turn_probabilities(np.rot90(rgb, t), views=1, looks=1) for t in range(4)])
    return np.array(out)


def line_strengths(photos: PhotoSet) -> np.ndarray:
    """``(N, 2)`` :func:`axis_line_strength` of each upright photo's segments, found as the
    estimator finds them (``EstimatorConfig.lines_max_pixels``)."""
    return np.array([axis_line_strength(*photo_segments(path)) for path in photos.paths])


def cached(
    cache: Path | None, stem: str, identity: str, compute: Callable[[], dict[str, np.ndarray]]
) -> dict[str, np.ndarray]:
    """``compute()``'s arrays, read from or written to ``cache`` (a folder) when given, as
    ``STEM--DIGEST.npz``, the digest that of ``identity``: what else would give other arrays."""
    if cache is None:
        return compute()
    digest = hashlib.sha256(identity.encode()).hexdigest()[:12]
    path = cache / f"{stem}--{digest}.npz"
    if path.is_file():
        with np.load(path) as saved:
            return dict(saved)
    arrays = compute()
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)  # type: ignore[arg-type]
    return arrays


def classifier_identity(model: str, photos: PhotoSet, side: int) -> str:
    """What makes a classifier's saved answers what they are: the model file's path, size and
    time, the side of its squares and the photos' paths."""
    weights = resolve(model)
    stat = weights.stat()
    identity = "|".join([str(weights.resolve()), str(stat.st_size), str(stat.st_mtime_ns), str(side)])
    return identity + "|" + "|".join(str(path.resolve()) for path in photos.paths)


def cached_answers(
    model: str,
    photos: PhotoSet,
    side: int,
    cache: Path | None,
    mirror: bool = False,
    views: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`answers`, :func:`cached` under the model's file name (or registry name), the set's
    name and the side (and ``mirror``), by the model file's path, size and time and the photos'
    paths: another file or set of the same name is asked anew."""
    more = ("|mirror" if mirror else "") + (f"|views {views}" if views is not None else "")
    identity = classifier_identity(model, photos, side) + more

    def compute() -> dict[str, np.ndarray]:
        centres, found = answers(model, photos, side, mirror, views)
        return {"centres": centres, "views": found}

    stem = f"{Path(model).stem}--{photos.name.replace(':', '-')}--{side}" + ("--mirror" if mirror else "")
    stem += f"--views{views}" if views is not None else ""
    saved = cached(cache, stem, identity, compute)
    return saved["centres"], saved["views"]


def cached_glances(model: str, photos: PhotoSet, side: int, cache: Path | None) -> np.ndarray:
    """:func:`glances`, :func:`cached` as :func:`cached_answers` is."""
    identity = classifier_identity(model, photos, side)
    stem = f"glances--{Path(model).stem}--{photos.name.replace(':', '-')}--{side}"
    return cached(cache, stem, identity, lambda: {"glances": glances(model, photos, side)})["glances"]


def cached_lines(photos: PhotoSet, cache: Path | None) -> np.ndarray:
    """:func:`line_strengths`, :func:`cached` by the photos' paths."""
    identity = "|".join(str(path.resolve()) for path in photos.paths)
    stem = f"lines--{photos.name.replace(':', '-')}"
    return cached(cache, stem, identity, lambda: {"strengths": line_strengths(photos)})["strengths"]


def decisions(
    config: EstimatorConfig,
    first: tuple[np.ndarray, np.ndarray],
    second: tuple[np.ndarray, np.ndarray] | None,
    lines: np.ndarray | None = None,
    line_rule: tuple[float, float] | None = None,
    glance: np.ndarray | None = None,
) -> np.ndarray:
    """``(N, 4)`` the turn the decision finds for each photo turned by 0-3 quarter-turns.

    ``glance``: :func:`glances` of the photos, for ``config.turn_glance``'s first look
    (:func:`~uprightnet.inference.glance_decision`), asked before the rest where given.

    ``line_rule`` ``(strength, sure)`` with ``lines`` (:func:`line_strengths` of the upright
    photos): a quarter-turn is not made where the photo as stored has a strong vertical family
    (its segments along the columns at least ``strength`` diagonals and twice those along the
    rows) unless the decision's probability of it is at least ``sure``."""
    count = len(first[0])
    out = np.zeros((count, 4), int)
    for t, i in itertools.product(range(4), range(count)):
        centre, views = (np.roll(a[i], t) for a in first)
        other = None if second is None else np.roll(second[1][i], t)
        if glance is not None and glance_decision(glance[i, t], other, config) is not None:
            continue  # settled upright at a glance (out[i, t] stays 0)
        turn, probs = turn_decision(centre, other, config, lambda v=views: v)  # type: ignore[misc]
        if turn == 0 and probs is not None and lines is not None and config.turn_line_support is not None:
            turn = line_supported_turn(probs, lines[i] if t % 2 == 0 else lines[i][::-1], config)
        if line_rule is not None and lines is not None and turn % 2 == 1 and probs is not None:
            vertical, horizontal = lines[i] if t % 2 == 0 else lines[i][::-1]  # as stored
            if vertical >= line_rule[0] and vertical >= 2 * horizontal and probs[turn] < line_rule[1]:
                turn = 0
        out[i, t] = turn
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True, help="sets of upright photos")
    parser.add_argument(
        "--models", nargs="+", default=[DEFAULT_ORIENTATION_MODEL], help="one or two classifiers"
    )
    parser.add_argument("--weights", type=float, nargs="+", default=[EstimatorConfig.classifier_turn_weight])
    parser.add_argument(
        "--second-weights", type=float, nargs="+", default=[0.0], help="the second classifier's weight"
    )
    parser.add_argument("--thresholds", type=float, nargs="+", default=[EstimatorConfig.turn_threshold])
    parser.add_argument(
        "--priors",
        nargs="+",
        default=[",".join(f"{p:g}" for p in EstimatorConfig.turn_prior)],
        help="turn priors to try, each four comma-separated numbers (0-3 quarter-turns)",
    )
    parser.add_argument("--cache", type=Path, default=None, help="a folder for the saved answers")
    parser.add_argument(
        "--line-rule",
        type=float,
        nargs=2,
        metavar=("STRENGTH", "SURE"),
        default=None,
        help="also replay the line rule: no quarter-turn of a photo whose segments along its columns "
        "reach STRENGTH diagonals (and twice those along its rows) below probability SURE",
    )
    parser.add_argument(
        "--line-support",
        type=float,
        nargs=2,
        metavar=("STRENGTH", "PROB"),
        default=EstimatorConfig.turn_line_support,
        help="also make the quarter-turns the lines support (EstimatorConfig.turn_line_support; "
        f"default {EstimatorConfig.turn_line_support})",
    )
    parser.add_argument("--no-line-support", action="store_true", help="the decision without it")
    parser.add_argument(
        "--side", type=int, default=EstimatorConfig.orientation_side, help="the classifier's squares, pixels"
    )
    parser.add_argument(
        "--mirror",
        action="store_true",
        help="the four looks at the mirrored squares too (orientation_mirror)",
    )
    parser.add_argument(
        "--views", type=int, default=None, help="squares asked past a glance (orientation_views)"
    )
    args = parser.parse_args()
    if len(args.models) > 2:
        parser.error("--models takes one or two classifiers")
    try:
        priors = [tuple(float(x) for x in p.split(",")) for p in args.priors]
        for prior in priors:
            replace(EstimatorConfig(), turn_prior=prior)  # type: ignore[arg-type]  # checks it
    except ValueError as error:
        parser.error(f"--priors: {error}")
    print(header("the quarter-turn decision over its settings"))
    print(f"# models {' + '.join(args.models)}, squares of {args.side} px, mirrored looks {args.mirror}")
    sets = {spec: photo_set(spec) for spec in args.sets}  # each manifest read once
    saved = {
        (m, s): cached_answers(m, sets[s], args.side, args.cache, args.mirror, args.views)
        for m in args.models
        for s in args.sets
    }
    support = None if args.no_line_support or args.line_support is None else tuple(args.line_support)
    print(f"# line support {support}")
    lines = {s: cached_lines(sets[s], args.cache) for s in args.sets} if args.line_rule or support else {}
    rules = [None, tuple(args.line_rule)] if args.line_rule else [None]
    columns = [
        "prior",
        "weight",
        "second",
        "threshold",
        "line rule",
        "set",
        "n strict / all",
        "upright turned, strict / all",
    ]
    print("| " + " | ".join([*columns, "found 1 / 2 / 3", "turned wrongly"]) + " |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    second_weights = args.second_weights if len(args.models) == 2 else [0.0]
    grid = itertools.product(priors, args.weights, second_weights, args.thresholds, rules)
    clean: list[tuple[float, float, bool, str]] = []  # found on the first set, threshold, no rule, setting
    for prior, weight, second_weight, threshold, rule in grid:
        config = replace(
            EstimatorConfig(),
            classifier_turn_weight=weight,
            head_turn_weight=second_weight,
            turn_threshold=threshold,
            turn_prior=prior,  # type: ignore[arg-type]
            turn_line_support=support,  # type: ignore[arg-type]
        )
        prior_name = ", ".join(f"{p:g}" for p in prior)
        rule_name = "-" if rule is None else f"{rule[0]:g} / {rule[1]:g}"
        no_false, first_found = True, 0.0
        for spec in args.sets:
            first = saved[args.models[0], spec]
            second = saved[args.models[1], spec] if len(args.models) == 2 else None
            turns, keep = decisions(config, first, second, lines.get(spec), rule), sets[spec].strict
            false_all = int((turns[:, 0] != 0).sum())
            false_strict = int((turns[keep, 0] != 0).sum())
            found = (turns[keep] == np.arange(4)).mean(0)
            wrong = ((turns[keep, 1:] != 0) & (turns[keep, 1:] != np.arange(1, 4))).mean()
            print(
                f"| {prior_name} | {weight:g} | {second_weight:g} | {threshold:g} | {rule_name} "
                f"| {sets[spec].name} "
                f"| {int(keep.sum())} / {len(keep)} | {false_strict} / {false_all} "
                f"| {found[1]:.3f} / {found[2]:.3f} / {found[3]:.3f} | {wrong:.3f} |"
            )
            no_false = no_false and false_strict == 0
            first_found = first_found if spec != args.sets[0] else float(found[1:].mean())
        if no_false:
            setting = (
                f"prior {prior_name}, weight {weight:g}, second {second_weight:g}, threshold {threshold:g}, "
                f"line rule {rule_name}"
            )
            clean.append((first_found, threshold, rule is None, setting))
    if clean:  # the rule of docs/experiments/2026-12-23-classifier-on-upright-photos.md
        found, _, _, setting = max(clean)  # ties: the higher threshold, then without the line rule
        name = sets[args.sets[0]].name
        print(f"# chosen: {setting}: no upright photo turned (strict) on any set; of the turned")
        print(
            f"# photos of {name}, {found:.3f} found (mean of 1-3 quarter-turns; ties: the higher "
            "threshold, then no line rule)"
        )
    else:
        print("# chosen: none (every setting turns an upright photo of some set)")


if __name__ == "__main__":
    main()
