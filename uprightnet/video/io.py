"""Reading and writing clips with PyAV (FFmpeg's libraries), the ``video`` extra.

Frames come decoded to RGB ``(H, W, 3)`` uint8 in presentation order, each with its index and
its time in seconds from the stream's own timestamps (so a variable frame rate keeps its timing;
a frame without a timestamp gets the previous one's plus a nominal frame interval). A packet the
decoder refuses (a corrupt frame) is skipped and counted in :class:`DecodeStats`, and decoding
goes on. :func:`write_clip` encodes H.264 (libx264, ``yuv420p``) into a temporary file beside the
output, with the input's timestamps and its audio packets copied unchanged, and renames it onto
the output only once the clip is complete: on an error or Ctrl-C the temporary file is removed
and nothing is left under the output's name.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from uprightnet.io import atomic_write

__all__ = [
    "ClipInfo",
    "DecodeStats",
    "Frame",
    "VideoError",
    "check_output",
    "probe",
    "read_frames",
    "write_clip",
    "write_frames",
]


class VideoError(Exception):
    """A clip that cannot be read or written (a one-line message)."""


def _av() -> Any:
    try:
        import av
    except ImportError:  # pragma: no cover - the extra is missing
        raise VideoError('video needs PyAV: pip install "uprightnet[video]"') from None
    av.logging.set_level(av.logging.PANIC)  # FFmpeg's own messages: errors are counted instead
    return av


@dataclass(frozen=True)
class ClipInfo:
    """What a clip's container says of its video stream."""

    path: Path
    width: int
    height: int
    fps: float  # the stream's average frame rate
    frames: int | None  # as the container states it (may be missing or approximate)
    duration: float | None  # seconds
    has_audio: bool


@dataclass
class DecodeStats:
    """What decoding met: packets the decoder refused, frames without a timestamp."""

    errors: int = 0
    untimed: int = 0
    messages: list[str] = field(default_factory=list)

    def note(self) -> str:
        parts = []
        if self.errors:
            parts.append(f"{self.errors} corrupt packet{'s' * (self.errors > 1)} skipped")
        if self.untimed:
            parts.append(f"{self.untimed} frame{'s' * (self.untimed > 1)} without a timestamp")
        return "; ".join(parts)


@dataclass
class Frame:
    index: int  # in presentation order, from 0 (frames refused by the decoder are not counted)
    time: float  # seconds from the stream's start
    rgb: np.ndarray  # (H, W, 3) uint8


def _open(path: str | Path) -> Any:
    av = _av()
    path = Path(path)
    if not path.is_file():
        raise VideoError(f"{path}: no such file")
    try:
        container = av.open(str(path))
    except (av.FFmpegError, UnicodeDecodeError) as error:
        raise VideoError(f"{path}: not a video file ({type(error).__name__})") from None
    if not container.streams.video:
        container.close()
        raise VideoError(f"{path}: no video stream")
    return container


def _fps(stream: Any) -> float:
    """A video stream's average frame rate (30 where the container does not say)."""
    rate = stream.average_rate or stream.guessed_rate or stream.base_rate
    return float(rate) if rate else 30.0


def probe(path: str | Path) -> ClipInfo:
    """The clip's size, frame rate, length and whether it has sound; :class:`VideoError` otherwise."""
    container = _open(path)
    try:
        stream = container.streams.video[0]
        fps = _fps(stream)
        duration = None
        if stream.duration is not None and stream.time_base is not None:
            duration = float(stream.duration * stream.time_base)
        elif container.duration is not None:
            duration = container.duration / 1_000_000
        frames = stream.frames or (round(duration * fps) if duration else None)
        width, height = stream.codec_context.width, stream.codec_context.height
        if not width or not height:
            raise VideoError(f"{path}: the video stream has no frame size")
        return ClipInfo(Path(path), width, height, fps, frames, duration, bool(container.streams.audio))
    finally:
        container.close()


def _decoded(container: Any, streams: tuple[Any, ...], stats: DecodeStats) -> Iterator[Frame | Any]:
    """The container's video frames, decoded to RGB with their index and time, and the packets
    of its other ``streams`` as they are, in the order they come; a refused packet counted and
    skipped."""
    av = _av()
    video = container.streams.video[0]
    video.thread_type = "AUTO"
    fps = _fps(video)
    index, last = 0, None
    for packet in container.demux(video, *streams):
        if packet.stream is not video:
            yield packet
            continue
        try:
            decoded = packet.decode()
        except av.FFmpegError as error:
            stats.errors += 1
            if len(stats.messages) < 5:
                stats.messages.append(str(error))
            continue
        for frame in decoded:
            last = _frame_time(frame, last, fps, stats)
            yield Frame(index, last, frame.to_ndarray(format="rgb24"))
            index += 1


def read_frames(path: str | Path, stats: DecodeStats | None = None) -> Iterator[Frame]:
    """The clip's frames, decoded to RGB, in order (the module's docstring)."""
    container = _open(path)
    try:
        yield from _decoded(container, (), stats if stats is not None else DecodeStats())
    finally:
        container.close()


def _frame_time(frame: Any, last: float | None, fps: float, stats: DecodeStats) -> float:
    if frame.pts is not None and frame.time_base is not None:
        return float(frame.pts * frame.time_base)
    stats.untimed += 1
    return 0.0 if last is None else last + 1.0 / fps


def _encoder(target: Any, size: tuple[int, int], fps: float, time_base: Any, crf: int, preset: str) -> Any:
    """An H.264 stream (libx264, ``yuv420p``) of ``size = (w, h)`` in the output container ``target``."""
    encoder = target.add_stream("libx264", rate=Fraction(fps).limit_denominator(1001))
    encoder.width, encoder.height = size
    encoder.pix_fmt = "yuv420p"
    encoder.time_base = time_base or Fraction(1, round(fps * 1000))
    encoder.codec_context.time_base = encoder.time_base  # else the encoder rounds to 1 / rate
    # no B-frames: with them a variable frame rate can give two packets one decoding timestamp
    encoder.options = {"crf": str(crf), "preset": preset, "bf": "0"}
    return encoder


def _put(target: Any, encoder: Any, rgb: np.ndarray, pts: int) -> None:
    """Encode one ``(h, w, 3)`` uint8 frame at ``pts`` (in the encoder's time base) and mux it."""
    av = _av()
    frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
    frame.pts, frame.time_base = pts, encoder.time_base
    for packet in encoder.encode(frame):
        target.mux(packet)


def _flush(target: Any, encoder: Any) -> None:
    for packet in encoder.encode():
        target.mux(packet)


def _write_atomically(out: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` through :func:`~uprightnet.io.atomic_write`, FFmpeg's errors as :class:`VideoError`."""
    av = _av()
    try:
        atomic_write(out, write)
    except av.FFmpegError as error:
        raise VideoError(f"{out}: writing failed ({error})") from None


def check_output(out: Path) -> None:
    """:class:`VideoError` unless ``out`` names a container the writer makes (by its suffix)."""
    if out.suffix.lower() not in (".mp4", ".mov", ".mkv", ".m4v"):
        raise VideoError(f"{out}: the output must end in .mp4, .mov, .mkv or .m4v")


def write_frames(
    out: str | Path, frames: Iterable[np.ndarray], fps: float, crf: int = 18, preset: str = "veryfast"
) -> int:
    """Encode ``frames`` (``(h, w, 3)`` uint8, one size, even sides) at ``fps`` into ``out``
    (atomic, as :func:`write_clip`); returns the frames written."""
    av = _av()
    out = Path(out)
    check_output(out)
    written = 0

    def write(tmp: Path) -> None:
        nonlocal written
        with av.open(str(tmp), "w") as target:
            encoder = None
            for rgb in frames:
                if encoder is None:
                    h, w = rgb.shape[:2]
                    encoder = _encoder(target, (w, h), fps, Fraction(1, 90000), crf, preset)
                _put(target, encoder, rgb, round(written / fps / encoder.time_base))
                written += 1
            if encoder is not None:
                _flush(target, encoder)
        if not written:
            raise VideoError(f"{out}: no frames to write")

    _write_atomically(out, write)
    return written


def write_clip(
    src: str | Path,
    out: str | Path,
    transform: Callable[[Frame], np.ndarray],
    size: tuple[int, int],
    stats: DecodeStats | None = None,
    crf: int = 20,
    preset: str = "veryfast",
) -> int:
    """Decode ``src`` again, write ``transform(frame)`` (``(h, w, 3)`` uint8 of ``size = (w, h)``,
    even sides) of every frame to ``out`` with the input's timestamps and audio; returns the frames
    written. Atomic: the module's docstring."""
    av = _av()
    out = Path(out)
    check_output(out)
    stats = stats if stats is not None else DecodeStats()
    container = _open(src)
    written = 0

    def write(tmp: Path) -> None:
        nonlocal written
        with av.open(str(tmp), "w") as target:
            stream = container.streams.video[0]
            encoder = _encoder(target, size, _fps(stream), stream.time_base, crf, preset)
            sound = container.streams.audio[0] if container.streams.audio else None
            copied = target.add_stream_from_template(sound) if sound is not None else None
            last_pts = -1
            for item in _decoded(container, (sound,) if sound is not None else (), stats):
                if not isinstance(item, Frame):  # audio: copied as it is
                    if item.dts is not None and copied is not None:
                        item.stream = copied
                        target.mux(item)
                    continue
                last_pts = max(round(item.time / encoder.time_base), last_pts + 1)  # strictly increasing
                _put(target, encoder, transform(item), last_pts)
                written += 1
            _flush(target, encoder)
        if written == 0:
            raise VideoError(f"{src}: no frame could be decoded")

    try:
        _write_atomically(out, write)
    finally:
        container.close()
    return written
