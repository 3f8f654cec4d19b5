"""Uncertainty of an up vector on the unit sphere, from the Hessian of the constrained objective.

Convention:
    The solver minimises ``E(u) = u^T H u - 2 g^T u`` over unit ``u``, where every term is a squared
    residual times its inverse variance, so ``E / 2`` is a negative log-likelihood. At the minimum
    ``(H - lambda I) u = g``; on the tangent plane of the sphere at ``u`` (projector
    ``P = I - u u^T``) the Hessian of ``E / 2`` is ``P (H - lambda I) P``, and the covariance of
    ``u`` is its pseudo-inverse, a ``(3, 3)`` matrix of rank 2 with ``u`` in its null space.
    Standard deviations of pitch and roll follow through their gradients at ``u``.

Worked example:
    ``H = diag(100, 0, 100)``, ``g = 0``: the minimiser is ``u = (0, -1, 0)`` with ``lambda = 0``;
    the covariance is ``diag(0.01, 0, 0.01)``, so pitch and roll each have a standard deviation of
    0.1 rad.

:func:`pitch_roll_covariance` goes the other way, from independent pitch and roll errors to the
covariance of ``u`` (a per-frame estimate carried into another frame, :mod:`uprightnet.video`).

:func:`pitch_focal_sensitivity` is how far the pitch of an up vector found through the image (its
vertical vanishing point, the principal point fixed) moves with the focal length: the vanishing
point at distance ``r`` from the principal point gives ``|pitch| = atan(f / r)``, so
``d pitch / d log f = sin(pitch) cos(pitch)``; the roll, the vanishing point's direction from the
principal point, does not move at all.

Every function takes torch tensors or numpy arrays (the line fit's) and answers in kind.
"""

from __future__ import annotations

from uprightnet.geometry.arrays import Array, namespace
from uprightnet.geometry.checks import check_last_dim, check_matrix
from uprightnet.geometry.solver import tangent_basis

__all__ = ["pitch_focal_sensitivity", "pitch_roll_covariance", "pitch_roll_std", "up_covariance"]


def up_covariance(H: Array, u: Array, lam: Array, eps: float = 1e-12) -> Array:
    """Covariance of the constrained minimiser ``u`` on its tangent plane.

    Args:
        H: ``(..., 3, 3)`` the objective's matrix.
        u: ``(..., 3)`` the unit minimiser.
        lam: ``(...)`` the Lagrange multiplier (``solve_unit_norm_lstsq``'s second output).
        eps: curvature below which a tangent direction counts as unconstrained.

    Returns:
        ``(..., 3, 3)`` covariances; an unconstrained direction gets an infinite variance.
    """
    check_matrix(H, 3, 3, "H")
    check_last_dim(u, 3, "u")
    xp = namespace(H)
    dtype = xp.promote_types(H.dtype, xp.float64)
    H, u, lam = (xp.asarray(a, dtype=dtype) for a in (H, u, lam))
    eye = xp.eye(3, dtype=dtype, device=H.device)
    basis = tangent_basis(u)  # (..., 3, 2), the same basis as the solver's backward pass
    M = basis.swapaxes(-1, -2) @ (0.5 * (H + H.swapaxes(-1, -2)) - lam[..., None, None] * eye) @ basis
    evals, evecs = xp.linalg.eigh(M)  # (..., 2)
    inv = xp.where(evals > eps, 1 / xp.clip(evals, eps, None), xp.inf)
    cov2 = evecs @ (inv[..., None] * evecs.swapaxes(-1, -2))
    cov2 = xp.where(xp.isnan(cov2), xp.inf, cov2)
    return basis @ cov2 @ basis.swapaxes(-1, -2)  # type: ignore[no-any-return]


def pitch_roll_std(u: Array, cov: Array) -> Array:
    """Standard deviations of pitch and roll (radians) of ``u`` with covariance ``cov``.

    Args:
        u: ``(..., 3)`` unit up vectors.
        cov: ``(..., 3, 3)`` covariances (:func:`up_covariance`).

    Returns:
        ``(..., 2)``: ``(sigma_pitch, sigma_roll)``; infinite where unconstrained.
    """
    check_last_dim(u, 3, "u")
    check_matrix(cov, 3, 3, "cov")
    xp = namespace(cov)
    u = xp.asarray(u, dtype=cov.dtype)
    x, y, z = u[..., 0], u[..., 1], u[..., 2]
    zero = xp.zeros_like(z)
    rho2 = xp.clip(x * x + y * y, 1e-24, None)
    d_pitch = xp.stack((zero, zero, 1 / xp.sqrt(rho2)), -1)  # d asin(z) = dz / sqrt(1 - z^2)
    d_roll = xp.stack((-y / rho2, x / rho2, zero), -1)  # d atan2(x, -y)
    J = xp.stack((d_pitch, d_roll), -2)  # (..., 2, 3)
    finite = xp.isfinite(cov).all(-1).all(-1)
    safe = xp.where(finite[..., None, None], cov, xp.zeros_like(cov))
    var = ((J @ safe) * J).sum(-1)
    std = xp.sqrt(xp.clip(var, 0, None))
    return xp.where(finite[..., None], std, xp.inf)  # type: ignore[no-any-return]


def pitch_roll_covariance(u: Array, std: Array) -> Array:
    """The covariance of ``u`` whose pitch and roll have independent errors of ``std``: the
    inverse of :func:`pitch_roll_std` (``pitch_roll_std(u, pitch_roll_covariance(u, s)) == s``
    away from the poles).

    Args:
        u: ``(..., 3)`` unit up vectors.
        std: ``(..., 2)`` standard deviations of pitch and roll (radians).

    Returns:
        ``(..., 3, 3)`` covariances of rank 2 (tangent to the sphere at ``u``).
    """
    check_last_dim(u, 3, "u")
    check_last_dim(std, 2, "std")
    xp = namespace(u)
    x, y, z = u[..., 0], u[..., 1], u[..., 2]
    rho = xp.sqrt(xp.clip(x * x + y * y, 1e-24, None))  # cos(pitch)
    d_pitch = xp.stack((-x * z / rho, -y * z / rho, rho), -1)  # d up / d pitch
    d_roll = xp.stack((-y, x, xp.zeros_like(z)), -1)  # d up / d roll
    J = xp.stack((d_pitch, d_roll), -1)  # (..., 3, 2)
    var = std * std
    return (J * var[..., None, :]) @ J.swapaxes(-1, -2)  # type: ignore[no-any-return]


def pitch_focal_sensitivity(u: Array) -> Array:
    """``d pitch / d log f`` of up vectors ``u`` found through the image (the module's docstring):
    ``sin(pitch) cos(pitch) = u_z sqrt(u_x^2 + u_y^2)``; 0 for a level camera and looking straight
    up or down, largest (1/2) at 45 degrees.

    Args:
        u: ``(..., 3)`` unit up vectors.

    Returns:
        ``(...)`` radians of pitch per unit of ``log f``.
    """
    check_last_dim(u, 3, "u")
    xp = namespace(u)
    x, y, z = u[..., 0], u[..., 1], u[..., 2]
    return z * xp.sqrt(x * x + y * y)  # type: ignore[no-any-return]
