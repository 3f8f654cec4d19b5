"""Straighten a photo: warp it to a level camera with ``H = K R K^-1`` and crop to valid pixels.

Convention:
    ``R`` is :func:`uprightnet.geometry.leveling_rotation` of the estimated up vector; by default
    both roll and pitch are removed (all vertical lines become vertical and parallel, as with a
    shift lens), with ``roll_only`` only the roll (the horizon becomes level). The output keeps the
    input's size and ``K`` before cropping; ``crop="max"`` then cuts the largest axis-aligned
    rectangle that holds only pixels from inside the photo, ``crop="none"`` keeps the whole canvas
    (black outside the photo), ``crop="auto"`` (the default) cuts that rectangle too, unless it
    would keep less than ``min_share`` of the photo's area or be more than ``max_aspect`` times as
    long as it is high or high as long (a photo already longer than that: more than the photo):
    removing a strong pitch leaves a thin strip, so the roll alone is then removed (``roll_only``
    set on the result, ``note`` saying why). A photo rolled by more than 45 degrees (taken
    sideways or upside down) is first turned by whole quarter-turns (losslessly,
    :func:`~uprightnet.geometry.quarter_turn`), so that the output is upright, with the turned size.

Worked example:
    A photo rolled by 5 degrees and a level pitch comes back rotated by -5 degrees about the
    principal point: the horizon is the row ``y = cy`` of the warped image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from uprightnet.data.images import LoadedImage
from uprightnet.geometry import pitch_roll_from_up, quarter_turn, straighten_homography

__all__ = ["MAX_ASPECT", "MIN_SHARE", "Straightened", "largest_rectangle", "straighten"]

MIN_SHARE = 0.4
"""``crop="auto"``: a crop keeping less than this share of the photo's area removes the roll only."""
MAX_ASPECT = 3.0
"""``crop="auto"``: a crop longer than this many times its other side removes the roll only."""


@dataclass
class Straightened:
    image: np.ndarray  # (h, w, 3) uint8, the straightened (and cropped) photo
    homography: np.ndarray  # (3, 3) input pixels -> uncropped output pixels (any quarter-turn included)
    box: tuple[int, int, int, int]  # (x0, y0, w, h) of the crop in the uncropped output
    roll_only: bool = False  # only the roll was removed (asked, or the crop="auto" fallback)
    note: str = ""  # why the pitch was kept where crop="auto" fell back; else ""


def largest_rectangle(mask: np.ndarray) -> tuple[int, int, int, int]:
    """The largest axis-aligned rectangle of ``True`` pixels: ``(x0, y0, w, h)`` (zeros if none).

    The classic histogram-and-stack scan, one row at a time: ``O(H W)``.
    """
    h, w = mask.shape
    heights = np.zeros(w, dtype=np.int64)
    best = (0, 0, 0, 0)
    best_area = 0
    for y in range(h):
        heights = np.where(mask[y], heights + 1, 0)
        stack: list[int] = []
        for x in range(w + 1):
            current = heights[x] if x < w else 0
            while stack and heights[stack[-1]] >= current:
                top = stack.pop()
                height = heights[top]
                left = stack[-1] + 1 if stack else 0
                area = height * (x - left)
                if area > best_area:
                    best_area, best = area, (left, y - height + 1, x - left, height)
            stack.append(x)
    return tuple(int(v) for v in best)  # type: ignore[return-value]


def straighten(
    image: np.ndarray,
    K: np.ndarray,
    up: np.ndarray,
    roll_only: bool = False,
    crop: Literal["auto", "max", "none"] = "auto",
    mask_side: int = 256,
    min_share: float = MIN_SHARE,
    max_aspect: float = MAX_ASPECT,
) -> Straightened:
    """Warp ``image`` to a level camera.

    Args:
        image: ``(H, W, 3)`` uint8.
        K: ``(3, 3)`` its intrinsics.
        up: ``(3,)`` its up vector (camera frame).
        roll_only: remove only the roll.
        crop: ``"auto"``, ``"max"`` or ``"none"`` (the module's docstring).
        mask_side: the valid-pixel mask is searched at about this size (then scaled back, rounded
            inwards), which keeps the crop search fast for large photos.
        min_share, max_aspect: the limits of ``crop="auto"``.
    """
    if crop not in ("auto", "max", "none"):
        raise ValueError(f"crop must be 'auto', 'max' or 'none', got {crop!r}")
    result = _straighten(image, K, up, roll_only, crop != "none", mask_side)
    if crop != "auto" or roll_only:
        return result
    _, _, bw, bh = result.box
    share = bw * bh / (image.shape[0] * image.shape[1])
    aspect = max(bw, bh) / min(bw, bh)
    h, w = image.shape[:2]
    if share >= min_share and aspect <= max(max_aspect, max(w, h) / min(w, h)):
        return result
    level = _straighten(image, K, up, True, True, mask_side)
    level.note = (
        f"removing the pitch would keep a {bw}x{bh} crop ({share:.0%} of the photo): removed the roll "
        "only (--crop max removes both)"
    )
    return level


def _straighten(
    image: np.ndarray, K: np.ndarray, up: np.ndarray, roll_only: bool, crop: bool, mask_side: int
) -> Straightened:
    """:func:`straighten` with ``crop="max"`` (``crop``) or ``"none"``, no fallback."""
    import cv2

    K_a = np.asarray(K, dtype=np.float64)
    up_a = np.asarray(up, dtype=np.float64)
    h, w = image.shape[:2]
    turn = round(-math.degrees(float(pitch_roll_from_up(up_a)[1])) / 90) % 4
    A = np.eye(3)
    if turn:  # the photo shows the scene turned by `turn` quarter-turns: turn it back first
        K_a, R, A = quarter_turn(K_a, w, h, -turn)
        up_a = R @ up_a
        image = np.rot90(image, -turn)
        h, w = image.shape[:2]
    H = straighten_homography(K_a, up_a, remove_pitch=not roll_only)
    warped = cv2.warpPerspective(
        np.ascontiguousarray(image), H, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
    )
    box = (0, 0, w, h)
    if crop:
        s = min(1.0, mask_side / max(w, h))
        mw, mh = max(1, round(w * s)), max(1, round(h * s))
        # valid where the small output pixel maps back inside the photo (its centre, shrunk by a pixel)
        ys, xs = np.mgrid[0:mh, 0:mw]
        pts = np.stack([(xs + 0.5) / s - 0.5, (ys + 0.5) / s - 0.5, np.ones_like(xs, dtype=np.float64)], -1)
        back = pts.reshape(-1, 3) @ np.linalg.inv(H).T
        with np.errstate(divide="ignore", invalid="ignore"):
            bx, by = back[:, 0] / back[:, 2], back[:, 1] / back[:, 2]
        margin = 1.0 / s
        valid = (
            (back[:, 2] > 0)
            & (bx >= margin)
            & (bx <= w - 1 - margin)
            & (by >= margin)
            & (by <= h - 1 - margin)
        )
        x0, y0, bw, bh = largest_rectangle(valid.reshape(mh, mw))
        if bw == 0 or bh == 0:
            raise ValueError("no part of the photo survives the straightening (is the tilt near 90 degrees?)")
        X0, Y0 = int(np.ceil(x0 / s)), int(np.ceil(y0 / s))
        X1, Y1 = int(np.floor((x0 + bw) / s)), int(np.floor((y0 + bh) / s))
        box = (X0, Y0, max(1, min(w, X1) - X0), max(1, min(h, Y1) - Y0))
        warped = warped[box[1] : box[1] + box[3], box[0] : box[0] + box[2]]
    return Straightened(np.ascontiguousarray(warped), H @ A, box, roll_only)


def save_options(loaded: LoadedImage, suffix: str) -> dict[str, Any]:
    """Pillow's ``save`` options that keep a photo's EXIF and ICC profile in its straightened copy
    (``suffix``: the output's, e.g. ``.jpg``, written at quality 95)."""
    options: dict[str, Any] = {}
    if loaded.exif:
        options["exif"] = loaded.exif
    if loaded.icc_profile:
        options["icc_profile"] = loaded.icc_profile
    if suffix.lower() in (".jpg", ".jpeg"):
        options["quality"] = 95
    return options
