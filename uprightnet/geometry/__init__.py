"""Pure, batched geometry of camera orientation: no networks, no configuration (one stated
convention, :data:`DEFAULT_FOV_DEG`, the field of view assumed where nothing gives one).

Every function takes tensors of any leading batch shape and keeps their dtype and device.
"""

from uprightnet.geometry.angles import (
    angular_error,
    pitch_roll_errors,
    pitch_roll_from_up,
    up_from_pitch_roll,
    wrap_angle,
)
from uprightnet.geometry.camera import (
    DEFAULT_FOV_DEG,
    FOV_LIMITS_DEG,
    centred_intrinsics,
    centring_rotation,
    extent_for_fov,
    focal_for_fov,
    fov_for_focal,
    horizon_line,
    horizon_parameters,
    leveling_rotation,
    mirror,
    pixel_rays,
    quarter_turn,
    straighten_homography,
    up_from_horizon,
    vertical_vanishing_point,
)
from uprightnet.geometry.frames import (
    frame_columns,
    frame_map_to_frames,
    frames_to_frame_map,
    layout_from_frames,
    surface_frames,
)
from uprightnet.geometry.lines import segment_normals, segment_residual_std, segment_residuals
from uprightnet.geometry.solver import (
    normal_equations,
    orthogonality_equations,
    solve_unit_norm_lstsq,
    solve_up,
)
from uprightnet.geometry.uncertainty import pitch_roll_std, up_covariance

__all__ = [
    "DEFAULT_FOV_DEG",
    "FOV_LIMITS_DEG",
    "angular_error",
    "centred_intrinsics",
    "centring_rotation",
    "extent_for_fov",
    "focal_for_fov",
    "fov_for_focal",
    "frame_columns",
    "frame_map_to_frames",
    "frames_to_frame_map",
    "horizon_line",
    "horizon_parameters",
    "layout_from_frames",
    "leveling_rotation",
    "mirror",
    "normal_equations",
    "orthogonality_equations",
    "pitch_roll_errors",
    "pitch_roll_from_up",
    "pitch_roll_std",
    "pixel_rays",
    "quarter_turn",
    "segment_normals",
    "segment_residual_std",
    "segment_residuals",
    "solve_unit_norm_lstsq",
    "solve_up",
    "straighten_homography",
    "surface_frames",
    "up_covariance",
    "up_from_horizon",
    "up_from_pitch_roll",
    "vertical_vanishing_point",
    "wrap_angle",
]
