"""The one image loader of ``predict``, ``straighten`` and ``evaluate``: a file to 8-bit RGB, safely.

- EXIF orientation is applied first (a phone photo stored sideways comes out the way it was shot).
- 16-bit and other high-bit-depth images (``I;16``, ``I``, ``F`` modes) are scaled to 8 bits by
  their bit depth, not clipped (a 16-bit PNG does not turn white); palette, alpha (composited on
  white), grayscale and CMYK images become RGB; animated images give their first frame.
- Images over ``max_pixels`` (Pillow's decompression-bomb limit by default, 89.5 Mpx) are refused
  with a clear message instead of a warning or a crash; pass a larger ``max_pixels`` to allow them.
- Every failure is an :class:`ImageError` with a one-line message naming the file.

The EXIF focal length in 35 mm equivalent (``FocalLengthIn35mmFilm``) is returned when present,
for the focal-length logic of :mod:`uprightnet.inference`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

__all__ = [
    "DEFAULT_MAX_PIXELS",
    "ImageError",
    "LoadedImage",
    "load_image",
    "to_rgb8",
]


DEFAULT_MAX_PIXELS = 89_478_485
"""Pillow's default decompression-bomb limit (pixels)."""

EXIF_FOCAL_35MM = 0xA405
EXIF_IFD = 0x8769


class ImageError(ValueError):
    """An image that cannot be used; the message is one line and names the file."""


@dataclass
class LoadedImage:
    """An image ready for estimation."""

    rgb: np.ndarray  # (H, W, 3) uint8, EXIF orientation applied
    focal_35mm: float | None  # EXIF FocalLengthIn35mmFilm, millimetres
    orientation: int  # the EXIF orientation tag that was applied (1: none)
    path: str | None = None
    exif: bytes | None = None  # the EXIF block with the orientation reset to 1 (for writing a copy)
    icc_profile: bytes | None = None


def to_rgb8(im: Image.Image) -> np.ndarray:
    """Any Pillow image -> ``(H, W, 3)`` uint8 RGB (high bit depths scaled, alpha on white)."""
    if im.mode in ("I;16", "I;16B", "I;16L", "I;16N", "I", "F"):
        a = np.asarray(im, dtype=np.float64)
        if im.mode == "F":  # floats: [0, 1], or 8-bit or 16-bit values
            peak = float(np.nanmax(np.where(np.isfinite(a), a, 0), initial=0))
            top = 1.0 if peak <= 1.0 else 255.0 if peak <= 255.0 else 65535.0
        else:
            top = 65535.0 if np.nanmax(a, initial=0) > 255 or im.mode.startswith("I;16") else 255.0
        a = np.nan_to_num(a / top, nan=0.0, posinf=1.0, neginf=0.0)
        g = np.clip(np.rint(a * 255), 0, 255).astype(np.uint8)
        return np.repeat(g[..., None], 3, axis=2)
    if im.mode == "P":
        im = im.convert("RGBA")
    if im.mode in ("RGBA", "LA", "PA"):
        rgba = im.convert("RGBA")
        background = Image.new("RGBA", rgba.size, (255, 255, 255, 255))
        im = Image.alpha_composite(background, rgba)
    if im.mode == "RGB" and getattr(im, "bits", 8) > 8:  # pragma: no cover (rare: 48-bit TIFF)
        im = im.convert("RGB")
    return np.asarray(im.convert("RGB"))


def _focal_35mm(im: Image.Image) -> float | None:
    try:
        exif = im.getexif()
        value = exif.get_ifd(EXIF_IFD).get(EXIF_FOCAL_35MM) or exif.get(EXIF_FOCAL_35MM)
    except Exception:  # a malformed EXIF block is no reason to refuse the photo
        return None
    try:
        f = float(value) if value is not None else None
    except (TypeError, ValueError):
        return None
    return f if f is not None and 0 < f < 10_000 else None


def load_image(path: str | Path, max_pixels: int | None = DEFAULT_MAX_PIXELS) -> LoadedImage:
    """Read an image file (see the module docstring); raises :class:`ImageError`."""
    path = Path(path)
    name = str(path)
    if path.is_dir():
        raise ImageError(f"{name}: is a directory, not an image")
    if not path.exists():
        raise ImageError(f"{name}: no such file")
    if path.is_file() and path.stat().st_size == 0:
        raise ImageError(f"{name}: empty file (0 bytes), not an image")
    _heif_opener(path, name)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # Pillow's notes on odd metadata
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                w, h = im.size
                if max_pixels is not None and w * h > max_pixels:
                    raise ImageError(
                        f"{name}: {w}x{h} is over the limit of {max_pixels} pixels "
                        "(a decompression bomb?); raise the limit to read it"
                    )
                if w < 1 or h < 1:
                    raise ImageError(f"{name}: empty image ({w}x{h})")
                exif_data = im.getexif()
                orientation = int(exif_data.get(0x0112, 1) or 1)
                focal = _focal_35mm(im)
                icc = im.info.get("icc_profile")
                raw = im.info.get("exif")
                if orientation == 1 and isinstance(raw, bytes) and raw.startswith(b"Exif"):
                    exif_bytes: bytes | None = raw  # already upright: the block as it is
                else:
                    exif_bytes = _exif_upright(exif_data)
                im.seek(0)
                im.load()
                upright = ImageOps.exif_transpose(im) if orientation != 1 else im
                rgb = to_rgb8(upright)
    except ImageError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as error:
        raise ImageError(f"{name}: too large ({error})") from None
    except UnidentifiedImageError:
        raise ImageError(f"{name}: not an image file (or a format Pillow cannot read)") from None
    except (OSError, ValueError, SyntaxError, EOFError, MemoryError, TypeError) as error:
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ImageError(f"{name}: cannot read the image ({message})") from None
    orientation = orientation if orientation in range(1, 9) else 1
    return LoadedImage(rgb, focal, orientation, name, exif_bytes, icc if isinstance(icc, bytes) else None)


HEIF_BRANDS = (b"heic", b"heix", b"hevc", b"heim", b"heis", b"mif1", b"msf1")
"""The ``ftyp`` brands of HEIC / HEIF files (phones' photos)."""


def _heif_opener(path: Path, name: str) -> None:
    """Where ``path`` is a HEIC / HEIF file, make Pillow read it (the ``pillow-heif`` package, on
    first need: importing it costs 40 ms); without that package, say how to get it."""
    try:
        with path.open("rb") as f:
            head = f.read(12)
    except OSError:
        return  # Pillow's own error says what is wrong with the file
    if head[4:8] != b"ftyp" or head[8:12] not in HEIF_BRANDS:
        return
    try:
        import pillow_heif
    except ImportError:
        raise ImageError(
            f"{name}: a HEIC photo; reading it needs pillow-heif (pip install pillow-heif)"
        ) from None
    pillow_heif.register_heif_opener()


def _exif_upright(exif: Image.Exif) -> bytes | None:
    """The EXIF block to write with pixels that are already upright (orientation 1)."""
    if not len(exif):
        return None
    try:
        copy = Image.Exif()  # the image's own Exif object is cached: never edit it
        copy.load(exif.tobytes())
        if 0x0112 in copy:
            copy[0x0112] = 1
        return copy.tobytes()
    except Exception:  # an EXIF block Pillow cannot re-encode is dropped, not fatal
        return None
