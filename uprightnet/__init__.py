"""uprightnet: the camera's pitch and roll (the world up vector) from a single photo.

Conventions (see ``docs/conventions.md``): camera frame x right, y down, z forward; ``up`` is the
world-up vector in camera coordinates, ``(0, -1, 0)`` for a level camera; ``pitch = asin(up_z)``,
``roll = atan2(up_x, -up_y)``; radians in the API.

One call: ``uprightnet.estimate("photo.jpg")`` returns an :class:`Estimate` (pitch, roll, horizon,
uncertainty); :class:`Estimator` keeps the network loaded for many photos.

The names below are imported on first use (PEP 562), so ``import uprightnet`` and the command
line's argument parsing do not load torch: a Ctrl-C while torch loads is then the command's to
report in one line.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from uprightnet.examples import example_path
    from uprightnet.geometry import (
        angular_error,
        horizon_line,
        layout_from_frames,
        leveling_rotation,
        pitch_roll_errors,
        pitch_roll_from_up,
        solve_up,
        straighten_homography,
        surface_frames,
        up_from_pitch_roll,
        vertical_vanishing_point,
    )
    from uprightnet.inference import Estimate, Estimator, EstimatorConfig, estimate
    from uprightnet.registry import load_model

__version__ = "0.1.0"

_EXPORTS = {
    "example_path": "uprightnet.examples",
    **{
        name: "uprightnet.geometry"
        for name in (
            "angular_error",
            "horizon_line",
            "layout_from_frames",
            "leveling_rotation",
            "pitch_roll_errors",
            "pitch_roll_from_up",
            "solve_up",
            "straighten_homography",
            "surface_frames",
            "up_from_pitch_roll",
            "vertical_vanishing_point",
        )
    },
    **{name: "uprightnet.inference" for name in ("Estimate", "Estimator", "EstimatorConfig", "estimate")},
    "load_model": "uprightnet.registry",
}
"""Public name -> the module that defines it."""

__all__ = [
    "Estimate",
    "Estimator",
    "EstimatorConfig",
    "__version__",
    "angular_error",
    "estimate",
    "example_path",
    "horizon_line",
    "layout_from_frames",
    "leveling_rotation",
    "load_model",
    "pitch_roll_errors",
    "pitch_roll_from_up",
    "solve_up",
    "straighten_homography",
    "surface_frames",
    "up_from_pitch_roll",
    "vertical_vanishing_point",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'uprightnet' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
