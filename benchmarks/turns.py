"""Photos taken sideways or upside down, without EXIF to say so: does the estimate find the turn?

Run: ``python -m benchmarks.turns --sets ../shared/realdata/upright_photos:val
../shared/realdata/{pano_crops_dev,yud_train,sunrgbd}`` (a set: a folder in the manifest format,
or a split of an upright-photos folder, :func:`benchmarks.common.photo_set`). Every photo of each
set is turned by 0, 1, 2 and 3 quarter-turns counter-clockwise (``numpy.rot90``, so a roll near
-90 k deg) and estimated (``hybrid`` by default; with the set's ``K`` turned the same way, or
``--intrinsics none``; a set with no truth gets the estimator's default field of view, which the
turn decision does not read). Prints, per set and turn, how often the estimate reports the right turn,
how many upright photos are turned (strict: an upright-photos set's ambiguous ones left out), how
often a photo is marked ``orientation_doubt`` (for an upright one, needlessly; for a turned one,
where the turn was not found), and, where the set has truth, the angular error against the turned
ground truth (mean / median, degrees).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from benchmarks.common import header, photo_set, turned_photo
from uprightnet.data.images import load_image
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.lines.focal import intrinsics
from uprightnet.methods import METHODS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", required=True)
    parser.add_argument("--method", default="hybrid", choices=METHODS)
    parser.add_argument("--intrinsics", default="manifest", choices=("manifest", "none"))
    parser.add_argument("--checkpoint", default=None, help="the network (default: the shipped model)")
    parser.add_argument(
        "--orientation-model",
        default=EstimatorConfig.orientation_model,
        help="the quarter-turn classifier (default: the shipped one); 'none': the network's own head",
    )
    parser.add_argument("--threshold", type=float, default=EstimatorConfig.turn_threshold)
    parser.add_argument(
        "--classifier-weight",
        type=float,
        default=EstimatorConfig.classifier_turn_weight,
        help="weight of the quarter-turn classifier's answer (1: as it says)",
    )
    parser.add_argument(
        "--views",
        type=int,
        default=EstimatorConfig.orientation_views,
        help="squares along the photo's long side the classifier looks at",
    )
    parser.add_argument(
        "--head-weight",
        type=float,
        default=EstimatorConfig.head_turn_weight,
        help="weight of the network's own orientation head beside the classifier (0: the classifier alone)",
    )
    parser.add_argument(
        "--turn-prior",
        type=float,
        nargs=4,
        default=EstimatorConfig.turn_prior,
        help="how often photos come turned by 0-3 quarter-turns (1 1 1 1: no prior)",
    )
    parser.add_argument(
        "--recheck",
        type=float,
        default=EstimatorConfig.turn_recheck,
        help="EstimatorConfig.turn_recheck: below it the centre's answer sends for the other squares",
    )
    parser.add_argument("--limit", type=int, default=None, help="at most this many photos per set")
    args = parser.parse_args()
    orientation = None if args.orientation_model in (None, "none") else args.orientation_model
    estimator = Estimator(
        EstimatorConfig(
            method=args.method,
            model=args.checkpoint,
            orientation_model=orientation,
            turn_threshold=args.threshold,
            classifier_turn_weight=args.classifier_weight,
            orientation_views=args.views,
            head_turn_weight=args.head_weight,
            turn_prior=tuple(args.turn_prior),
            turn_recheck=args.recheck,
        )
    )
    weights = f"weight {args.classifier_weight:g}; head weight {args.head_weight:g}"
    by = f"{orientation} ({args.views} views, {weights})" if orientation else "the network's head"
    by += f", turn prior {' '.join(f'{x:g}' for x in args.turn_prior)}, threshold {args.threshold:g}"
    by += f", recheck {args.recheck:g}"
    print(header(f"turned photos, {args.method}, intrinsics {args.intrinsics}, turns told by {by}"))
    columns = "set | turn | n | turn found | upright turned / turned wrongly | in doubt | not found, in doubt"
    print(f"| {columns} | mean | median |")
    print("|---|---|---|---|---|---|---|---|---|")
    for spec in args.sets:
        photos = photo_set(spec)
        count = len(photos.paths) if args.limit is None else min(args.limit, len(photos.paths))
        images = [load_image(path).rgb for path in photos.paths[:count]]
        strict = photos.strict[:count]
        for turn in range(4):
            found, wrong, doubt, missed_doubt, errors = 0, 0, 0, 0, []
            for i, loaded in enumerate(images):
                if not strict[i]:
                    continue
                h, w = loaded.shape[:2]
                # no truth: the estimator's own default, which the turn decision does not read
                K0 = photos.K[i] if photos.K is not None else intrinsics(estimator.default_focal(w, h), w, h)
                photo, K_t, R = turned_photo(loaded, K0, turn)
                K = K_t if args.intrinsics == "manifest" or photos.K is None else None
                est = estimator.estimate(photo, K=K)
                found += est.turned == turn
                wrong += est.turned not in (turn, 0)  # for turn 0: any turn at all
                doubt += est.orientation_doubt
                missed_doubt += est.orientation_doubt and est.turned != turn
                if photos.up is not None:
                    truth = R @ photos.up[i]
                    errors.append(math.degrees(math.acos(float(np.clip(est.up @ truth, -1, 1)))))
            n = int(strict.sum())
            e = np.array(errors)
            missed = f"{missed_doubt / (n - found):.2f}" if turn and n > found else "-"
            mean, median = (f"{e.mean():.2f}", f"{np.median(e):.2f}") if len(e) else ("-", "-")
            wrongly = f"{wrong}" if turn == 0 else f"{wrong / n:.2f}"
            print(
                f"| {photos.name} | {turn} | {n} | {found / n:.2f} | {wrongly} | {doubt / n:.2f} | "
                f"{missed} | {mean} | {median} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
