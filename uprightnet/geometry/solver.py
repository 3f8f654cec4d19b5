"""The differentiable up-vector solver: weighted least squares on the unit sphere.

Problem:
    Given per-pixel camera-frame surface frames ``F_i = [n_i t_i b_i]``, scene layout vectors
    ``f_i`` and weights ``w_i``, find the unit vector

        u* = argmin_{|u| = 1}  sum_i sum_k (w_ik (F_ik . u - f_ik))^2,

    where ``F_ik`` is column ``k`` of ``F_i``. Stacking the rows ``w_ik F_ik^T`` into ``A`` and
    ``w_ik f_ik`` into ``b`` gives ``min |A u - b|^2`` s.t. ``|u| = 1``; with ``H = A^T A`` and
    ``g = A^T b`` the objective is ``u^T H u - 2 g^T u + const``.

Method (exact global minimum):
    The stationary points satisfy ``(H - lambda I) u = g``, ``|u| = 1`` (Gander 1989); the global
    minimum is the one with the smallest ``lambda``, which is ``<= sigma_1``, the smallest eigenvalue
    of ``H`` (the paper finds it as the smallest real eigenvalue of ``[[H, -I], [-g g^T, H]]``).
    We diagonalise the symmetric 3x3 ``H = Q diag(sigma) Q^T`` and solve the equivalent secular
    equation for ``mu = sigma_1 - lambda >= 0``:

        sum_k g'_k^2 / (sigma_k - sigma_1 + mu)^2 = 1,      g' = Q^T g,

    whose left side decreases monotonically in ``mu``; its root lies in a known bracket and is found
    to machine precision by Newton's method on ``1 / sqrt(phi) - 1``, which is concave and nearly
    linear, so the iteration rises monotonically from the bracket's lower end (Moré and Sorensen
    1983). The "hard case" (``g`` orthogonal to the eigenvector of ``sigma_1`` and no root with
    ``mu > 0``) gives ``mu = 0`` and a component along that eigenvector fixed by ``|u| = 1``.
    The 3x3 part runs in float64 whatever the input dtype.

Gradients:
    Not through the iteration: by implicit differentiation of the optimality conditions. Moving
    ``H`` and ``g`` moves the solution within the tangent plane of the sphere at ``u``:
    ``du = P (P (H - lambda I) P)^+ P (dg - dH u)`` with ``P = I - u u^T``. At degenerate inputs,
    where the minimiser is not unique and the true derivative is unbounded, the pseudo-inverse is
    damped (Tikhonov, relative ``DAMPING``), so gradients stay finite.

Performance:
    Forming ``H`` and ``g`` dominates; it is two batched matrix products over the pixels in the
    channel-first layout of the network's maps (frames from ``frame_map_to_frames`` are views of
    it, so no copy is made), about 8-9x the cost of merely reading the inputs on 2 CPU cores for 8
    images of 384x288 (``benchmarks/solver.py``). Contiguous ``(..., N, 3, 3)`` tensors pay one
    transposing copy first (roughly twice as slow). No per-sample Python loop. The 3x3 solve
    itself runs in numpy on the CPU (the same steps, :func:`_solve_arrays`, written once for
    both array modules; torch elsewhere): the line fits call it for one problem at a time, dozens
    of times a photo, where torch's per-operation overhead was the cost (a call 0.46 -> 0.16 ms,
    `benchmarks/fit_speed.py`).

Convention:
    ``frames[..., i, :, k]`` is column ``k`` (``n``, ``t``, ``b``) of pixel ``i``'s frame; weights
    multiply residuals (their squares multiply squared residuals). Noise-free data for a camera with
    ``up = (0, -1, 0)`` (floor frames with layout ``(1, 0, 0)``, wall frames with ``(0, 1, 0)``)
    returns ``(0, -1, 0)`` with ``lambda = 0``.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np

from uprightnet.geometry.arrays import Array, clamp_min, cross, namespace
from uprightnet.geometry.checks import check_last_dim, check_matrix

if TYPE_CHECKING:
    import torch
    from torch import Tensor
else:  # imported where a tensor first needs it (uprightnet.geometry.arrays)
    from uprightnet.lazy import torch_lazy as torch

__all__ = [
    "DAMPING",
    "FALLBACK_UP",
    "normal_equations",
    "orthogonality_equations",
    "solve_unit_norm_lstsq",
    "solve_unit_norm_lstsq_numpy",
    "solve_up",
]

FALLBACK_UP = (0.0, -1.0, 0.0)
"""Returned where a problem has no data (all weights zero): the up vector of a level camera."""

DAMPING = 1e-6
"""Relative Tikhonov damping of the backward pass's pseudo-inverse (relative to ``tr H + |g|``)."""

TINY = float(np.finfo(np.float64).tiny)

NEWTON_STEPS = 60
"""At most this many Newton steps; typically 4 to 7 reach machine precision."""


def normal_equations(frames: Tensor, layout: Tensor, weights: Tensor | None = None) -> tuple[Tensor, Tensor]:
    """Form ``H = A^T W^2 A`` and ``g = A^T W^2 b`` of the weighted problem.

    Half-precision inputs are promoted to float32 (their rounding error is too large for the
    solver); float32 and float64 are kept.

    Args:
        frames: ``(..., N, 3, 3)`` camera-frame surface frames, columns ``n, t, b``.
        layout: ``(..., N, 3)`` scene layout vectors ``f``.
        weights: ``(..., N, 3)`` per-column weights, or ``None`` for all ones. Zero weights remove
            a pixel (use them as a validity mask).

    Returns:
        ``H`` ``(..., 3, 3)`` and ``g`` ``(..., 3)``.
    """
    check_matrix(frames, 3, 3, "frames")
    check_last_dim(layout, 3, "layout")
    if layout.shape != frames.shape[:-1]:
        raise ValueError(
            f"layout must have shape {tuple(frames.shape[:-1])} to match frames "
            f"{tuple(frames.shape)}, got {tuple(layout.shape)}"
        )
    if weights is not None and weights.shape != layout.shape:
        raise ValueError(
            f"weights must have shape {tuple(layout.shape)} to match frames, got {tuple(weights.shape)}"
        )
    dtype = torch.promote_types(torch.promote_types(frames.dtype, layout.dtype), torch.float32)
    if weights is not None:
        dtype = torch.promote_types(dtype, weights.dtype)
    H, g = _normal_equations(frames, layout, weights, dtype)
    bad = ~(torch.isfinite(H).flatten(-2).all(-1) & torch.isfinite(g).all(-1))
    if bool(bad.any()):  # NaN or inf pixels: leave them out (rare: one more pass, only then)
        ok = torch.isfinite(frames).flatten(-2).all(-1) & torch.isfinite(layout).all(-1)
        if weights is not None:
            ok = ok & torch.isfinite(weights).all(-1)
        keep = ok.unsqueeze(-1)
        frames = torch.where(keep.unsqueeze(-1), frames, 0)
        layout = torch.where(keep, layout, 0)
        weights = torch.where(keep, weights if weights is not None else torch.ones_like(layout), 0)
        H, g = _normal_equations(frames, layout, weights, dtype)
    return H, g


def _normal_equations(
    frames: Tensor, layout: Tensor, weights: Tensor | None, dtype: torch.dtype
) -> tuple[Tensor, Tensor]:
    lead, n = frames.shape[:-3], frames.shape[-3]
    if n == 0:  # no pixels: an empty problem (solve_up returns FALLBACK_UP)
        zeros = torch.zeros(*lead, 3, 3, dtype=dtype, device=frames.device)
        return zeros, zeros[..., 0]
    # Work in the channel-first layout (column k, component c, pixel i) of the network's maps,
    # where the per-column weighting and the pixel reductions are contiguous: a no-copy view for
    # frames that come from maps (see ``frame_map_to_frames``), one transposing copy otherwise.
    cols = frames.reshape(-1, n, 3, 3).permute(0, 3, 2, 1).to(dtype).contiguous()  # (B, k, c, N)
    rhs = layout.reshape(-1, n, 3).transpose(-1, -2).to(dtype).contiguous()  # (B, k, N)
    if weights is not None:
        w = weights.reshape(-1, n, 3).transpose(-1, -2).to(dtype).contiguous()  # (B, k, N)
        cols = cols * w.unsqueeze(2)
        rhs = rhs * w
    batch = cols.shape[0]
    cols3 = cols.reshape(batch * 3, 3, n)  # (B * 3, c, N): one 3xN block per column k
    H = torch.bmm(cols3, cols3.transpose(-1, -2)).reshape(batch, 3, 3, 3).sum(1)
    g = torch.bmm(rhs.reshape(batch * 3, 1, n), cols3.transpose(-1, -2)).reshape(batch, 3, 3).sum(1)
    return H.reshape(*lead, 3, 3), g.reshape(*lead, 3)


@overload
def orthogonality_equations(vectors: Tensor, weights: Tensor | None = None) -> Tensor: ...
@overload
def orthogonality_equations(vectors: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray: ...
def orthogonality_equations(vectors: Any, weights: Any = None) -> Any:
    """``H = sum_j w_j v_j v_j^T``: the quadratic terms ``w_j (v_j . u)^2`` of constraints ``v_j . u = 0``.

    Line segments give such constraints (``m . up = 0`` for the normal ``m`` of a vertical
    segment's interpretation plane, ``d . up = 0`` for a horizontal vanishing direction ``d``; see
    :mod:`uprightnet.geometry.lines`). They add to the ``H`` of :func:`normal_equations` (``g`` is
    unchanged: their right-hand side is zero).

    Args:
        vectors: ``(..., M, 3)`` constraint vectors (any length; ``M`` may be 0): a tensor, or a
            numpy array (the line fit's inner loop; the result is then one too).
        weights: ``(..., M)`` non-negative weights of the squared residuals, or ``None`` (ones).

    Returns:
        ``(..., 3, 3)``.
    """
    check_last_dim(vectors, 3, "vectors")
    if vectors.ndim < 2:
        raise ValueError(f"vectors must have shape (..., M, 3), got {tuple(vectors.shape)}")
    if weights is not None and weights.shape != vectors.shape[:-1]:
        raise ValueError(
            f"weights must have shape {tuple(vectors.shape[:-1])} to match vectors, "
            f"got {tuple(weights.shape)}"
        )
    if isinstance(vectors, np.ndarray):
        v = vectors.astype(np.promote_types(vectors.dtype, np.float32), copy=False)
        v_w = v if weights is None else v * weights.astype(v.dtype, copy=False)[..., None]
        return v_w.swapaxes(-1, -2) @ v
    v = vectors.to(torch.promote_types(vectors.dtype, torch.float32))
    v_w = v if weights is None else v * weights.to(v.dtype).unsqueeze(-1)
    return v_w.transpose(-1, -2) @ v


def solve_up(
    frames: Tensor | None,
    layout: Tensor | None,
    weights: Tensor | None = None,
    method: Literal["secular", "gander"] = "secular",
    *,
    orthogonal: Tensor | None = None,
    orthogonal_weights: Tensor | None = None,
) -> Tensor:
    """Up vector that best aligns camera-frame surface frames with scene layout vectors (and lines).

    Solves ``min_{|u|=1} sum_i sum_k (w_ik (F_ik . u - f_ik))^2 + sum_j c_j (v_j . u)^2`` exactly
    (the global minimum), batched over the leading dimensions, differentiable in every input. The
    second sum holds constraints ``v_j . u = 0`` such as line segments (:func:`orthogonality_equations`).

    Args:
        frames: ``(..., N, 3, 3)`` camera-frame surface frames, columns ``n, t, b``; or ``None``
            together with ``layout`` (constraints only).
        layout: ``(..., N, 3)`` scene layout vectors ``f = (n_z, t_z, b_z)`` of the upright frame.
        weights: ``(..., N, 3)`` non-negative weights, or ``None`` (all ones).
        method: ``"secular"`` (default, robust everywhere) or ``"gander"``, the paper's 6x6
            eigenproblem (a reference: ill-conditioned in the hard case).
        orthogonal: ``(..., M, 3)`` constraint vectors ``v_j``, or ``None``.
        orthogonal_weights: ``(..., M)`` their weights ``c_j``, or ``None`` (ones).

    Returns:
        ``(..., 3)`` unit up vectors in camera coordinates, in the (promoted) input dtype. Where a
        problem has no data (all weights zero) the result is :data:`FALLBACK_UP` with zero gradient.
        Where the minimiser is not unique (e.g. ``g = 0`` with a repeated smallest eigenvalue, or
        constraints alone, whose sign is free) it is one of the minimisers, on the side of
        :data:`FALLBACK_UP` where the sign is free.
    """
    if (frames is None) != (layout is None):
        raise ValueError("frames and layout must be given together")
    if frames is None and orthogonal is None:
        raise ValueError("solve_up needs frames and layout, or orthogonal constraints, or both")
    H: Tensor | None = None
    g: Tensor | None = None
    if frames is not None and layout is not None:
        H, g = normal_equations(frames, layout, weights)
    if orthogonal is not None:
        H_lines = orthogonality_equations(orthogonal, orthogonal_weights)
        H = H_lines if H is None else H + H_lines.to(H.dtype)
        if g is None:
            g = torch.zeros(H.shape[:-1], dtype=H.dtype, device=H.device)
    assert H is not None and g is not None
    return solve_unit_norm_lstsq(H, g, method=method)[0]


def solve_unit_norm_lstsq(
    H: Tensor, g: Tensor, method: Literal["secular", "gander"] = "secular"
) -> tuple[Tensor, Tensor]:
    """Global minimiser of ``u^T H u - 2 g^T u`` over unit vectors ``u``.

    Args:
        H: ``(..., 3, 3)`` symmetric positive semi-definite (it is symmetrised here).
        g: ``(..., 3)``.
        method: see :func:`solve_up`.

    Returns:
        ``u`` ``(..., 3)`` (differentiable) and the Lagrange multiplier ``lambda`` ``(...)``
        (not differentiable), with ``(H - lambda I) u = g``.
    """
    check_matrix(H, 3, 3, "H")
    check_last_dim(g, 3, "g")
    if method not in ("secular", "gander"):
        raise ValueError(f"method must be 'secular' or 'gander', got {method!r}")
    H, g = torch.broadcast_tensors(H, g.unsqueeze(-1))
    g = g[..., 0]
    if torch.is_grad_enabled() and (H.requires_grad or g.requires_grad):
        return _unit_norm_function().apply(H, g, method)  # type: ignore[no-any-return]
    # no gradient wanted (the line fit's many small solves): the same forward, without autograd's cost
    _, u, lam, scale, _ = _solve_parts(H, g, method)
    out_dtype = torch.promote_types(H.dtype, g.dtype)
    return u.to(out_dtype), (lam * scale).to(out_dtype)


def solve_unit_norm_lstsq_numpy(H: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`solve_unit_norm_lstsq` (``secular``) on numpy arrays, without gradients: ``u``
    ``(..., 3)`` and ``lambda`` ``(...)`` in float64 for ``H`` ``(..., 3, 3)`` and ``g`` ``(..., 3)``
    (broadcast). The same steps (:func:`_solve_arrays`) for the line fit's inner loops, which
    solve dozens of 3x3 problems a photo, where a tensor's overhead would be the cost."""
    check_matrix(H, 3, 3, "H")
    check_last_dim(g, 3, "g")
    H, g = np.asarray(H, dtype=np.float64), np.asarray(g, dtype=np.float64)
    if H.shape[:-2] != g.shape[:-1]:
        H, g = np.broadcast_arrays(H, g[..., None])
        g = g[..., 0]
    with np.errstate(all="ignore"):  # the steps guard their divisions with where()
        _, u, lam, scale, _ = _solve_arrays(np, H, g, "secular", TINY)
    return u, lam * scale


def _work_dtype(device: torch.device) -> torch.dtype:
    return torch.float32 if device.type == "mps" else torch.float64


def _solve_arrays(xp: Any, H: Any, g: Any, method: str, tiny: float) -> tuple[Any, ...]:
    """The forward solve in array module ``xp`` (``numpy`` or ``torch``: the same calls in both;
    ``gander`` only in torch) on ``H`` ``(..., 3, 3)`` and ``g`` ``(..., 3)`` of the work dtype:
    ``(Hn, u, lam, scale, empty)``, the problem scaled so that ``tr H + |g| = 1`` (``scale``, ``0``
    exactly where it has no data: ``empty``, given :data:`FALLBACK_UP`), its solution and
    multiplier (of the scaled problem)."""
    if xp is np and H.shape == (3, 3) and g.shape == (3,) and np.isfinite(H).all() and np.isfinite(g).all():
        return _solve_one(H, g, tiny)  # the line fit's one problem at a time
    H = 0.5 * (H + H.swapaxes(-1, -2))
    scale = abs(H[..., 0, 0] + H[..., 1, 1] + H[..., 2, 2]) + xp.sqrt((g * g).sum(-1))
    empty = scale <= tiny
    scale = xp.where(empty, 1.0, scale)
    Hn = H / scale[..., None, None]
    gn = g / scale[..., None]
    u, lam = _gander_solve(Hn, gn) if method == "gander" else _secular_steps(xp, Hn, gn)
    u = xp.where(empty[..., None], xp.asarray(FALLBACK_UP, dtype=u.dtype, device=u.device), u)
    u = u / xp.sqrt((u * u).sum(-1))[..., None]
    lam = xp.where(empty, 0.0, lam)
    return Hn, u, lam, scale, empty


def _secular_steps(xp: Any, H: Any, g: Any) -> tuple[Any, Any]:
    """The secular equation's solve on the eigenbasis of ``H`` (already scaled so that ``tr H +
    |g| = 1``) in array module ``xp``."""
    sigma, Q = xp.linalg.eigh(H)  # ascending; (..., 3), (..., 3, 3)
    gp = (Q.swapaxes(-1, -2) @ g[..., None])[..., 0]  # g' = Q^T g
    gp2 = gp * gp
    delta = clamp_min(sigma - sigma[..., :1], 0.0)  # gaps to the smallest eigenvalue
    lo = clamp_min(xp.amax(abs(gp) - delta, -1), 0.0)
    hi = xp.maximum(xp.sqrt((g * g).sum(-1)), lo)
    mu = lo
    for _ in range(NEWTON_STEPS):  # vectorised; no gradient flows through it (see backward)
        den = delta + mu[..., None]
        inv = 1 / xp.where(den > 0, den, xp.inf)  # 0 where the gap and mu are both 0
        terms = gp2 * inv * inv
        phi = terms.sum(-1)
        dphi = -2 * (terms * inv).sum(-1)
        # Newton on h = phi^-1/2 - 1: step = -h / h' with h' = -phi' / (2 phi^3/2)
        step = 2 * phi * (1 - xp.sqrt(phi)) / dphi
        new = xp.minimum(xp.maximum(xp.where(xp.isfinite(step), mu + step, mu), mu), hi)
        moved = new - mu
        mu = new
        if not bool((moved > 1e-15 * mu).any()):  # converged everywhere (one sync per step)
            break
    den = delta + mu[..., None]
    coef = gp / xp.where(den > 0, den, xp.inf)  # 0 where den is; |coef_k| <= 1 by the bracket
    rest = (coef[..., 1:] ** 2).sum(-1)
    first = xp.sqrt(xp.maximum(coef[..., 0] ** 2, clamp_min(1 - rest, 0.0)))
    # tie-break where the sign is free (hard case): prefer the level camera's side (u_y < 0)
    sign = xp.where(coef[..., 0] != 0, xp.sign(coef[..., 0]), xp.where(Q[..., 1, 0] > 0, -1.0, 1.0))
    coef = xp.concatenate(((sign * first)[..., None], coef[..., 1:]), -1)
    u = (Q @ coef[..., None])[..., 0]
    return u, sigma[..., 0] - mu


def _solve_one(H: np.ndarray, g: np.ndarray, tiny: float) -> tuple[Any, ...]:
    """:func:`_solve_arrays` (``secular``) for one finite problem, ``H`` ``(3, 3)`` and ``g``
    ``(3,)`` in float64, its scalar steps on Python floats: the same operations in the same order,
    each rounded as numpy rounds it (the eigenbasis and the products with ``Q`` are numpy's own
    calls), so the same numbers, bit for bit (``tests/geometry/test_solver.py``), in about a
    third of the time: the line fit solves dozens of these a photo, where numpy's overhead on
    3-vectors was the cost."""
    H = 0.5 * (H + H.swapaxes(-1, -2))
    gg = g.tolist()
    scale = abs(float(H[0, 0]) + float(H[1, 1]) + float(H[2, 2])) + math.sqrt(
        gg[0] * gg[0] + gg[1] * gg[1] + gg[2] * gg[2]
    )
    empty = scale <= tiny
    scale = 1.0 if empty else scale
    Hn = H / scale
    gn = g / scale
    if empty:
        u = np.asarray(FALLBACK_UP, dtype=np.float64)
        lam = 0.0
    else:
        u, lam = _secular_steps_one(Hn, gn)
    uu = u.tolist()
    u = u / math.sqrt(uu[0] * uu[0] + uu[1] * uu[1] + uu[2] * uu[2])
    return Hn, u, np.float64(lam), np.float64(scale), np.bool_(empty)


def _secular_steps_one(H: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, float]:
    """:func:`_secular_steps` for one problem (see :func:`_solve_one`)."""
    sigma, Q = np.linalg.eigh(H)
    gp = (Q.swapaxes(-1, -2) @ g[..., None])[..., 0]
    s = sigma.tolist()
    p = gp.tolist()
    p2 = [x * x for x in p]
    delta = [max(x - s[0], 0.0) for x in s]
    lo = max(max(abs(p[k]) - delta[k] for k in range(3)), 0.0)
    gg = g.tolist()
    hi = max(math.sqrt(gg[0] * gg[0] + gg[1] * gg[1] + gg[2] * gg[2]), lo)
    mu = lo
    for _ in range(NEWTON_STEPS):
        inv = [1 / d if d > 0 else 0.0 for d in (delta[0] + mu, delta[1] + mu, delta[2] + mu)]
        terms = [p2[k] * inv[k] * inv[k] for k in range(3)]
        phi = terms[0] + terms[1] + terms[2]
        dphi = -2 * (terms[0] * inv[0] + terms[1] * inv[1] + terms[2] * inv[2])
        step = 2 * phi * (1 - math.sqrt(phi)) / dphi if dphi != 0 else math.nan
        new = min(max(mu + step if math.isfinite(step) else mu, mu), hi)
        moved = new - mu
        mu = new
        if not moved > 1e-15 * mu:
            break
    coef = [p[k] / (delta[k] + mu) if delta[k] + mu > 0 else p[k] / math.inf for k in range(3)]
    rest = coef[1] * coef[1] + coef[2] * coef[2]
    first = math.sqrt(max(coef[0] * coef[0], max(1 - rest, 0.0)))
    sign = math.copysign(1.0, coef[0]) if coef[0] != 0 else (-1.0 if Q[1, 0] > 0 else 1.0)
    u = (Q @ np.array([sign * first, coef[1], coef[2]])[..., None])[..., 0]
    return u, s[0] - mu


def _gander_solve(H: Tensor, g: Tensor) -> tuple[Tensor, Tensor]:
    """The paper's route: ``lambda`` = smallest real eigenvalue of ``[[H, -I], [-g g^T, H]]``."""
    eye = torch.eye(3, dtype=H.dtype, device=H.device).expand_as(H)
    block = torch.cat((torch.cat((H, -eye), -1), torch.cat((-g.unsqueeze(-1) * g.unsqueeze(-2), H), -1)), -2)
    eig = torch.linalg.eigvals(block)  # (..., 6) complex
    real = eig.real
    tol = 1e-6 * (1 + real.abs())
    lam = torch.where(eig.imag.abs() <= tol, real, torch.full_like(real, torch.inf)).amin(-1)
    u = torch.linalg.solve(H - lam[..., None, None] * eye, g.unsqueeze(-1)).squeeze(-1)
    return u / torch.linalg.vector_norm(u, dim=-1, keepdim=True), lam


def tangent_basis(u: Array) -> Array:
    """``(..., 3) -> (..., 3, 2)``: an orthonormal basis of the plane orthogonal to unit ``u`` (a
    tensor or a numpy array, :mod:`uprightnet.geometry.arrays`)."""
    xp = namespace(u)
    axis = xp.eye(3, dtype=u.dtype, device=u.device)[abs(u).argmin(-1)]  # the axis least along u
    t1 = axis - (axis * u).sum(-1, keepdims=True) * u
    t1 = t1 / xp.linalg.vector_norm(t1, axis=-1, keepdims=True)
    t2 = cross(u, t1)
    return xp.stack((t1, t2), -1)  # type: ignore[no-any-return]


def _solve_parts(H: Tensor, g: Tensor, method: str) -> tuple[Tensor, ...]:
    """The forward solve in the work dtype: ``(Hn, u, lam, scale, empty)`` (:func:`_solve_arrays`)."""
    work = _work_dtype(H.device)
    Hw, gw = H.detach().to(work), g.detach().to(work)
    tiny = torch.finfo(work).tiny
    if H.device.type == "cpu" and method == "secular":
        # the same steps on numpy views: a 3x3 problem is a few dozen operations on 3-vectors,
        # where torch's per-operation overhead (about 4x numpy's) is the cost
        with np.errstate(all="ignore"):  # the steps guard their divisions with where()
            parts = _solve_arrays(np, Hw.numpy(), gw.numpy(), method, tiny)
        return tuple(torch.as_tensor(np.asarray(a)) for a in parts)
    return _solve_arrays(torch, Hw, gw, method, tiny)


@functools.cache
def _unit_norm_function() -> Any:
    """The solve as a ``torch.autograd.Function`` (made on first use: torch is imported then)."""

    class _UnitNormLstsq(torch.autograd.Function):
        @staticmethod
        def forward(ctx: Any, H: Tensor, g: Tensor, method: str) -> tuple[Tensor, Tensor]:
            out_dtype = torch.promote_types(H.dtype, g.dtype)
            Hn, u, lam, scale, empty = _solve_parts(H, g, method)
            ctx.save_for_backward(Hn, u, lam, scale, empty)
            ctx.out_dtype = (H.dtype, g.dtype)
            lam_out = (lam * scale).to(out_dtype)
            ctx.mark_non_differentiable(lam_out)
            return u.to(out_dtype), lam_out

        @staticmethod
        def backward(ctx: Any, grad_u: Tensor, _grad_lam: Tensor) -> tuple[Tensor, Tensor, None]:
            Hn, u, lam, scale, empty = ctx.saved_tensors
            v = grad_u.to(Hn.dtype)
            eye = torch.eye(3, dtype=Hn.dtype, device=Hn.device)
            basis = tangent_basis(u)  # (..., 3, 2)
            M = basis.transpose(-1, -2) @ (Hn - lam[..., None, None] * eye) @ basis  # (..., 2, 2)
            evals, evecs = torch.linalg.eigh(M)
            damped = evals / (evals * evals + DAMPING**2)  # pseudo-inverse, Tikhonov-damped
            Mpinv = evecs @ (damped.unsqueeze(-1) * evecs.transpose(-1, -2))
            a = basis @ (Mpinv @ (basis.transpose(-1, -2) @ v.unsqueeze(-1)))  # (..., 3, 1)
            a = a.squeeze(-1) / scale.unsqueeze(-1)  # undo the scaling of H and g
            a = torch.where(empty.unsqueeze(-1), 0, a)
            grad_g = a
            outer = a.unsqueeze(-1) * u.unsqueeze(-2)
            grad_H = -0.5 * (outer + outer.transpose(-1, -2))
            h_dtype, g_dtype = ctx.out_dtype
            return grad_H.to(h_dtype), grad_g.to(g_dtype), None

    return _UnitNormLstsq
