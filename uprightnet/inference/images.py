"""Images in: any accepted image as ``(H, W, 3)`` uint8 RGB (:func:`as_rgb8`), the network's
view of it (:func:`prepare_image`, with its intrinsics :func:`input_intrinsics`), and focal lengths
given by the caller or by EXIF (:func:`check_focal`, :func:`focal_from_35mm`) and the intrinsics
they make (:func:`given_intrinsics`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Union

import numpy as np
from PIL import Image

from uprightnet.data.images import DEFAULT_MAX_PIXELS, LoadedImage, load_image, to_rgb8
from uprightnet.geometry import FOV_LIMITS_DEG, focal_for_fov
from uprightnet.lazy import is_tensor
from uprightnet.lines.focal import intrinsics

if TYPE_CHECKING:
    import torch

__all__ = [
    "ImageLike",
    "as_rgb8",
    "check_focal",
    "focal_from_35mm",
    "given_intrinsics",
    "input_intrinsics",
    "network_input_size",
    "prepare_image",
]

ImageLike = Union[str, Path, Image.Image, np.ndarray, "torch.Tensor", LoadedImage]
"""What :meth:`~uprightnet.inference.Estimator.estimate` accepts as an image."""


REDUCING_GAP = 3.0
"""A photo more than twice this many times larger than :func:`prepare_image`'s output is first
box-averaged by a whole factor (as Pillow's ``reducing_gap``, without copying every pixel of a
phone photo into Pillow): 12 megapixels to 256 x 192 in about 10 ms instead of 60. Smaller photos,
every photo the figures were measured on among them, are resampled in one step as before."""


def _input_geometry(
    h: int, w: int, area: int, multiple: int, aspect: float | None = None
) -> tuple[int, int, int, int, int, int]:
    """How :func:`prepare_image` maps a ``w x h`` photo: resized to ``nw x nh``, then the
    ``cw x ch`` window at ``(x0, y0)`` cut. Returns ``(nw, nh, x0, y0, cw, ch)``."""
    vw, vh = float(w), float(h)  # the part of the photo the window shows
    if aspect is not None:
        vw, vh = min(vw, h * aspect), min(vh, w / aspect)
    s = math.sqrt(area / (vw * vh))
    cw = max(multiple, round(vw * s / multiple) * multiple)
    ch = max(multiple, round(vh * s / multiple) * multiple)
    cover = max(cw / vw, ch / vh)
    nw, nh = max(cw, round(w * cover)), max(ch, round(h * cover))
    return nw, nh, (nw - cw) // 2, (nh - ch) // 2, cw, ch


def network_input_size(
    h: int, w: int, area: int = 256 * 192, multiple: int = 32, aspect: float | None = None
) -> tuple[int, int]:
    """``(W, H)`` of :func:`prepare_image`'s output for an ``h x w`` photo (no pixel touched)."""
    _, _, _, _, cw, ch = _input_geometry(h, w, area, multiple, aspect)
    return cw, ch


def prepare_image(
    image: np.ndarray, area: int = 256 * 192, multiple: int = 32, aspect: float | None = None
) -> np.ndarray:
    """Resize isotropically and centre-crop to about ``area`` pixels with sides multiples of ``multiple``.

    The output size is the multiple-of-32 size nearest to the image scaled to ``area``; the image is
    scaled to cover it and the overhang cropped. With ``aspect`` (width over height), the centred
    window of the photo cut is at most that wide or tall (a portrait photo gives the landscape
    middle of it). Neither step rotates the camera, so the up vector of the result is the
    original's (its intrinsics are :func:`input_intrinsics`).
    """
    h, w = image.shape[:2]
    nw, nh, x0, y0, cw, ch = _input_geometry(h, w, area, multiple, aspect)
    sx, sy = nw / w, nh / h  # the window of the photo scaled by (sx, sy): only it is resampled
    box = (x0 / sx, y0 / sy, (x0 + cw) / sx, (y0 + ch) / sy)
    k = int(min(1 / sx, 1 / sy) / REDUCING_GAP)
    if k >= 2:  # far larger than the output (a phone photo): box-averaged by k first
        import cv2

        wk, hk = round(w / k), round(h / k)
        image = cv2.resize(np.ascontiguousarray(image), (wk, hk), interpolation=cv2.INTER_AREA)
        fx, fy = wk / w, hk / h  # pixel edges scale as the photo: the box maps exactly
        box = (box[0] * fx, box[1] * fy, box[2] * fx, box[3] * fy)
    return np.asarray(Image.fromarray(image).resize((cw, ch), Image.Resampling.BILINEAR, box=box))


def input_intrinsics(
    K: np.ndarray,
    width: int,
    height: int,
    area: int = 256 * 192,
    multiple: int = 32,
    aspect: float | None = None,
) -> np.ndarray:
    """``(3, 3)`` intrinsics of :func:`prepare_image`'s output for a photo with intrinsics ``K``."""
    nw, nh, x0, y0, _, _ = _input_geometry(height, width, area, multiple, aspect)
    sx, sy = nw / width, nh / height  # pixel centres: x' = sx (x + 0.5) - 0.5 - x0
    T = np.array([[sx, 0, 0.5 * sx - 0.5 - x0], [0, sy, 0.5 * sy - 0.5 - y0], [0, 0, 1.0]])
    return T @ np.asarray(K, dtype=np.float64)


def focal_from_35mm(focal_35mm: float, width: int, height: int) -> float:
    """Pixels from a 35 mm-equivalent focal length (by the diagonal, as the CIPA standard defines it)."""
    return focal_35mm * math.hypot(width, height) / math.hypot(36.0, 24.0)


def check_focal(value: float, name: str) -> float:
    """``value`` as a float, or a ValueError naming ``name`` unless it is finite and above zero."""
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(f) and f > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return f


def as_rgb8(
    image: ImageLike, max_pixels: int | None = DEFAULT_MAX_PIXELS
) -> tuple[np.ndarray, LoadedImage | None]:
    """Any accepted image -> ``(H, W, 3)`` uint8 RGB (and the loaded file's metadata)."""
    rgb, loaded = _as_rgb8(image, max_pixels)
    if rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise ValueError(f"empty image ({rgb.shape[1]}x{rgb.shape[0]} pixels)")
    return rgb, loaded


def _as_rgb8(image: ImageLike, max_pixels: int | None) -> tuple[np.ndarray, LoadedImage | None]:
    if isinstance(image, str | Path):
        loaded = load_image(image, max_pixels)
        return loaded.rgb, loaded
    if isinstance(image, LoadedImage):
        return image.rgb, image
    if isinstance(image, Image.Image):
        return to_rgb8(image), None
    if is_tensor(image):
        assert not isinstance(image, str | Path | Image.Image | LoadedImage | np.ndarray)
        if image.ndim != 3 or image.shape[0] not in (1, 3):
            batch = " (a batch: Estimator.estimate_many or uprightnet.estimate)" if image.ndim == 4 else ""
            shape = tuple(image.shape)
            raise ValueError(f"an image tensor must be (3, H, W) or (1, H, W), got {shape}{batch}")
        image = image.detach().cpu().permute(1, 2, 0).numpy()
    if isinstance(image, np.ndarray):
        a = image
        if a.ndim == 2:
            a = a[..., None]
        if a.ndim != 3 or a.shape[2] not in (1, 3, 4):
            raise ValueError(f"an image array must be (H, W), (H, W, 3) or (H, W, 4), got {image.shape}")
        a = a[..., :3]
        if a.size == 0:  # refused by the caller, with its size
            return np.zeros((*a.shape[:2], 3), np.uint8), None
        if a.shape[2] == 1:
            a = np.repeat(a, 3, axis=2)
        if a.dtype == np.uint8:
            return np.ascontiguousarray(a), None
        if a.dtype == np.uint16:
            return (a.astype(np.float64) / 65535 * 255).round().astype(np.uint8), None
        if np.issubdtype(a.dtype, np.floating):
            if not np.isfinite(a).all():
                raise ValueError("the image holds NaN or infinite values")
            if a.min() < -1e-3 or a.max() > 1 + 1e-3:
                raise ValueError(
                    f"a float image must be in [0, 1], got values in [{a.min():.3g}, {a.max():.3g}] "
                    "(divide 0..255 values by 255)"
                )
            return np.clip(np.rint(a * 255), 0, 255).astype(np.uint8), None
        raise ValueError(f"unsupported image dtype {a.dtype} (use uint8, uint16 or floats in [0, 1])")
    raise TypeError(f"unsupported image type {type(image).__name__}")


def given_intrinsics(
    size: tuple[int, int],
    K: np.ndarray | torch.Tensor | Sequence[Sequence[float]] | None,
    focal_px: float | None,
    fov_deg: float | None,
    focal_35mm: float | None,
) -> tuple[np.ndarray | None, str]:
    """The ``(3, 3)`` intrinsics of a ``size = (w, h)`` photo from what the caller gave (at most
    one of ``K``, ``focal_px`` and ``fov_deg``, the horizontal field of view in degrees) or its
    EXIF 35 mm focal length, with where they came from (``given``, ``exif``); ``(None,
    "unknown")`` where neither says. Raises ``ValueError`` for bad values."""
    w, h = size
    given = sum(v is not None for v in (K, focal_px, fov_deg))
    if given > 1:
        raise ValueError("give at most one of K, focal_px and fov_deg")
    if K is not None:
        Km = np.asarray(K.detach().cpu() if is_tensor(K) else K, dtype=np.float64)  # type: ignore[union-attr]
        if Km.shape != (3, 3):
            raise ValueError(f"K must be a 3x3 matrix, got shape {Km.shape}")
        if not np.isfinite(Km).all():
            raise ValueError("K must be finite, got NaN or infinite entries")
        if not (Km[0, 0] > 0 and Km[1, 1] > 0) or abs(np.linalg.det(Km)) < 1e-12:
            raise ValueError("K must have positive focal lengths")
        return Km, "given"
    if focal_px is not None:
        return intrinsics(check_focal(focal_px, "focal_px"), w, h), "given"
    if fov_deg is not None:
        fov = check_focal(fov_deg, "fov_deg")
        lo, hi = FOV_LIMITS_DEG
        if not lo <= fov <= hi:
            raise ValueError(f"fov_deg must be {lo:g}-{hi:g} degrees, got {fov_deg!r}")
        return intrinsics(float(focal_for_fov(np.float64(math.radians(fov)), w)), w, h), "given"
    if focal_35mm is not None:
        return intrinsics(focal_from_35mm(focal_35mm, w, h), w, h), "exif"
    return None, "unknown"
