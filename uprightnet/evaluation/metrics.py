"""Scores of up-vector predictions: mean and median angular, pitch and roll errors, and AUC.

Errors use the geometry package's definitions (one copy): angular error ``acos(u . u_gt)``, absolute
pitch difference, absolute roll difference wrapped to (-180, 180]. ``AUC@t`` is the area under the
recall-versus-error curve from 0 to ``t`` degrees, divided by ``t`` (1 when every error is 0, 0 when
none is below ``t``). Worked example: errors (0.5, 2, 20) give AUC@1 = (1/3) * 0.5 = 0.1667.
"""

from __future__ import annotations

import numpy as np
import torch

from uprightnet.geometry import angular_error, pitch_roll_errors

THRESHOLDS_DEG = (1.0, 5.0, 10.0)


def errors_deg(up: np.ndarray, up_gt: np.ndarray) -> dict[str, np.ndarray]:
    """``(N, 3), (N, 3) -> {"angle", "pitch", "roll"}``, each ``(N,)`` in degrees."""
    u = torch.as_tensor(np.asarray(up, dtype=np.float64))
    g = torch.as_tensor(np.asarray(up_gt, dtype=np.float64))
    u = u / u.norm(dim=-1, keepdim=True)
    g = g / g.norm(dim=-1, keepdim=True)
    dp, dr = pitch_roll_errors(u, g)
    return {
        "angle": torch.rad2deg(angular_error(u, g)).numpy(),
        "pitch": torch.rad2deg(dp).numpy(),
        "roll": torch.rad2deg(dr).numpy(),
    }


def auc(errors: np.ndarray, threshold: float) -> float:
    """Normalised area under the cumulative error curve up to ``threshold`` (see module doc)."""
    e = np.sort(np.asarray(errors, dtype=np.float64))
    n = len(e)
    if n == 0:
        return float("nan")
    # recall(x) = (number of errors <= x) / n is a step function; integrate it exactly on [0, t]
    clipped = np.minimum(e, threshold)
    return float(np.sum(threshold - clipped) / (n * threshold))


def summarize(errors: dict[str, np.ndarray]) -> dict[str, float]:
    """Mean and median of each error, AUC of the angular error, and the count."""
    out: dict[str, float] = {"count": len(errors["angle"])}
    for key in ("angle", "pitch", "roll"):
        values = errors[key]
        out[f"{key}_mean_deg"] = float(np.mean(values)) if len(values) else float("nan")
        out[f"{key}_median_deg"] = float(np.median(values)) if len(values) else float("nan")
    for t in THRESHOLDS_DEG:
        out[f"auc@{t:g}"] = auc(errors["angle"], t)
    return out
