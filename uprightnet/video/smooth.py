"""Pitch and roll filtered over time: a robust Rauch-Tung-Striebel smoother of per-frame estimates.

Model: pitch and roll are two independent random walks in time, ``x(t + dt) = x(t) + w`` with
``var(w) = q dt`` (``q = rate^2``, :attr:`SmoothConfig.rate_deg` the RMS change of the true
tilt over one second), each observed on the frames that were estimated with that frame's own
standard deviation (:attr:`uprightnet.inference.Estimate.sigma_pitch`, ``sigma_roll``, with
:attr:`SmoothConfig.floor_deg` under them). The smoother is the exact posterior mean of that
linear-Gaussian model given the whole clip (a Kalman filter forwards, then the RTS pass
backwards), so frames that were not estimated are interpolated, a variable frame rate only
changes ``dt``, and a weak estimate, whose sigma is large, moves the track little. It is made
robust by re-weighting: an estimate further than :attr:`SmoothConfig.outlier_sigmas` from the
smoothed track (in units of its innovation's standard deviation) has its variance inflated by the
square of that excess, and the track is smoothed again (:attr:`SmoothConfig.robust_steps` times):
a Huber-like M-estimate, so one wrong frame (a false line family, a turned guess) is not
averaged into its neighbours.

Why pitch and roll rather than the rotation itself: the up vector has two degrees of freedom and
pitch/roll is a chart of its sphere that is singular only at a camera looking straight up or
down; between frames the tilt changes by a fraction of a degree, where filtering in the chart and
on the sphere agree to second order, and the chart keeps every step a scalar Kalman update.
Angles are radians (the API's convention); ``rate_deg``, ``floor_deg`` are degrees, as configs are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uprightnet.video.config import SmoothConfig

__all__ = ["SmoothConfig", "Track", "smooth_track"]  # SmoothConfig lives in uprightnet.video.config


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
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    z = np.asarray(angles, dtype=np.float64).reshape(len(t), 2)
    s = np.asarray(sigma, dtype=np.float64).reshape(len(t), 2)
    if len(t) and np.any(np.diff(t) < 0):
        raise ValueError("frame times must not decrease")
    observed = np.isfinite(z) & np.isfinite(s)
    if not observed.any():
        raise ValueError("no frame of the clip was estimated")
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
