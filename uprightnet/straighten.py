"""Straighten a photo: warp it to a level camera with ``H = K R K^-1`` and crop to valid pixels.

Convention:
    ``R`` is :func:`uprightnet.geometry.leveling_rotation` of the estimated up vector; by default
    both roll and pitch are removed (all vertical lines become vertical and parallel, as with a
    shift lens), with ``roll_only`` only the roll (the horizon becomes level). The output keeps the
    input's size and ``K`` before cropping; ``crop="max"`` then cuts the largest axis-aligned
    rectangle that holds only pixels from inside the photo, ``crop="none"`` keeps the whole canvas
    (black outside the photo). A photo rolled by more than 45 degrees (taken sideways or upside
    down) is first turned by whole quarter-turns (losslessly, :func:`~uprightnet.geometry.quarter_turn`),
    so that the output is upright, with the turned size.

Worked example:
    A photo rolled by 5 degrees and a level pitch comes back rotated by -5 degrees about the
    principal point: the horizon is the row ``y = cy`` of the warped image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch

from uprightnet.geometry import pitch_roll_from_up, quarter_turn, straighten_homography

__all__ = ["Straightened", "largest_rectangle", "straighten"]


@dataclass
class Straightened:
    image: np.ndarray  # (h, w, 3) uint8, the straightened (and cropped) photo
    homography: np.ndarray  # (3, 3) input pixels -> uncropped output pixels (any quarter-turn included)
    box: tuple[int, int, int, int]  # (x0, y0, w, h) of the crop in the uncropped output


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
    crop: Literal["max", "none"] = "max",
    mask_side: int = 256,
) -> Straightened:
    """Warp ``image`` to a level camera.

    Args:
        image: ``(H, W, 3)`` uint8.
        K: ``(3, 3)`` its intrinsics.
        up: ``(3,)`` its up vector (camera frame).
        roll_only: remove only the roll.
        crop: ``"max"`` or ``"none"``.
        mask_side: the valid-pixel mask is searched at about this size (then scaled back, rounded
            inwards), which keeps the crop search fast for large photos.
    """
    import cv2

    if crop not in ("max", "none"):
        raise ValueError(f"crop must be 'max' or 'none', got {crop!r}")
    K_t = torch.as_tensor(np.asarray(K, dtype=np.float64))
    up_t = torch.as_tensor(np.asarray(up, dtype=np.float64))
    h, w = image.shape[:2]
    turn = round(-math.degrees(float(pitch_roll_from_up(up_t)[1])) / 90) % 4
    A = np.eye(3)
    if turn:  # the photo shows the scene turned by `turn` quarter-turns: turn it back first
        K_t, R, A_t = quarter_turn(K_t, w, h, -turn)
        up_t, A = R @ up_t, A_t.numpy()
        image = np.rot90(image, -turn)
        h, w = image.shape[:2]
    H = straighten_homography(K_t, up_t, remove_pitch=not roll_only).numpy()
    warped = cv2.warpPerspective(
        np.ascontiguousarray(image), H, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
    )
    box = (0, 0, w, h)
    if crop == "max":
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
    return Straightened(np.ascontiguousarray(warped), H @ A, box)
