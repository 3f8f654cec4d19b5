"""Pitch and roll filtered over time: robust Rauch-Tung-Striebel smoothers of per-frame estimates.

Two models. **With the camera's rotation between frames tracked** (:func:`smooth_linked`, the
default of :mod:`uprightnet.video`; the rotations from :mod:`uprightnet.video.motion`): the
world's up vector is one direction, and frame ``t`` sees it as ``u_t = C_t w`` where ``C_t`` is
the product of the tracked rotations since the first frame. Every estimate ``z_t`` is carried back
into the first frame (``C_t^T z_t``, its covariance rotated alike), where the one unknown ``w`` is
smoothed as a slow random walk (the tracked rotations' drift, :attr:`SmoothConfig.drift_deg`) in
the tangent plane of its first guess (a gnomonic chart, full 2x2 covariances), and carried forward
again. So every estimate informs every frame, the camera's own turns (a pan, a shake) are followed
exactly, not smoothed away, and a stretch of confidently wrong frames is outvoted by the rest of
the clip. A link that could not be measured (too few points agree: a textureless wall, a cut) is
bridged, not cut: no turn is assumed there and ``w`` may change by :attr:`SmoothConfig.gap_deg`
more (a camera turns by little about anything but the vertical in one frame, and a turn about
the vertical leaves the up vector where it was), so that a few lost links do not leave a stretch
of the clip to its own estimates, while a cut whose two sides' estimates disagree still jumps.

**Each frame's tilt a random walk** (:func:`smooth_track`). Model: pitch and roll are two
independent random walks in time, ``x(t + dt) = x(t) + w`` with ``var(w) = q dt`` (``q = rate^2``,
:attr:`SmoothConfig.rate_deg` the RMS change of the true tilt over one second), each observed on the
frames that were estimated with that frame's own standard deviation
(:attr:`uprightnet.inference.Estimate.sigma_pitch`, ``sigma_roll``, with
:attr:`SmoothConfig.floor_deg` under them). The smoother is the exact posterior mean of that linear-
Gaussian model given the whole clip (a Kalman filter forwards, then the RTS pass backwards), so
frames that were not estimated are interpolated, a variable frame rate only changes ``dt``, and a
weak estimate, whose sigma is large, moves the track little. It is made robust by re-weighting: an
estimate further than :attr:`SmoothConfig.outlier_sigmas` from the smoothed track (in units of its
innovation's standard deviation) has its variance inflated by the square of that excess, and the
track is smoothed again (:attr:`SmoothConfig.robust_steps` times): a Huber-like M-estimate, so one
wrong frame (a false line family, a turned guess) is not averaged into its neighbours.

Why the random walk is on pitch and roll rather than on the rotation itself: the up vector has two
degrees of freedom and pitch/roll is a chart of its sphere that is singular only at a camera looking
straight up or down; between frames the tilt changes by a fraction of a degree, where filtering in
the chart and on the sphere agree to second order, and the chart keeps every step a scalar Kalman
update.
Angles are radians (the API's convention); ``rate_deg``, ``floor_deg`` are degrees, as configs are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uprightnet.geometry.angles import pitch_roll_from_up, up_from_pitch_roll
from uprightnet.geometry.solver import tangent_basis
from uprightnet.geometry.uncertainty import pitch_roll_covariance, pitch_roll_std
from uprightnet.video.config import SmoothConfig

__all__ = ["SmoothConfig", "Track", "smooth_linked", "smooth_track"]  # SmoothConfig: uprightnet.video.config


@dataclass
class Track:
    """The smoothed pitch and roll of every frame (radians)."""

    angles: np.ndarray  # (T, 2) pitch, roll
    sigma: np.ndarray  # (T, 2) their posterior standard deviations
    outlier: np.ndarray  # (T,) bool: an estimate the robust passes down-weighted


def _rts(t: np.ndarray, z: np.ndarray, var: np.ndarray, q: float) -> tuple[np.ndarray, np.ndarray]:
    """Random-walk RTS smoother of ``z`` ``(T, C)`` with variances ``var`` (``inf``: not observed).

    Returns the smoothed means and variances, ``(T, C)`` each."""
    n, c = z.shape
    x_f, p_f = np.zeros((n, c)), np.zeros((n, c))
    p_pred = np.zeros((n, c))
    x, p = np.zeros(c), np.full(c, np.inf)
    for k in range(n):  # (inf / inf before the first observation is replaced below)
        dt = t[k] - t[k - 1] if k else 0.0
        p_k = p + q * max(dt, 0.0)
        seen = np.isfinite(var[k]) & np.isfinite(z[k])
        first = seen & np.isinf(p_k)  # the first observation sets the state
        with np.errstate(invalid="ignore"):
            gain = np.where(seen & ~first, p_k / np.where(seen, p_k + var[k], 1.0), 0.0)
            gain = np.where(first, 1.0, gain)
            x = np.where(seen, x + gain * (np.where(seen, z[k], 0.0) - x), x)
            p = np.where(first, var[k], np.where(seen, (1 - gain) * p_k, p_k))
        x_f[k], p_f[k], p_pred[k] = x, p, p_k
    x_s, p_s = x_f.copy(), p_f.copy()
    for k in range(n - 2, -1, -1):
        nxt = p_pred[k + 1]
        before = np.isinf(p_f[k])  # before the first observation: the track walks back from it
        step = q * max(t[k + 1] - t[k], 0.0)
        ok = ~before & (nxt > 0)
        gain = np.where(ok, p_f[k] / np.where(ok, nxt, 1.0), 0.0)
        smoothed = x_f[k] + gain * (x_s[k + 1] - x_f[k])  # the random walk predicts x_f[k] itself
        x_s[k] = np.where(before, x_s[k + 1], smoothed)
        with np.errstate(invalid="ignore"):  # inf - inf where `before`, not used there
            p_back = p_f[k] + gain * gain * (p_s[k + 1] - nxt)
        p_s[k] = np.where(before, p_s[k + 1] + step, p_back)
    return x_s, p_s


def _estimates(
    times: np.ndarray, angles: np.ndarray, sigma: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The smoothers' inputs as float64 ``(T,)``, ``(T, 2)``, ``(T, 2)`` arrays and which angles
    were estimated ``(T, 2)``; checks that the times do not decrease and that some frame was
    estimated."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    z = np.asarray(angles, dtype=np.float64).reshape(len(t), 2)
    s = np.asarray(sigma, dtype=np.float64).reshape(len(t), 2)
    if len(t) and np.any(np.diff(t) < 0):
        raise ValueError("frame times must not decrease")
    observed = np.isfinite(z) & np.isfinite(s)
    if not observed.any():
        raise ValueError("no frame of the clip was estimated")
    return t, z, s, observed


def smooth_track(
    times: np.ndarray, angles: np.ndarray, sigma: np.ndarray, config: SmoothConfig | None = None
) -> Track:
    """Smooth per-frame pitch and roll over a clip.

    Args:
        times: ``(T,)`` seconds, non-decreasing (a variable frame rate is fine).
        angles: ``(T, 2)`` estimated pitch and roll (radians); NaN where a frame was not estimated.
        sigma: ``(T, 2)`` their standard deviations (radians; ``inf`` or NaN: not estimated).
        config: :class:`SmoothConfig`.

    Returns:
        :class:`Track`. Before the first and after the last estimate the track holds its end value.
    """
    config = config or SmoothConfig()
    t, z, s, observed = _estimates(times, angles, sigma)
    floor = math.radians(config.floor_deg)
    base = np.where(observed, s * s + floor * floor, np.inf)
    q = math.radians(config.rate_deg) ** 2
    var = base
    outlier = np.zeros(len(t), dtype=bool)
    x, p = _rts(t, z, var, q)
    for _ in range(config.robust_steps):
        innovation = np.where(observed, np.abs(z - x) / np.sqrt(base + p), 0.0)
        excess = np.maximum(innovation / config.outlier_sigmas, 1.0)
        outlier = np.asarray((excess > 1.0).any(-1))
        var = base * excess * excess
        x, p = _rts(t, z, var, q)
    return Track(x, np.sqrt(p), outlier)


def _rts_plane(
    t: np.ndarray, y: np.ndarray, R: np.ndarray, seen: np.ndarray, q: float, extra: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Random-walk RTS smoother of 2-vectors ``y`` ``(T, 2)`` with full covariances ``R``
    ``(T, 2, 2)``, observed where ``seen`` ``(T,)`` (at least once); process noise ``q dt I``, and
    ``extra[k] I`` more on the step into frame ``k`` (``(T,)``).

    Returns the smoothed means ``(T, 2)`` and covariances ``(T, 2, 2)``."""
    n = len(t)
    eye = np.eye(2)
    x_f, p_f, p_pred = np.zeros((n, 2)), np.zeros((n, 2, 2)), np.zeros((n, 2, 2))
    started = np.zeros(n, dtype=bool)
    x, p = np.zeros(2), np.zeros((2, 2))
    on = False
    for k in range(n):
        step = (q * max(t[k] - t[k - 1], 0.0) + extra[k]) * eye if k else 0.0 * eye
        p_k = p + step
        if seen[k] and not on:
            x, p, on = y[k].copy(), R[k].copy(), True
        elif seen[k]:
            gain = p_k @ np.linalg.inv(p_k + R[k])
            x = x + gain @ (y[k] - x)
            p = (eye - gain) @ p_k
        else:
            p = p_k
        x_f[k], p_f[k], p_pred[k], started[k] = x, p, p_k, on
    x_s, p_s = x_f.copy(), p_f.copy()
    for k in range(n - 2, -1, -1):
        step = (q * max(t[k + 1] - t[k], 0.0) + extra[k + 1]) * eye
        if not started[k]:  # before the first observation: the track walks back from it
            x_s[k], p_s[k] = x_s[k + 1], p_s[k + 1] + step
            continue
        gain = p_f[k] @ np.linalg.inv(p_pred[k + 1])
        x_s[k] = x_f[k] + gain @ (x_s[k + 1] - x_f[k])
        p_s[k] = p_f[k] + gain @ (p_s[k + 1] - p_pred[k + 1]) @ gain.T
    return x_s, p_s


def smooth_linked(
    times: np.ndarray,
    angles: np.ndarray,
    sigma: np.ndarray,
    rotations: np.ndarray,
    config: SmoothConfig | None = None,
) -> Track:
    """Smooth per-frame pitch and roll over a clip whose camera rotations between frames are known.

    Args:
        times: ``(T,)`` seconds, non-decreasing.
        angles: ``(T, 2)`` estimated pitch and roll (radians); NaN where a frame was not estimated.
        sigma: ``(T, 2)`` their standard deviations (radians; ``inf`` or NaN: not estimated).
        rotations: ``(T, 3, 3)``: ``rotations[t]`` maps frame ``t - 1``'s camera coordinates to
            frame ``t``'s (:mod:`uprightnet.video.motion`); NaN where it was not measured (see
            the module); ``rotations[0]`` is ignored.
        config: :class:`SmoothConfig` (``drift_deg``, ``gap_deg``, ``floor_deg``,
            ``outlier_sigmas``, ``robust_steps``).

    Returns:
        :class:`Track`.
    """
    config = config or SmoothConfig()
    t, z, s, observed = _estimates(times, angles, sigma)
    n = len(t)
    rot = np.asarray(rotations, dtype=np.float64).reshape(n, 3, 3)
    seen = np.asarray(observed.all(-1), dtype=bool)  # both angles: the frame's up vector
    if not seen.any():
        raise ValueError("no frame of the clip was estimated")
    linked = np.asarray(np.isfinite(rot).all((-1, -2)), dtype=bool)
    linked[0] = True
    rot = np.where(linked[:, None, None], rot, np.eye(3))  # an unmeasured link: no turn, and
    extra = np.where(linked, 0.0, math.radians(config.gap_deg) ** 2)  # the up vector freer there
    floor = math.radians(config.floor_deg)
    q = math.radians(config.drift_deg) ** 2
    C = np.empty((n, 3, 3))  # the first frame's coordinates -> frame k's
    C[0] = np.eye(3)
    for k in range(1, n):
        C[k] = rot[k] @ C[k - 1]
    zk, sk = np.nan_to_num(z), np.where(seen[:, None], s, 1.0)
    u = up_from_pitch_roll(zk[:, 0], zk[:, 1])
    cov = pitch_roll_covariance(u, np.sqrt(sk * sk + floor * floor))
    m = np.einsum("kji,kj->ki", C, u)  # C_k^T u_k: each estimate in the first frame
    cov_m = C.swapaxes(-1, -2) @ cov @ C
    weight = np.where(seen, 1 / np.trace(cov_m, axis1=-2, axis2=-1), 0.0)
    w0 = (weight[:, None] * m).sum(0)
    w0 /= np.linalg.norm(w0)
    B = tangent_basis(w0)  # (3, 2)
    depth = np.clip(m @ w0, 1e-6, None)
    y = (m @ B) / depth[:, None]  # gnomonic chart at w0
    base = B.T @ cov_m @ B / (depth * depth)[:, None, None] + 1e-18 * np.eye(2)
    x, p = _rts_plane(t, y, base, seen, q, extra)
    outlier = np.zeros(n, dtype=bool)
    for _ in range(config.robust_steps):
        r = y - x
        d = np.sqrt(np.einsum("ki,kij,kj->k", r, np.linalg.inv(base + p), r))
        excess = np.where(seen, np.maximum(d / config.outlier_sigmas, 1.0), 1.0)
        outlier = seen & (excess > 1.0)
        x, p = _rts_plane(t, y, base * (excess * excess)[:, None, None], seen, q, extra)
    w = w0 + x @ B.T
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    up = np.einsum("kij,kj->ki", C, w)
    pitch, roll = pitch_roll_from_up(up)
    angles_out = np.stack((pitch, roll), -1)
    sigma_out = pitch_roll_std(up, C @ (B @ p @ B.T) @ C.swapaxes(-1, -2))
    return Track(angles_out, sigma_out, outlier)
