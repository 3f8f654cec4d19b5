"""Pure, batched geometry of camera orientation: no networks, no configuration (one stated
convention, :data:`DEFAULT_FOV_DEG`, the field of view assumed where nothing gives one).

Every function takes tensors of any leading batch shape and keeps their dtype and device; those
the estimator calls on its numpy path take numpy arrays too and answer in kind
(:mod:`uprightnet.geometry.arrays`). Names are imported from their modules on first use, so that
the numpy path never loads torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from uprightnet.lazy import lazy_getattr

if TYPE_CHECKING:
    from uprightnet.geometry.angles import angular_error as angular_error
    from uprightnet.geometry.angles import pitch_roll_errors as pitch_roll_errors
    from uprightnet.geometry.angles import pitch_roll_from_up as pitch_roll_from_up
    from uprightnet.geometry.angles import up_from_pitch_roll as up_from_pitch_roll
    from uprightnet.geometry.angles import wrap_angle as wrap_angle
    from uprightnet.geometry.camera import DEFAULT_FOV_DEG as DEFAULT_FOV_DEG
    from uprightnet.geometry.camera import FOV_LIMITS_DEG as FOV_LIMITS_DEG
    from uprightnet.geometry.camera import centred_intrinsics as centred_intrinsics
    from uprightnet.geometry.camera import centring_rotation as centring_rotation
    from uprightnet.geometry.camera import extent_for_fov as extent_for_fov
    from uprightnet.geometry.camera import focal_for_fov as focal_for_fov
    from uprightnet.geometry.camera import fov_for_focal as fov_for_focal
    from uprightnet.geometry.camera import horizon_line as horizon_line
    from uprightnet.geometry.camera import horizon_parameters as horizon_parameters
    from uprightnet.geometry.camera import leveling_rotation as leveling_rotation
    from uprightnet.geometry.camera import mirror as mirror
    from uprightnet.geometry.camera import pixel_rays as pixel_rays
    from uprightnet.geometry.camera import quarter_turn as quarter_turn
    from uprightnet.geometry.camera import straighten_homography as straighten_homography
    from uprightnet.geometry.camera import up_from_horizon as up_from_horizon
    from uprightnet.geometry.camera import vertical_vanishing_point as vertical_vanishing_point
    from uprightnet.geometry.frames import frame_columns as frame_columns
    from uprightnet.geometry.frames import frame_map_to_frames as frame_map_to_frames
    from uprightnet.geometry.frames import frames_to_frame_map as frames_to_frame_map
    from uprightnet.geometry.frames import layout_from_frames as layout_from_frames
    from uprightnet.geometry.frames import surface_frames as surface_frames
    from uprightnet.geometry.lines import segment_normals as segment_normals
    from uprightnet.geometry.lines import segment_residual_std as segment_residual_std
    from uprightnet.geometry.lines import segment_residuals as segment_residuals
    from uprightnet.geometry.rotation import rotation_angle as rotation_angle
    from uprightnet.geometry.rotation import rotation_between as rotation_between
    from uprightnet.geometry.solver import normal_equations as normal_equations
    from uprightnet.geometry.solver import orthogonality_equations as orthogonality_equations
    from uprightnet.geometry.solver import solve_unit_norm_lstsq as solve_unit_norm_lstsq
    from uprightnet.geometry.solver import solve_up as solve_up
    from uprightnet.geometry.uncertainty import pitch_focal_sensitivity as pitch_focal_sensitivity
    from uprightnet.geometry.uncertainty import pitch_roll_covariance as pitch_roll_covariance
    from uprightnet.geometry.uncertainty import pitch_roll_std as pitch_roll_std
    from uprightnet.geometry.uncertainty import up_covariance as up_covariance

_EXPORTS = {
    "angular_error": "uprightnet.geometry.angles",
    "pitch_roll_errors": "uprightnet.geometry.angles",
    "pitch_roll_from_up": "uprightnet.geometry.angles",
    "up_from_pitch_roll": "uprightnet.geometry.angles",
    "wrap_angle": "uprightnet.geometry.angles",
    "DEFAULT_FOV_DEG": "uprightnet.geometry.camera",
    "FOV_LIMITS_DEG": "uprightnet.geometry.camera",
    "centred_intrinsics": "uprightnet.geometry.camera",
    "centring_rotation": "uprightnet.geometry.camera",
    "extent_for_fov": "uprightnet.geometry.camera",
    "focal_for_fov": "uprightnet.geometry.camera",
    "fov_for_focal": "uprightnet.geometry.camera",
    "horizon_line": "uprightnet.geometry.camera",
    "horizon_parameters": "uprightnet.geometry.camera",
    "leveling_rotation": "uprightnet.geometry.camera",
    "mirror": "uprightnet.geometry.camera",
    "pixel_rays": "uprightnet.geometry.camera",
    "quarter_turn": "uprightnet.geometry.camera",
    "straighten_homography": "uprightnet.geometry.camera",
    "up_from_horizon": "uprightnet.geometry.camera",
    "vertical_vanishing_point": "uprightnet.geometry.camera",
    "frame_columns": "uprightnet.geometry.frames",
    "frame_map_to_frames": "uprightnet.geometry.frames",
    "frames_to_frame_map": "uprightnet.geometry.frames",
    "layout_from_frames": "uprightnet.geometry.frames",
    "surface_frames": "uprightnet.geometry.frames",
    "segment_normals": "uprightnet.geometry.lines",
    "segment_residual_std": "uprightnet.geometry.lines",
    "segment_residuals": "uprightnet.geometry.lines",
    "rotation_angle": "uprightnet.geometry.rotation",
    "rotation_between": "uprightnet.geometry.rotation",
    "normal_equations": "uprightnet.geometry.solver",
    "orthogonality_equations": "uprightnet.geometry.solver",
    "solve_unit_norm_lstsq": "uprightnet.geometry.solver",
    "solve_up": "uprightnet.geometry.solver",
    "pitch_focal_sensitivity": "uprightnet.geometry.uncertainty",
    "pitch_roll_covariance": "uprightnet.geometry.uncertainty",
    "pitch_roll_std": "uprightnet.geometry.uncertainty",
    "up_covariance": "uprightnet.geometry.uncertainty",
}
"""Public name -> the module that defines it."""

__all__ = sorted(_EXPORTS)

__getattr__ = lazy_getattr("uprightnet.geometry", _EXPORTS, globals())


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
