"""Speed of the line fit alone: ``fit_up`` with ``K`` and the focal search without it.

Run: ``python -m benchmarks.fit_speed [--image PHOTO] [--repeats 20]``. On the segments of one
photo (by default the 640x480 photo of ``benchmarks.hybrid``: the first of
``../shared/realdata/yud_train`` when that folder exists, else a synthetic room rendered on the
spot), with the network's answer as the prior exactly as the hybrid has it, prints the median
milliseconds of one :func:`~uprightnet.lines.fit.fit_up` (the photo's ``K``, or the default focal
length for ``--image``) and of one :func:`~uprightnet.lines.focal.search_focal` (16 line fits in one batch),
how many times each calls the solver, and the time of one such call (a 3x3 problem). The first
two are the solver stage of the hybrid without the network's second looks, apart from the network
and LSD, whose time on this shared host varies more than the fit's.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch

import uprightnet.lines.fit as fit_module
from benchmarks.common import header, time_call
from benchmarks.hybrid import default_image
from uprightnet.data.images import load_image
from uprightnet.geometry import solve_unit_norm_lstsq
from uprightnet.geometry.solver import solve_unit_norm_lstsq_numpy
from uprightnet.inference import Estimator, EstimatorConfig
from uprightnet.lines.detect import detect_segments
from uprightnet.lines.fit import fit_up
from uprightnet.lines.focal import intrinsics, search_focal


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--image", default=None)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.image:
            image, K = Path(args.image), None
        else:
            image, K = default_image(Path(tmp))
        rgb = load_image(image).rgb
    h, w = rgb.shape[:2]
    estimator = Estimator(EstimatorConfig())
    config = estimator.config
    K = np.asarray(K if K is not None else intrinsics(estimator.default_focal(w, h), w, h))
    prior = estimator.estimate(rgb, K=K).network_up
    segments = detect_segments(rgb, scale=config.lsd_scale, strips=config.lsd_strips)
    Kt = torch.from_numpy(K)

    def one_fit() -> object:
        return fit_up(segments, Kt, (w, h), prior, config.prior_sigma_deg, config.lines)

    def search() -> object:
        return search_focal(
            segments,
            (w, h),
            prior,
            config.prior_sigma_deg,
            config.lines,
            config.focal,
            estimator.default_focal(w, h),
        )

    solver = fit_module.solve_unit_norm_lstsq_numpy
    calls = [0]

    def counted(*a: object, **k: object) -> object:
        calls[0] += 1
        return solver(*a, **k)  # type: ignore[arg-type]

    counts = []
    for fn in (one_fit, search):
        fit_module.solve_unit_norm_lstsq_numpy = counted  # type: ignore[assignment]
        try:
            calls[0] = 0
            fn()
            counts.append(calls[0])
        finally:
            fit_module.solve_unit_norm_lstsq_numpy = solver
    print(header(f"the line fit alone on {image.name} ({w}x{h}, {len(segments)} segments)"))
    print("| what | ms (median) | solver calls |")
    print("|---|---|---|")
    print(f"| fit_up with K | {time_call(one_fit, args.repeats) * 1e3:.1f} | {counts[0]} |")
    A = torch.randn(40, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    H, g = A.T @ A, A.T @ torch.ones(40, dtype=torch.float64)
    one = time_call(lambda: solve_unit_norm_lstsq(H, g), args.repeats * 50)
    print(f"| one solver call (3x3, tensors) | {one * 1e3:.3f} | 1 |")
    Hn, gn = H.numpy(), g.numpy()
    one = time_call(lambda: solve_unit_norm_lstsq_numpy(Hn, gn), args.repeats * 50)
    print(f"| one solver call (3x3, numpy: the fit's) | {one * 1e3:.3f} | 1 |")
    repeats = max(args.repeats // 8, 2)
    print(f"| search_focal (16 fits in one batch) | {time_call(search, repeats) * 1e3:.1f} | {counts[1]} |")


if __name__ == "__main__":
    main()
