"""Video: a clip's tilt frame by frame, filtered over time, and the clip levelled (the ``video`` extra,
PyAV). :func:`estimate_video` yields per-frame estimates, :func:`level_video` writes the levelled
clip and its per-frame CSV; :mod:`uprightnet.video.smooth` is the filter over time,
:mod:`uprightnet.video.motion` tracks the camera's rotation between frames,
:mod:`uprightnet.video.io` the decoding and encoding, :mod:`uprightnet.video.synthetic` the test
clips rendered from panoramas with per-frame truth (``uprightnet pano-video``),
:mod:`uprightnet.video.config` the settings. The names below load their modules on first use."""

from __future__ import annotations

from uprightnet.lazy import lazy_getattr

_EXPORTS = {
    **{n: "uprightnet.video.io" for n in ("ClipInfo", "DecodeStats", "VideoError", "probe", "read_frames")},
    **{
        n: "uprightnet.video.level"
        for n in (
            "FrameEstimate",
            "LevelReport",
            "VideoTrack",
            "estimate_video",
            "level_video",
            "track_video",
        )
    },
    **{n: "uprightnet.video.config" for n in ("MotionConfig", "SmoothConfig", "VideoConfig")},
    **{n: "uprightnet.video.motion" for n in ("RotationTracker",)},
    **{n: "uprightnet.video.smooth" for n in ("Track", "smooth_linked", "smooth_track")},
}

__all__ = sorted(_EXPORTS)


__getattr__ = lazy_getattr("uprightnet.video", _EXPORTS, globals())
