"""Focal length from line segments: the focal whose Manhattan frame explains the segments best.

For each candidate focal length (fields of view across the photo's long side from ``min_fov_deg``
to ``max_fov_deg``, evenly spaced in log focal: a camera held upright has the same candidates as
held level) the line fit of :mod:`uprightnet.lines.fit` runs with the principal point at the image
centre (all candidates in one batch, :func:`~uprightnet.lines.fit.fit_up_each`), and
:func:`~uprightnet.lines.fit.manhattan_cost` scores how well the up vector and the
orthogonal horizontal axes explain all segments; only the right focal length makes the three
vanishing directions orthogonal. Where the caller gives a typical focal length (the estimator's
default), ``prior_weight * log(f / f_typical)^2`` is added to the cost: the cost is often flat and
jagged across a wide range, and without it a spurious minimum at the range's end wins. The
minimum is refined by a parabola through its neighbours (in log focal). Where the cost itself is
flat (no horizontal vanishing point, or too few segments), the focal length is not identifiable
and ``None`` is returned.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from uprightnet.geometry.camera import centred_intrinsics, focal_for_fov
from uprightnet.lines.fit import LineConfig, fit_up_each, manhattan_costs

__all__ = ["FocalEstimate", "FocalSearch", "focal_from_fov", "intrinsics", "search_focal"]


@dataclass(frozen=True)
class FocalSearch:
    """Settings of :func:`search_focal`."""

    min_fov_deg: float = 30.0
    """The narrowest candidate: field of view across the photo's long side, degrees."""
    max_fov_deg: float = 120.0
    """The widest candidate, likewise."""
    steps: int = 16
    min_contrast: float = 0.03
    """The cost's range over the candidates must exceed this (of the cap) to trust the minimum."""
    min_segments: int = 10
    max_from_prior_sigmas: float = 2.0
    """A candidate whose fit lies farther than this many prior sigmas from the prior explains
    nothing (a spurious Manhattan frame at a wrong focal length can otherwise score best)."""
    prior_weight: float = 0.1
    """Weight of ``log(f / f_typical)^2`` added to each candidate's cost (the cost is a mean in
    [0, 1]; at twice the typical focal length 0.1 adds 0.048), where the caller gives
    ``typical_focal_px``. Set on held-out panorama crops of three shapes (0.05-0.4 tried), our
    rooms and our streets."""
    outer_steps: int | None = None
    """The candidates' line fits' outer steps; ``None``: the line fit's own
    (:class:`~uprightnet.lines.fit.LineConfig`). One step makes the search 30% faster (370 -> 260 ms), but
    moved SUN RGB-D's median without ``K`` by 0.12 deg
    (docs/experiments/2026-12-23-a-cheaper-focal-search.md)."""
    irls_steps: int | None = None
    """Likewise, the robust fit's steps."""
    sigma_scale: float = 0.38
    """The standard deviation of ``log f`` is ``sigma_scale / sqrt(c'')``, ``c''`` the cost's
    curvature in ``log f`` at its minimum (with the prior's): set so that the estimated focal
    lengths of 131 held-out panorama crops fall within one sigma of the truth 68% of the time
    (0.69 within one, 0.83 within two: the tail is heavier than a Gaussian's;
    docs/experiments/2026-12-23-focal-uncertainty.md)."""

    coarse: int = 0
    """0: every candidate's fit. ``k`` >= 1: every other candidate first, then the neighbours of
    the ``k`` best of those and of the best so far (about 10 fits for 1 instead of 16; the
    flatness test and the refinement on the candidates fitted;
    docs/experiments/2026-12-24-a-coarse-focal-search.md)."""

    def __post_init__(self) -> None:
        if not isinstance(self.coarse, int) or self.coarse < 0:
            raise ValueError(f"coarse must be an integer >= 0, got {self.coarse!r}")
        if not 0 < self.min_fov_deg < self.max_fov_deg < 180:
            raise ValueError(
                f"need 0 < min_fov_deg < max_fov_deg < 180, got {self.min_fov_deg}, {self.max_fov_deg}"
            )
        if self.steps < 3:
            raise ValueError(f"steps must be at least 3, got {self.steps!r}")
        if not (math.isfinite(self.prior_weight) and self.prior_weight >= 0):
            raise ValueError(f"prior_weight must be a number >= 0, got {self.prior_weight!r}")

    def spread_log(self) -> float:
        """The standard deviation of ``log f`` of a focal length spread evenly in ``log f`` over
        the candidates' range (``min_fov_deg`` to ``max_fov_deg``): the uncertainty of a focal
        length assumed where the lines give none (0.54 for 30-120 degrees)."""
        wide, narrow = (math.tan(math.radians(d) / 2) for d in (self.max_fov_deg, self.min_fov_deg))
        return math.log(wide / narrow) / math.sqrt(12)


def focal_from_fov(fov_deg: float, width: int, height: int) -> float:
    """The focal length (pixels) whose field of view across the image's long side is ``fov_deg``."""
    return float(focal_for_fov(np.float64(math.radians(fov_deg)), max(width, height)))


def intrinsics(focal_px: float, width: int, height: int) -> np.ndarray:
    """``K`` with square pixels and the principal point at the image centre (pixel-centre convention)."""
    return centred_intrinsics(np.float64(focal_px), width, height)


@dataclass(frozen=True)
class FocalEstimate:
    """A focal length (pixels) from the segments and the standard deviation of its logarithm."""

    focal: float
    sigma_log: float


def search_focal(
    segments: np.ndarray,
    size: tuple[int, int],
    prior: np.ndarray | None = None,
    prior_sigma_deg: float = 10.0,
    config: LineConfig | None = None,
    search: FocalSearch | None = None,
    typical_focal_px: float | None = None,
) -> FocalEstimate | None:
    """The focal length (pixels) that makes the segments' Manhattan frame most consistent, with
    the standard deviation of its logarithm (:attr:`FocalSearch.sigma_scale`; at the end of the
    range or with a flat cost, half the range's), or ``None``.

    Args:
        segments: ``(N, 4)`` pixels.
        size: ``(width, height)``.
        prior: ``(3,)`` prior up vector for the line fit (the network's), or ``None``.
        prior_sigma_deg: its standard deviation.
        config: the line fit's settings.
        search: the candidates' range and the weight of ``typical_focal_px``.
        typical_focal_px: the focal length a photo most likely has (the caller's default), the
            centre of a weak prior in log focal; ``None``: no prior.
    """
    search = search or FocalSearch()
    # each candidate's fit stays near the prior (a far search would only add spurious frames) and
    # keeps every vanishing point: at a wrong focal length they leave the horizon, which is what
    # the cost is to see, not to have checked away
    config = replace(
        config or LineConfig(),
        far_from_prior_deg=None,
        vanishing_check_sigmas=None,
    )
    if search.outer_steps is not None:
        config = replace(config, outer_steps=search.outer_steps)
    if search.irls_steps is not None:
        config = replace(config, irls_steps=search.irls_steps)
    if typical_focal_px is not None and not (math.isfinite(typical_focal_px) and typical_focal_px > 0):
        raise ValueError(f"typical_focal_px must be a positive number, got {typical_focal_px!r}")
    width, height = size
    if len(segments) < search.min_segments or width < 2:
        return None
    f_lo, f_hi = (focal_from_fov(h, width, height) for h in (search.max_fov_deg, search.min_fov_deg))
    focals = np.geomspace(f_lo, f_hi, search.steps)
    u0 = None if prior is None else np.asarray(prior, dtype=np.float64) / np.linalg.norm(prior)
    reach = math.cos(math.radians(search.max_from_prior_sigmas * prior_sigma_deg))
    penalty = np.zeros(len(focals))
    if typical_focal_px is not None:
        penalty = search.prior_weight * np.log(focals / typical_focal_px) ** 2
    cost = np.ones(len(focals))
    fitted = np.zeros(len(focals), dtype=bool)

    def fit_at(indices: Iterable[int]) -> None:
        todo = sorted({k for k in indices if 0 <= k < len(focals) and not fitted[k]})
        if not todo:
            return
        fitted[todo] = True
        Ks = centred_intrinsics(focals[todo], width, height)  # (B, 3, 3)
        fits, used = fit_up_each(segments, Ks, size, prior, prior_sigma_deg, config)  # in one batch
        usable = [
            b
            for b, fit in enumerate(fits)
            if fit.lines_used and len(fit.vanishing) and (u0 is None or float(fit.up @ u0) >= reach)
        ]
        cost[todo] = 1.0
        if usable:
            cost[[todo[b] for b in usable]] = manhattan_costs(
                [fits[b] for b in usable], used, Ks[usable], config
            )

    if search.coarse:
        even = np.arange(0, len(focals), 2)
        fit_at(even.tolist())
        for k in even[np.argsort((cost + penalty)[even], kind="stable")[: search.coarse]]:
            fit_at((int(k) - 1, int(k) + 1))
        best = int(np.argmin(np.where(fitted, cost + penalty, np.inf)))
        fit_at((best - 1, best + 1))
    else:
        fit_at(range(len(focals)))
    seen = cost[fitted]
    if not np.isfinite(seen).all() or seen.max() - seen.min() < search.min_contrast:
        return None
    c = np.where(fitted, cost + penalty, np.inf)  # a candidate not fitted is never the minimum
    i = int(np.argmin(c))
    log_f = np.log(focals)
    wide = float(log_f[-1] - log_f[0]) / 2
    if 0 < i < len(c) - 1:
        y0, y1, y2 = c[i - 1], c[i], c[i + 1]
        denom = y0 - 2 * y1 + y2
        if denom > 0:
            offset = 0.5 * (y0 - y2) / denom  # in steps, within (-1, 1) at a strict minimum
            step = log_f[i + 1] - log_f[i]
            curvature = denom / step**2  # the cost's second derivative in log f
            sigma = min(search.sigma_scale / math.sqrt(curvature), wide)
            return FocalEstimate(float(math.exp(log_f[i] + float(np.clip(offset, -1, 1)) * step)), sigma)
    return FocalEstimate(float(focals[i]), wide)
