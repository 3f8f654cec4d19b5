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

from typing import TYPE_CHECKING

from uprightnet.lazy import lazy_getattr

if TYPE_CHECKING:
    from uprightnet.examples import example_path as example_path
    from uprightnet.geometry import angular_error as angular_error
    from uprightnet.geometry import horizon_line as horizon_line
    from uprightnet.geometry import layout_from_frames as layout_from_frames
    from uprightnet.geometry import leveling_rotation as leveling_rotation
    from uprightnet.geometry import pitch_roll_errors as pitch_roll_errors
    from uprightnet.geometry import pitch_roll_from_up as pitch_roll_from_up
    from uprightnet.geometry import solve_up as solve_up
    from uprightnet.geometry import straighten_homography as straighten_homography
    from uprightnet.geometry import surface_frames as surface_frames
    from uprightnet.geometry import up_from_pitch_roll as up_from_pitch_roll
    from uprightnet.geometry import vertical_vanishing_point as vertical_vanishing_point
    from uprightnet.inference import Estimate as Estimate
    from uprightnet.inference import Estimator as Estimator
    from uprightnet.inference import EstimatorConfig as EstimatorConfig
    from uprightnet.inference import estimate as estimate
    from uprightnet.registry import load_model as load_model
    from uprightnet.video import estimate_video as estimate_video
    from uprightnet.video import level_video as level_video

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
    "estimate_video": "uprightnet.video",
    "level_video": "uprightnet.video",
}
"""Public name -> the module that defines it."""

__all__ = sorted([*_EXPORTS, "__version__"])


__getattr__ = lazy_getattr("uprightnet", _EXPORTS, globals())


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
