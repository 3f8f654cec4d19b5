"""Video: a clip's tilt frame by frame, filtered over time, and the clip levelled (the ``video``
extra, PyAV). :func:`estimate_video` yields per-frame estimates, :func:`level_video` writes the
levelled clip and its per-frame CSV; :mod:`uprightnet.video.smooth` is the filter over time,
:mod:`uprightnet.video.io` the decoding and encoding, :mod:`uprightnet.video.synthetic` the test
clips rendered from panoramas with per-frame truth (``uprightnet pano-video``)."""

from uprightnet.video.io import ClipInfo, DecodeStats, VideoError, probe, read_frames
from uprightnet.video.level import (
    FrameEstimate,
    LevelReport,
    VideoConfig,
    VideoTrack,
    estimate_video,
    level_video,
    track_video,
)
from uprightnet.video.smooth import SmoothConfig, Track, smooth_track

__all__ = [
    "ClipInfo",
    "DecodeStats",
    "FrameEstimate",
    "LevelReport",
    "SmoothConfig",
    "Track",
    "VideoConfig",
    "VideoError",
    "VideoTrack",
    "estimate_video",
    "level_video",
    "probe",
    "read_frames",
    "smooth_track",
    "track_video",
]
