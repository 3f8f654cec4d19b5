"""The up vector from line segments, with an optional prior (the network's answer), in one solver.

Method (per image; every solve is :func:`uprightnet.geometry.solve_unit_norm_lstsq`, in its numpy
form :func:`~uprightnet.geometry.solver.solve_unit_norm_lstsq_numpy` inside the robust fit):
    1. **Vertical candidates**: segments whose image direction is within ``fine_gate_deg`` of the
       direction towards the prior's vertical vanishing point ``K u0``; where that fit is weak or
       keeps the prior (a prior far off), or is less precise than ``fine_sigma_deg``, steps 1-5
       are made again with the wider ``gate_deg``, whose fit is taken if it is strong and the
       first is weak or ``wide_precision_ratio`` times less precise (or kept the prior).
    2. **Hypotheses** (RANSAC): the up vectors ``m_i x m_j`` of random candidate pairs (and the
       prior itself) within ``max_from_prior_deg`` of the prior (``max_from_level_deg`` of a level
       camera without one), scored by the length of the candidates they explain.
    3. **IRLS**: minimise ``sum_j c_j (m_j . u)^2 - 2 kappa u0 . u`` with ``c_j = w_j / s_j^2``:
       ``s_j`` the segment's residual standard deviation (end-point noise through
       :func:`~uprightnet.geometry.lines.segment_residual_std`, plus a structural floor) and ``w_j``
       the Cauchy weight of its normalised residual; ``kappa = 1 / prior_sigma^2`` (radians).
    4. **Horizontal vanishing points**: the other segments' horizontal directions ``m x u`` are
       clustered by azimuth modulo 90 degrees (a Manhattan scene); each cluster's vanishing
       direction ``d`` is fitted by the same IRLS and adds ``(d . u)^2 / var(d . u)`` to the
       up-vector problem (``var`` with a floor, ``sigma_vanishing_deg``), unless it lies farther
       from the horizon plane of the first fit of step 3 (verticals and prior alone) than
       ``vanishing_check_sigmas`` combined standard deviations (a sloping family: a ceiling's,
       a staircase's). Steps 3-4 alternate ``outer_steps`` times.
    5. **Uncertainty**: the covariance on the sphere from the Hessian of the final objective
       (:mod:`uprightnet.geometry.uncertainty`), scaled up by the residuals' variance factor when
       the segments scatter more than the noise model says; the standard deviations of pitch and
       roll get a systematic floor (``sigma_floor_deg``).
    6. **Far search** (a prior badly off: the network fooled by an unusual scene): hypotheses from
       pairs of all segments between ``gate_deg`` and ``far_from_prior_deg`` from the prior; where
       the best explains ``far_support_ratio`` times the segment length the fit of steps 1-5 does,
       steps 1-5 are made again around it, and that fit, if strong, still explaining that much
       more, and explaining more with its whole frame (up and horizontal vanishing directions,
       ``far_frame_ratio``) than the first fit's frame, is the answer (its ``reason`` says how
       far it is from the prior).

An image with fewer than ``min_vertical`` vertical inliers and no horizontal vanishing point keeps
the prior (flagged weak), and so does one whose lines disagree with the prior by more than
``disagree_sigmas`` combined standard deviations.

**Doubt** (the answer is kept; :attr:`LineFit.doubt` says why it is not to be trusted and
:attr:`LineFit.rival` is the other answer, whose distance the caller's uncertainty is to cover):
the answer is farther than ``doubt_sigmas`` combined standard deviations from the prior; the far
search's best hypothesis explains more segment length than the answer (``doubt_support_ratio``)
without being taken; the answer rests on fewer than ``few_vertical`` vertical segments and no
horizontal vanishing point; or the prior was kept against lines that disagree with it.

The fit runs on numpy arrays in float64 (it needs no gradient; on a few hundred segments a
tensor's overhead per operation was its cost), through the geometry functions written once for
tensors and arrays (:mod:`uprightnet.geometry.arrays`), without torch; RANSAC draws its pairs
exactly as ``torch.multinomial`` with a generator seeded so did (:func:`length_weighted_draws`),
so that a seed gives the same pairs it always has.

:func:`fit_up_each` makes the fit for a batch of intrinsics at once (the focal search's 16
candidates): every step above on all of the batch's arrays together, each fit's segments chosen by
a mask, each robust fit stopping where it alone would; :func:`fit_up` is that batch for one ``K``
(its arrays without the batch's axis), so the method is written once. A numpy call on a few
hundred segments costs its overhead, not its arithmetic: 16 fits in one batch cost about a
quarter of 16 fits one after another.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from uprightnet.geometry.angles import angular_error
from uprightnet.geometry.arrays import cross
from uprightnet.geometry.lines import (
    segment_directions,
    segment_normals,
    segment_residual_std,
    segment_residuals,
)
from uprightnet.geometry.solver import FALLBACK_UP, orthogonality_equations, solve_unit_norm_lstsq_numpy
from uprightnet.geometry.uncertainty import pitch_roll_std, up_covariance
from uprightnet.lazy import is_tensor

if TYPE_CHECKING:
    import torch

__all__ = ["LineConfig", "LineFit", "fit_up", "fit_up_each", "manhattan_cost", "manhattan_costs"]


@dataclass(frozen=True)
class LineConfig:
    """Settings of the line fit (the single source of its defaults)."""

    sigma_px: float = 0.5
    """End-point noise of a segment, pixels (LSD's end points are accurate to about half a pixel)."""
    sigma_structure_deg: float = 0.2
    """Floor of a segment's residual (real edges are not exactly vertical), degrees."""
    min_length_frac: float = 0.025
    """Segments shorter than this fraction of the image diagonal are ignored."""
    max_segments: int = 400
    """At most this many segments (the longest) enter the fit."""
    fine_gate_deg: float | None = 8.0
    """Vertical candidates, first try: image direction within this of the direction to the prior's
    vertical vanishing point (``None``, or no prior but a level camera: only the wide gate)."""
    fine_sigma_deg: float = 0.5
    """A strong fine-gate fit less precise than this (pitch or roll sigma before the systematic
    floor, degrees) is checked against the wide gate's."""
    wide_precision_ratio: float = 3.0
    """The wide gate's strong fit replaces such a fine one when its sigma is this many times smaller."""
    gate_deg: float = 15.0
    """Vertical candidates, second try (where the first keeps the prior, is weak or is less precise
    than ``fine_sigma_deg``): the wide gate."""
    max_from_prior_deg: float = 15.0
    """Hypotheses farther than this from a given prior are not considered: beyond it only the far
    search (step 6) looks, asking for more support. On the held-out panorama crops of three shapes
    15 (30 before) took the hybrid's mean with ``K`` from 1.44, 3.21 and 2.67 deg to 1.12, 3.12 and
    2.53 (a dozen segments converging 20-30 deg from a good prior no longer win alone)."""
    max_from_level_deg: float = 30.0
    """The same without a prior (``lines``): hypotheses within this of a level camera."""
    far_from_prior_deg: float | None = 45.0
    """The far search (step 6; only with a prior): hypotheses from pairs of all segments between
    ``gate_deg`` and this from the prior. A horizontal vanishing direction is 90 degrees from up, so
    it can only be taken for up this way where the prior is more than ``90 - far_from_prior_deg``
    off; on crops of the held-out training panoramas, 40, 45 and 50 gave the same answers. ``None``:
    no far search."""
    far_support_ratio: float = 2.0
    """The far fit must explain this many times the segment length the first fit does (1.5, 2
    and 3 gave the same answers on the held-out crops)."""
    far_frame_ratio: float | None = 1.0
    """And the far fit's whole frame (its up vector and horizontal vanishing directions) must
    explain more than this times the segment length the first fit's frame does: a first fit
    whose vanishing points explain a tiled pavement seen from above is kept over a far family
    that explains more only as verticals. On our synthetic streets (60 at 640x480, seed 23) the
    hybrid's mean went 3.82 -> 1.51 (three pavement views 45-55 deg off mended); the held-out
    crops, our rooms and the dev sets did not change; 1.0, 1.2 and 1.5 gave the same answers.
    ``None``: the vertical segments alone decide."""
    far_hypotheses: int = 400
    """RANSAC pairs drawn for the far search (from all segments, hence more than ``hypotheses``)."""
    cauchy_scale: float = 2.5
    """Scale of the Cauchy loss, in units of a segment's standard deviation."""
    inlier_sigmas: float = 3.0
    """A segment within this many standard deviations counts as an inlier."""
    hypotheses: int = 200
    """RANSAC pairs drawn."""
    irls_steps: int = 6
    outer_steps: int = 2
    min_vertical: int = 5
    """Fewer vertical inliers (and no horizontal vanishing point): keep the prior."""
    min_horizontal: int = 4
    """Segments needed for a horizontal vanishing point."""
    horizontal: bool = True
    """Use horizontal vanishing points."""
    vanishing_check_sigmas: float | None = 3.0
    """A horizontal vanishing direction farther than this many combined standard deviations from
    the horizon plane of the verticals' (and prior's) own fit is left out; ``None``: all are used.
    Set on the held-out panorama crops (2, 3, 4, 6: mean error 1.76, 1.51, 1.56, 1.57 against 1.77
    with none)."""
    sigma_vanishing_deg: float = 0.5
    """Floor of a horizontal vanishing direction's angle to the horizon plane (the scene's
    horizontal lines are not exactly level, nor exactly parallel), degrees."""
    sigma_floor_deg: tuple[float, float] = (1.0, 0.3)
    """Systematic error of a line-based answer on real photos (an imperfect ``K``, lens
    distortion, imperfect structures), pitch and roll, degrees, added in quadrature to their
    standard deviations; the pitch's is larger since the vertical vanishing point's distance, which
    sets it, depends on the focal length and the principal point. Set on crops of the held-out
    training panoramas (errors within one sigma there, pitch / roll: 0.43 / 0.69 with 0.3 for
    both, 0.72 / 0.69 with these)."""
    disagree_sigmas: float = 4.0
    """Lines farther than this many combined sigmas from the prior are not trusted."""
    doubt_sigmas: float | None = 1.0
    """An answer farther than this many combined sigmas (the prior's and the fit's) from the prior
    is in doubt (``None``: never)."""
    doubt_support_ratio: float | None = 1.0
    """An answer is in doubt where the far search's best hypothesis explains more than this times
    the segment length it does (``None``: never)."""
    few_vertical: int = 10
    """An answer on fewer vertical inliers than this, and no horizontal vanishing point, is in doubt."""
    seed: int = 0
    """RANSAC's random seed (fits are deterministic)."""


@dataclass
class LineFit:
    """The result of :func:`fit_up` for one image (float64 numpy arrays)."""

    up: np.ndarray  # (3,) unit up vector, camera frame
    cov: np.ndarray  # (3, 3) covariance on the tangent plane at ``up``
    sigma: np.ndarray  # (2,) standard deviations of pitch and roll, radians
    vertical: np.ndarray  # (N,) bool: vertical inliers among the input segments
    vanishing: np.ndarray  # (k, 3) horizontal vanishing directions used (k <= 2)
    horizontal: list[np.ndarray] = field(default_factory=list)  # (N,) bool per vanishing direction
    weak: bool = False
    reason: str = ""  # why it is weak; on a strong fit, a note (far from the prior) or ""
    lines_used: bool = True  # False: the prior was kept
    doubt: str = ""  # why the answer is in doubt (the module's docstring), or ""
    rival: np.ndarray | None = None  # (3,) the other answer of a doubt: the prior's or the lines'

    @property
    def strong(self) -> bool:
        """The lines decided, with enough vertical inliers (not flagged weak)."""
        return self.lines_used and not self.weak


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x)  # type: ignore[no-any-return]


def _vp_angle(segments: np.ndarray, dirs: np.ndarray, K: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``(..., N)`` angle (radians) between each segment's direction and the direction to the
    vanishing point ``K u``, for ``K`` ``(..., 3, 3)`` and ``u`` ``(..., 3)``."""
    v = (K @ u[..., None])[..., 0]  # (..., 3) homogeneous
    mid = 0.5 * (segments[:, :2] + segments[:, 2:])
    to_vp = v[..., None, :2] - mid * v[..., None, 2:]
    to_vp = to_vp / np.maximum(np.linalg.norm(to_vp, axis=-1, keepdims=True), 1e-12)
    cos = np.minimum(np.abs((dirs * to_vp).sum(-1)), 1.0)
    return np.arccos(cos)  # type: ignore[no-any-return]


def _stds(segments: np.ndarray, K: np.ndarray, u: np.ndarray, config: LineConfig) -> np.ndarray:
    """``(..., N)`` the segments' residual standard deviations at ``u`` ``(..., 3)`` (``K``
    ``(..., 3, 3)``)."""
    s = segment_residual_std(segments, K, u, config.sigma_px)
    floor = math.sin(math.radians(config.sigma_structure_deg))
    return np.sqrt(s * s + floor * floor)  # type: ignore[no-any-return]


def _normalised_residuals(
    normals: np.ndarray, segments: np.ndarray, K: np.ndarray, d: np.ndarray, config: LineConfig
) -> np.ndarray:
    """``(..., N)`` each segment's residual ``m . d`` in units of its standard deviation at ``d``."""
    return segment_residuals(normals, d) / _stds(segments, K, d, config)


def _used_columns(mask: np.ndarray) -> np.ndarray | None:
    """The indices of the segments that some row of ``mask`` ``(..., N)`` uses, where some are
    not (a fit on those alone costs less), else ``None``."""
    cols = np.flatnonzero(np.any(mask, axis=tuple(range(mask.ndim - 1))))
    return cols if len(cols) < mask.shape[-1] else None


def _all_columns(values: np.ndarray, cols: np.ndarray | None, n: int) -> np.ndarray:
    """``(..., N)`` from ``values`` ``(..., len(cols))`` of the segments ``cols``
    (:func:`_used_columns`), zero (or false) for the others; ``values`` itself where ``cols`` is
    ``None``."""
    if cols is None:
        return values
    out = np.zeros((*values.shape[:-1], n), dtype=values.dtype)
    out[..., cols] = values
    return out


@dataclass
class _Irls:
    u: np.ndarray
    H: np.ndarray
    lam: np.ndarray
    z: np.ndarray  # normalised residuals of all segments (those a fit does not use included)


def _irls(
    normals: np.ndarray,
    segments: np.ndarray,
    K: np.ndarray,
    u: np.ndarray,
    prior: np.ndarray,
    kappa: float,
    config: LineConfig,
    extra_H: np.ndarray | None = None,
    mask: np.ndarray | None = None,
    active: np.ndarray | None = None,
) -> _Irls:
    """Robust fit of a direction ``u`` with ``m_j . u = 0`` for the given segments, and a prior.

    ``u`` ``(..., 3)``: the starting directions, one fit each; ``normals`` ``(..., N, 3)`` and
    ``K`` ``(..., 3, 3)`` broadcast over its leading dimensions (a batch of fits may share them,
    or each have its own intrinsics), ``segments`` ``(N, 4)``; ``mask`` ``(..., N)`` says which
    segments each fit uses (all where ``None``), ``active`` ``(...)`` which fits to make (the
    others keep their start); ``prior`` ``(3,)`` or ``(..., 3)``; ``extra_H`` ``(..., 3, 3)``. The
    fields of the result carry the batch's leading dimensions (``z``: ``(..., N)``).

    The segments' standard deviations are taken at the starting ``u`` (they vary slowly with it;
    the outer loop of :func:`fit_up` starts again from the new ``u``); the Cauchy weights are
    re-weighted at every step. Each fit stops where it alone would have: when a step moves it by
    less than 1e-6 rad.
    """
    lead = u.shape[:-1]
    n = normals.shape[-2]
    cols = None if mask is None else _used_columns(mask)
    if mask is not None and cols is not None:  # only the segments some fit uses (one fit: its own)
        normals, segments = normals[..., cols, :], segments[cols]
        mask = np.broadcast_to(mask, (*lead, n))[..., cols]
    full_n, n = n, normals.shape[-2]
    normals = np.broadcast_to(normals, (*lead, n, 3))
    g = np.broadcast_to(kappa * prior, u.shape)
    H = np.zeros((*lead, 3, 3)) if extra_H is None else np.broadcast_to(extra_H, (*lead, 3, 3)).copy()
    lam = np.zeros(lead)
    z = np.zeros((*lead, n))
    s = np.broadcast_to(_stds(segments, K, u, config), (*lead, n))
    going = np.ones(lead, dtype=bool) if active is None else np.array(active, dtype=bool)
    for _ in range(config.irls_steps if going.any() else 0):
        step_z = (normals @ u[..., None])[..., 0] / s  # segment_residuals, normalised
        w = 1 / (1 + (step_z / config.cauchy_scale) ** 2)
        if mask is not None:
            w = w * mask
        step_H = orthogonality_equations(normals, w / (s * s))
        if extra_H is not None:
            step_H = step_H + extra_H
        new, step_lam = solve_unit_norm_lstsq_numpy(step_H, g)
        if kappa == 0:  # no prior: a direction's sign is free; keep the start's
            new = np.where((new * u).sum(-1, keepdims=True) < 0, -new, new)
        moved = np.linalg.norm(new - u, axis=-1)
        if not lead:  # one fit: no bookkeeping of which are still going
            u, z, H, lam = new, step_z, step_H, step_lam
            if moved < 1e-6:  # radians
                break
            continue
        if going.all():
            u, z, H, lam = new, step_z, step_H, step_lam
        else:  # the fits that have stopped keep their last step
            u = np.where(going[..., None], new, u)
            z = np.where(going[..., None], step_z, z)
            H = np.where(going[..., None, None], step_H, H)
            lam = np.where(going, step_lam, lam)
        going &= ~(moved < 1e-6)  # radians
        if not going.any():
            break
    return _Irls(u, H, lam, _all_columns(z, cols, full_n))


def _covariance(fit: _Irls, config: LineConfig, mask: np.ndarray | None = None) -> np.ndarray:
    """``(..., 3, 3)`` covariance of an IRLS fit on the sphere, inflated by the residuals' variance
    factor where the inliers (among the segments of ``mask`` ``(..., N)``) scatter more than their
    noise model says."""
    cov = up_covariance(fit.H, fit.u, fit.lam)
    inlier = np.abs(fit.z) < config.inlier_sigmas
    if mask is not None:
        inlier = inlier & mask
    count = inlier.sum(-1)
    squares = np.where(inlier, fit.z * fit.z, 0.0).sum(-1)
    factor = np.where(count > 2, squares / np.maximum(count - 2, 1), 1.0)
    return cov * np.maximum(1.0, factor)[..., None, None]  # type: ignore[no-any-return]


@functools.lru_cache(maxsize=8)
def _uniforms(count: int, seed: int) -> np.ndarray:
    """``(2 count,)`` the uniform doubles of :func:`length_weighted_draws` (read-only; kept, as
    every fit with one seed draws the same)."""
    words = np.random.RandomState(seed & 0xFFFFFFFF).randint(0, 2**32, size=4 * count, dtype=np.uint32)
    high, low = words[0::2].astype(np.uint64), words[1::2].astype(np.uint64)
    uniform = (((high & np.uint64(0x1FFFFF)) << np.uint64(32)) | low).astype(np.float64) * 2.0**-53
    uniform.flags.writeable = False
    return uniform


def length_weighted_draws(p: np.ndarray, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two ``(count,)`` index draws with replacement from the probabilities ``p`` ``(N,)``: the
    numbers ``torch.multinomial(torch.from_numpy(p).float(), count, replacement=True,
    generator=g)``, twice, gives for ``g = torch.Generator().manual_seed(seed)`` (what RANSAC
    drew before the fit left torch), without torch: torch's CPU kernel sums the float32
    probabilities in order, divides by their sum, sets the last to 1, and finds by bisection the
    first whose cumulative sum reaches a uniform double made of 53 bits of two 32-bit words of its
    Mersenne Twister (the first word high), which ``numpy.random.RandomState(seed)`` gives as
    well (both seed it as MT19937's reference ``init_genrand`` does). ``count`` at least 2 (torch
    draws a single sample another way). Tested against torch.

    A zero probability changes none of the other indices' draws (the float32 sums add zeros
    exactly): the draws among a subset of the segments are those with the others' ``p`` zero."""
    cum = np.cumsum(p.astype(np.float32), dtype=np.float32)
    cum = (cum / cum[-1]).astype(np.float32)
    cum[-1] = 1.0
    idx = np.searchsorted(cum.astype(np.float64), _uniforms(count, seed), side="left")
    return idx[:count], idx[count:]


def _hypotheses(
    normals: np.ndarray,
    lengths: np.ndarray,
    prior: np.ndarray,
    count: int,
    max_deg: float,
    seed: int,
    min_deg: float = 0.0,
    mask: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Up vectors of ``count`` random pairs of segments (length-weighted; after the prior) and
    which of them are hypotheses: between ``min_deg`` and ``max_deg`` from the prior, sign towards
    the prior. ``normals`` ``(..., N, 3)``, ``mask`` ``(..., N)`` the segments to draw from (all
    where ``None``); returns ``(..., 1 + count, 3)`` and ``(..., 1 + count)`` bool."""
    lead = normals.shape[:-2]
    n = normals.shape[-2]
    use = np.ones((*lead, n), dtype=bool) if mask is None else np.broadcast_to(mask, (*lead, n))
    weights = np.where(use, lengths, 0.0)
    total = weights.sum(-1)
    drawn = use.sum(-1) >= 2
    i = np.zeros((*lead, count), dtype=np.int64)
    j = np.zeros((*lead, count), dtype=np.int64)
    for row in np.ndindex(lead):
        if drawn[row]:
            i[row], j[row] = length_weighted_draws(weights[row] / total[row], count, seed)
    if n >= 2:
        h = cross(
            np.take_along_axis(normals, i[..., None], -2), np.take_along_axis(normals, j[..., None], -2)
        )
    else:
        h = np.zeros((*lead, count, 3))
    norm = np.linalg.norm(h, axis=-1, keepdims=True)
    ok = drawn[..., None] & (i != j) & (norm[..., 0] > 1e-9)
    h = np.where(ok[..., None], h / np.where(ok[..., None], norm, 1.0), prior)
    h = np.where((h @ prior)[..., None] < 0, -h, h)
    hyp = np.concatenate((np.broadcast_to(prior, (*lead, 1, 3)), h), -2)
    valid = np.concatenate((np.ones((*lead, 1), dtype=bool), ok), -1)
    cos = hyp @ prior
    valid &= cos >= math.cos(math.radians(max_deg))
    if min_deg > 0:
        valid &= cos <= math.cos(math.radians(min_deg))
    return hyp, valid


def _support(
    normals: np.ndarray,
    lengths: np.ndarray,
    hyp: np.ndarray,
    stds: np.ndarray,
    config: LineConfig,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """The length of the segments (those of ``mask`` ``(..., N)``, all where ``None``) each
    hypothesis (``(..., M, 3)``) explains within ``inlier_sigmas``: ``(..., M)``.

    ``normals`` ``(..., N, 3)``; ``stds``: the segments' ``(..., N)`` residual standard
    deviations, taken at one direction for all hypotheses (they vary slowly with it).
    """
    z = (normals @ hyp.swapaxes(-1, -2)) / stds[..., None]  # (..., N, M)
    w = lengths if mask is None else np.where(mask, lengths, 0.0)
    return (w[..., None] * (np.abs(z) < config.inlier_sigmas)).sum(-2)  # type: ignore[no-any-return]


def _best_hypothesis(
    normals: np.ndarray,
    segments: np.ndarray,
    lengths: np.ndarray,
    K: np.ndarray,
    prior: np.ndarray,
    max_deg: float,
    config: LineConfig,
    mask: np.ndarray,
) -> np.ndarray:
    """The hypothesis (:func:`_hypotheses`: ``config.hypotheses`` pairs of the segments of
    ``mask`` ``(..., N)`` within ``max_deg`` of ``prior``, and the prior) that explains the
    longest total length of those segments: ``(..., 3)``."""
    cols = _used_columns(mask)
    if cols is not None:  # the others are never drawn and explain nothing here
        normals, segments, lengths, mask = (
            normals[..., cols, :],
            segments[cols],
            lengths[cols],
            mask[..., cols],
        )
    hyp, valid = _hypotheses(normals, lengths, prior, config.hypotheses, max_deg, config.seed, mask=mask)
    stds = _stds(segments, K, prior, config)
    support = np.where(valid, _support(normals, lengths, hyp, stds, config, mask), -1.0)
    return np.take_along_axis(hyp, support.argmax(-1)[..., None, None], -2)[..., 0, :]  # type: ignore[no-any-return]


def _horizontal_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two ``(..., 3)`` unit vectors orthogonal to ``u`` ``(..., 3)`` and to each other, the first
    near the optical axis."""
    along_z = np.abs(u[..., 2:]) > 0.9
    axis = np.concatenate((along_z, np.zeros_like(along_z), ~along_z), -1).astype(np.float64)
    e1 = axis - (axis * u).sum(-1, keepdims=True) * u
    e1 = e1 / np.linalg.norm(e1, axis=-1, keepdims=True)
    return e1, cross(u, e1)


_BINS = 360
_KERNEL = np.exp(-0.5 * (np.arange(-36, 37) / 12.0) ** 2)


def _manhattan_azimuth(
    normals: np.ndarray,
    lengths: np.ndarray,
    u: np.ndarray,
    mask: np.ndarray,
    basis: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """The azimuth (radians, modulo 90 degrees, from the first of ``basis``: the
    :func:`_horizontal_basis` of ``u``) of the dominant Manhattan axes of the horizontal lines of
    ``mask`` ``(..., N)``, ``(...)``, and where there is one (any such line): ``(...)``."""
    e1, e2 = basis
    d = cross(normals, u[..., None, :])  # horizontal direction of each segment
    strength = np.linalg.norm(d, axis=-1)
    theta = np.arctan2((d * e2[..., None, :]).sum(-1), (d * e1[..., None, :]).sum(-1))
    a = np.where(mask, lengths * strength**2, 0.0)
    found = a.sum(-1) > 0
    # a length-weighted histogram of 4 theta (Manhattan axes repeat every 90 degrees), smoothed by
    # a circular Gaussian of 12 degrees in 4 theta (3 degrees in theta), one row a fit
    lead = u.shape[:-1]
    rows = math.prod(lead)
    phi = np.remainder(4 * theta, 2 * math.pi)
    index = np.clip((phi / (2 * math.pi) * _BINS).astype(np.int64), 0, _BINS - 1)
    index = index + (np.arange(rows) * _BINS).reshape(*lead, 1)
    h = np.bincount(index.ravel(), weights=a.ravel(), minlength=rows * _BINS).reshape(rows, _BINS)
    peak = np.zeros(rows, dtype=np.int64)
    for r in range(rows):
        density = np.convolve(np.concatenate((h[r, -36:], h[r], h[r, :36])), _KERNEL, "valid")
        peak[r] = int(np.argmax(density))
    centre = (peak.reshape(lead) + 0.5) / _BINS * 2 * math.pi
    return centre / 4, found


def _horizontal_vps(
    normals: np.ndarray,
    segments: np.ndarray,
    lengths: np.ndarray,
    K: np.ndarray,
    u: np.ndarray,
    free: np.ndarray,
    config: LineConfig,
    vertical_fit: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Horizontal vanishing directions among the ``free`` segments and their term in the up problem.

    A batch of fits: ``normals`` ``(..., N, 3)``, ``K`` ``(..., 3, 3)``, ``u`` ``(..., 3)`` the
    current up vectors, ``free`` ``(..., N)`` each fit's segments not taken as vertical.
    ``vertical_fit``: ``(u_v, cov_v)``, the up vectors ``(..., 3)`` of the vertical segments and
    the prior alone and their ``(..., 3, 3)`` covariances; a direction farther from its horizon
    plane than ``vanishing_check_sigmas`` combined standard deviations is left out (not level, so
    not one of the scene's horizontal directions: a sloping ceiling's, a staircase's).

    Returns ``(..., 2, 3)`` the two candidate directions, ``(..., 2)`` which of them are used,
    their ``(..., 2, N)`` inlier masks and ``H`` ``(..., 3, 3)`` of ``sum_k (d_k . u)^2 /
    var(d_k . u)`` over those used.
    """
    lead = u.shape[:-1]
    n = normals.shape[-2]
    cols = _used_columns(free)
    if cols is not None:  # only the segments some fit may use
        normals, segments, lengths, free = (
            normals[..., cols, :],
            segments[cols],
            lengths[cols],
            free[..., cols],
        )
    e1, e2 = _horizontal_basis(u)
    theta0, found = _manhattan_azimuth(normals, lengths, u, free, (e1, e2))
    theta = np.stack((theta0, theta0 + math.pi / 2), -1)  # (..., 2)
    d0 = np.cos(theta)[..., None] * e1[..., None, :] + np.sin(theta)[..., None] * e2[..., None, :]
    # each fit's arrays against its two directions (one fit's broadcast as they are)
    pair_normals, pair_K = (normals, K) if not lead else (normals[..., None, :, :], K[..., None, :, :])
    stds = _stds(segments, pair_K, d0, config)  # (..., 2, N)
    near = free[..., None, :] & (
        np.abs(segment_residuals(pair_normals, d0) / stds) < 2 * config.inlier_sigmas
    )
    tried = found[..., None] & (near.sum(-1) >= config.min_horizontal)
    H = np.zeros((*lead, 3, 3))
    if not bool(tried.any()):
        return d0, np.zeros((*lead, 2), dtype=bool), np.zeros((*lead, 2, n), dtype=bool), H
    # both directions of every fit in one batched fit, each on the segments near it
    fit = _irls(pair_normals, segments, pair_K, d0, d0, 0.0, config, mask=near, active=tried)
    covs = up_covariance(fit.H, fit.u, fit.lam)
    floor = math.sin(math.radians(config.sigma_vanishing_deg)) ** 2
    inlier = (np.abs(fit.z) < config.inlier_sigmas) & near
    d = fit.u
    var = np.einsum("...i,...kij,...j->...k", u, covs, u)
    used = tried & (inlier.sum(-1) >= config.min_horizontal) & np.isfinite(var) & (var > 0)
    if vertical_fit is not None and config.vanishing_check_sigmas is not None:
        u_v, cov_v = vertical_fit
        spread = np.sqrt(var + floor + np.einsum("...ki,...ij,...kj->...k", d, cov_v, d))
        used &= ~(np.abs((d * u_v[..., None, :]).sum(-1)) > config.vanishing_check_sigmas * spread)
    term = d[..., :, None] * d[..., None, :] / np.where(used, var + floor, 1.0)[..., None, None]
    for k in range(2):
        H = H + np.where(used[..., k, None, None], term[..., k, :, :], 0.0)
    return d, used, _all_columns(inlier & used[..., None], cols, n), H


def _as_array(x: np.ndarray | torch.Tensor | tuple[float, ...]) -> np.ndarray:
    if is_tensor(x):
        x = x.detach().cpu().numpy()  # type: ignore[union-attr]
    return np.asarray(x, dtype=np.float64)


def _prepared(segments: np.ndarray | torch.Tensor, size: tuple[int, int], config: LineConfig) -> np.ndarray:
    seg = _as_array(segments).reshape(-1, 4)
    seg = seg[np.isfinite(seg).all(-1)]
    lengths = np.linalg.norm(seg[:, 2:] - seg[:, :2], axis=-1)
    keep = lengths >= config.min_length_frac * math.hypot(*size)
    seg, lengths = seg[keep], lengths[keep]
    order = np.argsort(-lengths, kind="stable")[: config.max_segments]
    return seg[order]  # type: ignore[no-any-return]


def fit_up(
    segments: np.ndarray | torch.Tensor,
    K: np.ndarray | torch.Tensor,
    size: tuple[int, int],
    prior: np.ndarray | torch.Tensor | None = None,
    prior_sigma_deg: float = 10.0,
    config: LineConfig | None = None,
) -> tuple[LineFit, np.ndarray]:
    """The up vector from line segments and a prior.

    Args:
        segments: ``(N, 4)`` pixels ``(x1, y1, x2, y2)`` in the image of ``K``.
        K: ``(3, 3)`` intrinsics with a positive focal length.
        size: ``(width, height)`` of the image, pixels.
        prior: ``(3,)`` prior up vector (the network's); ``None``: a level camera.
        prior_sigma_deg: the prior's standard deviation (degrees); the fit keeps the prior where the
            lines say nothing.
        config: :class:`LineConfig`.

    Returns:
        The :class:`LineFit` and the ``(N', 4)`` segments it used (the longest ones kept, in the
        order of the fit's masks), float64 numpy arrays.
    """
    Kt = _as_array(K).reshape(1, 3, 3)
    fits, seg = fit_up_each(segments, Kt, size, prior, prior_sigma_deg, config)
    return fits[0], seg if _valid_intrinsics(Kt[0]) else seg[:0]


def _valid_intrinsics(K: np.ndarray) -> bool:
    return bool(np.isfinite(K).all()) and bool(K[0, 0] > 0 and K[1, 1] > 0)


def fit_up_each(
    segments: np.ndarray | torch.Tensor,
    Ks: np.ndarray | torch.Tensor,
    size: tuple[int, int],
    prior: np.ndarray | torch.Tensor | None = None,
    prior_sigma_deg: float = 10.0,
    config: LineConfig | None = None,
) -> tuple[list[LineFit], np.ndarray]:
    """:func:`fit_up` for each of a batch of intrinsics ``Ks`` ``(B, 3, 3)``, the same segments
    and prior (the focal search's candidates): the same fits, made in one batch (on a few
    hundred segments a numpy call's overhead, not its arithmetic, is the cost).

    Returns ``B`` :class:`LineFit` and the ``(N', 4)`` segments they used.
    """
    config = config or LineConfig()
    Kt = _as_array(Ks).reshape(-1, 3, 3)
    u0 = _as_array(FALLBACK_UP if prior is None else prior).reshape(3)
    with np.errstate(invalid="ignore", divide="ignore"):
        u0 = u0 / np.linalg.norm(u0)
    if not bool(np.isfinite(u0).all()):
        raise ValueError("the prior up vector must be finite and non-zero")
    sigma0 = math.radians(prior_sigma_deg)
    kappa = 1 / (sigma0 * sigma0)
    seg = _prepared(segments, size, config)

    kept_cov = np.eye(3) * sigma0**2 - np.outer(u0, u0) * sigma0**2
    kept_sigma = pitch_roll_std(u0, kept_cov)

    def prior_only(reason: str, lines: np.ndarray | None = None) -> LineFit:
        """The prior kept; ``lines``: the lines' own answer, where they disagree with it."""
        empty = np.zeros(len(seg), dtype=bool)
        kept = LineFit(
            u0, kept_cov.copy(), kept_sigma.copy(), empty, np.zeros((0, 3)), [], True, reason, False
        )
        if lines is not None:
            kept.doubt, kept.rival = reason, lines
        return kept

    fits: list[LineFit | None] = [None] * len(Kt)
    valid = [b for b in range(len(Kt)) if _valid_intrinsics(Kt[b])]
    for b in set(range(len(Kt))) - set(valid):
        fits[b] = prior_only("invalid intrinsics (focal length not positive and finite)")
    if not valid:
        return [f for f in fits if f is not None], seg
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = segment_normals(seg, Kt[valid])  # (B', N, 3)
    lengths = np.linalg.norm(seg[:, 2:] - seg[:, :2], axis=-1)
    dirs = segment_directions(seg)
    hypothesis_deg = config.max_from_level_deg if prior is None else config.max_from_prior_deg
    floor = np.radians(np.array(config.sigma_floor_deg, dtype=np.float64))

    def attempt(gate_deg: float, rows: list[int]) -> tuple[list[LineFit], list[float]]:
        """Steps 1-5 with the vertical gate ``gate_deg``, for the fits ``rows`` (of ``valid``),
        and each fit's spread: the larger of its pitch and roll sigmas without the floor."""
        # one fit: its arrays without the batch's axis (numpy's calls on them are the cheaper)
        single = len(rows) == 1
        K, m = (Kt[valid[rows[0]]], normals[rows[0]]) if single else (Kt[valid][rows], normals[rows])
        gate = math.radians(gate_deg)
        cand = _vp_angle(seg, dirs, K, u0) < gate  # (R, N)
        too_few = cand.sum(-1) < 2
        u = _best_hypothesis(m, seg, lengths, K, u0, hypothesis_deg, config, cand)
        extra: np.ndarray | None = None
        lead = () if single else (len(rows),)
        used = np.zeros((*lead, 2), dtype=bool)
        vps = np.zeros((*lead, 2, 3))
        hmasks = np.zeros((*lead, 2, len(seg)), dtype=bool)
        vertical_fit: tuple[np.ndarray, np.ndarray] | None = None
        for step in range(config.outer_steps + 1):
            cand = _vp_angle(seg, dirs, K, u) < gate
            fit = _irls(m, seg, K, u, u0, kappa, config, extra, mask=cand)
            u = fit.u
            vertical = cand & (np.abs(fit.z) < config.inlier_sigmas)
            if not config.horizontal or step == config.outer_steps:
                break
            if step == 0 and config.vanishing_check_sigmas is not None:
                vertical_fit = (u, _covariance(fit, config, cand))  # the verticals and the prior alone
            vps, used, hmasks, extra = _horizontal_vps(m, seg, lengths, K, u, ~cand, config, vertical_fit)
        # covariance of the whole estimate (lines, vanishing points and prior), inflated by the
        # residuals' variance factor; it also sets the tolerance of the disagreement test below
        cov = _covariance(fit, config, cand)
        std = pitch_roll_std(u, cov)
        sigma = np.sqrt(std**2 + floor**2)
        spreads = std.max(-1)
        lines_var = np.maximum(np.trace(cov, axis1=-2, axis2=-1), 0.0) / 2
        angle = np.arccos(np.clip(u @ u0, -1.0, 1.0))
        if single:
            too_few, vertical, used, vps, hmasks, u, cov, sigma, lines_var, angle, spreads = (
                np.asarray(a)[None]
                for a in (too_few, vertical, used, vps, hmasks, u, cov, sigma, lines_var, angle, spreads)
            )
        out = []
        for r in range(len(rows)):
            n_vertical = int(vertical[r].sum())
            if too_few[r] and not config.horizontal:
                out.append(prior_only("no vertical lines"))
            elif n_vertical < config.min_vertical and not used[r].any():
                out.append(prior_only(f"{n_vertical} vertical lines"))
            elif angle[r] > config.disagree_sigmas * math.sqrt(sigma0**2 + lines_var[r]):
                out.append(prior_only(f"lines and prior disagree by {math.degrees(angle[r]):.1f} deg", u[r]))
            elif not bool(np.isfinite(u[r]).all()):
                out.append(prior_only("non-finite fit"))
            else:
                weak = n_vertical < config.min_vertical
                reason = f"only {n_vertical} vertical lines" if weak else ""
                horizontal = [hmasks[r, k] for k in np.flatnonzero(used[r])]
                out.append(
                    LineFit(
                        u[r], cov[r], sigma[r], vertical[r], vps[r][used[r]], horizontal, weak, reason, True
                    )
                )
        return out, [float(x) for x in spreads]  # a kept prior's spread is never asked

    every = list(range(len(valid)))
    with np.errstate(invalid="ignore", divide="ignore"):
        if config.fine_gate_deg is None or prior is None:  # a level-camera guess is not trusted that far
            gated, _ = attempt(config.gate_deg, every)
        else:
            gated, spread = attempt(config.fine_gate_deg, every)
            # a prior far off? the wide gate's fit where it is strong and the fine one is not, or
            # is far less precise, or kept the prior
            redo = [
                r for r in every if not (gated[r].strong and spread[r] <= math.radians(config.fine_sigma_deg))
            ]
            wides, wide_spread = attempt(config.gate_deg, redo) if redo else ([], [])
            for r, wide, wide_r in zip(redo, wides, wide_spread, strict=True):
                fine = gated[r]
                if wide.strong and (not fine.strong or wide_r * config.wide_precision_ratio < spread[r]):
                    gated[r] = wide
                elif not fine.lines_used:
                    gated[r] = wide
    for r, b in enumerate(valid):
        fit = gated[r]
        if config.far_from_prior_deg is not None and prior is not None and len(seg) >= 2:
            fit = _far_search(fit, seg, normals[r], lengths, Kt[b], size, u0, prior_sigma_deg, config)
        if prior is not None:
            _doubt(fit, u0, sigma0, config)
        fits[b] = fit
    return [f for f in fits if f is not None], seg


def _doubt(fit: LineFit, u0: np.ndarray, sigma0: float, config: LineConfig) -> None:
    """Set ``fit.doubt`` and ``fit.rival`` where a strong fit is far from the prior ``u0`` (whose
    standard deviation is ``sigma0``, radians) or rests on few segments (the module's docstring)."""
    if not fit.strong or fit.doubt:
        return
    angle = float(angular_error(fit.up, u0))
    combined = math.sqrt(sigma0**2 + float(fit.sigma.max()) ** 2)
    if config.doubt_sigmas is not None and angle > config.doubt_sigmas * combined:
        fit.doubt = f"lines and network {math.degrees(angle):.0f} deg apart"
        fit.rival = u0
        return
    n_vertical = int(fit.vertical.sum())
    if n_vertical < config.few_vertical and len(fit.vanishing) == 0:
        fit.doubt = f"rests on {n_vertical} vertical lines"
        fit.rival = u0


def _far_search(
    fit: LineFit,
    seg: np.ndarray,
    normals: np.ndarray,
    lengths: np.ndarray,
    K: np.ndarray,
    size: tuple[int, int],
    u0: np.ndarray,
    prior_sigma_deg: float,
    config: LineConfig,
) -> LineFit:
    """Step 6 of the module's method: the fit made again around the best hypothesis between
    ``gate_deg`` and ``far_from_prior_deg`` from the prior ``u0`` where that explains far more of
    the segments, as verticals and as a whole frame."""

    assert config.far_from_prior_deg is not None  # fit_up calls this only with a far search
    stds = _stds(seg, K, u0, config)  # once: every support below is scored at the prior

    def explained(u: np.ndarray) -> float:
        return float(_support(normals, lengths, u[None], stds, config)[0])

    hyp, valid = _hypotheses(
        normals, lengths, u0, config.far_hypotheses, config.far_from_prior_deg, config.seed, config.gate_deg
    )
    hyp = hyp[valid]
    if len(hyp) == 0:  # no pair between the two bounds
        return fit
    far = hyp[int(np.argmax(_support(normals, lengths, hyp, stds, config)))]
    first, far_support = explained(fit.up), explained(far)
    if (
        config.doubt_support_ratio is not None
        and fit.strong
        and far_support > config.doubt_support_ratio * first
    ):  # kept below, unless the far fit is taken: the lines favour another answer
        angle = math.degrees(float(angular_error(far, fit.up)))
        fit.doubt, fit.rival = f"the lines favour an up vector {angle:.0f} deg from this one", far
    if far_support <= config.far_support_ratio * first:
        return fit
    around = replace(
        config, far_from_prior_deg=None, doubt_sigmas=None, doubt_support_ratio=None, few_vertical=0
    )
    again, _ = fit_up(seg, K, size, far, prior_sigma_deg, around)
    if not again.strong or explained(again.up) <= config.far_support_ratio * first:
        return fit
    if config.far_frame_ratio is not None:

        def frame(f: LineFit) -> float:  # segments explained by the up vector or a vanishing direction
            inlier = np.zeros(len(seg), dtype=bool)
            for d in (f.up, *f.vanishing):
                inlier |= np.abs(_normalised_residuals(normals, seg, K, d, config)) < config.inlier_sigmas
            return float((lengths * inlier).sum())

        if frame(again) <= config.far_frame_ratio * frame(fit):
            return fit
    angle = math.degrees(float(angular_error(again.up, u0)))
    again.reason = f"lines {angle:.0f} deg from the network's up vector"
    return again


def manhattan_cost(
    fit: LineFit, segments: np.ndarray, K: np.ndarray | torch.Tensor, config: LineConfig | None = None
) -> float:
    """Mean robust cost of all segments against the fit's Manhattan frame (for choosing a focal length).

    The frame is ``up``, the first horizontal vanishing direction made orthogonal to it, and their
    cross product (without a horizontal vanishing point, only ``up``). Each segment is scored by
    its best axis: ``log(1 + (z / c)^2)`` of its normalised residual, capped at ``z = inlier_sigmas``.
    """
    return float(manhattan_costs([fit], segments, _as_array(K).reshape(1, 3, 3), config)[0])


def manhattan_costs(
    fits: list[LineFit], segments: np.ndarray, Ks: np.ndarray, config: LineConfig | None = None
) -> np.ndarray:
    """:func:`manhattan_cost` of each fit with its intrinsics ``Ks`` ``(B, 3, 3)``, the same
    ``(N, 4)`` segments: ``(B,)``."""
    config = config or LineConfig()
    segments = _as_array(segments).reshape(-1, 4)
    if not len(segments) or not fits:
        return np.ones(len(fits))
    axes = []
    for fit in fits:
        u = fit.up
        if len(fit.vanishing):
            d = fit.vanishing[0] - (fit.vanishing[0] @ u) * u
            d = d / max(float(np.linalg.norm(d)), 1e-12)
            axes.append(np.stack((u, d, cross(u, d))))
        else:
            axes.append(np.stack((u, u, u)))  # the same axis thrice: its cost alone
    frame = np.stack(axes)  # (B, 3, 3): one axis a row
    Ks = _as_array(Ks).reshape(-1, 3, 3)
    normals = segment_normals(segments, Ks)[:, None]  # (B, 1, N, 3)
    z = _normalised_residuals(normals, segments, Ks[:, None], frame, config)  # (B, 3, N)
    costs = np.log1p((np.clip(z, -config.inlier_sigmas, config.inlier_sigmas) / config.cauchy_scale) ** 2)
    cap = math.log1p((config.inlier_sigmas / config.cauchy_scale) ** 2)
    return costs.min(-2).mean(-1) / cap  # type: ignore[no-any-return]
