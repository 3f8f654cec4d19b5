"""Pictures of an estimate: the photo with its horizon and line segments, and the network's maps.

``overlay``: the horizon in yellow, the vertical segments that support the answer in green, the
other segments in grey, and the angles in the corner. ``maps_panel``: the surface normals (the
frames' first column, as RGB), the layout vector and the weights side by side, each under a
caption that says what it is and how its colours read (:data:`MAP_CAPTIONS`).
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from uprightnet.inference import Estimate

__all__ = ["MAP_CAPTIONS", "maps_panel", "overlay"]

MAP_CAPTIONS = (
    ("surface normal n (camera frame)", "R: x right, G: y down, B: z fwd; -1..1"),
    ("layout f = F^T up", "R: f_n, G: f_t, B: f_b; -1..1, grey 0"),
    ("weights", "R: w_n, G: w_t, B: w_b; 0..max"),
)
"""Each panel's title and colour key, as :func:`maps_panel` writes them."""


def overlay(image: np.ndarray, est: Estimate) -> Image.Image:
    """The photo ``(H, W, 3)`` uint8 with the estimate drawn on it."""
    im = Image.fromarray(image).convert("RGB")
    draw = ImageDraw.Draw(im)
    width = max(1, round(max(im.size) / 400))
    if est.segments is not None and est.vertical is not None:
        for (x1, y1, x2, y2), is_vertical in zip(est.segments, est.vertical, strict=True):
            color = (40, 220, 40) if is_vertical else (150, 150, 150)
            draw.line([(x1, y1), (x2, y2)], fill=color, width=width)
    points = est.horizon_points()
    if len(points) == 2:
        draw.line(points, fill=(255, 215, 0), width=2 * width)
    sp, sr = est.sigma_deg
    text = f"pitch {est.pitch_deg:+.2f} +- {sp:.2f}  roll {est.roll_deg:+.2f} +- {sr:.2f}  ({est.method})"
    if est.weak:
        text += "  WEAK: " + est.reason
    draw.rectangle([0, 0, 8 + 6 * len(text), 16], fill=(0, 0, 0))
    draw.text((4, 3), text, fill=(255, 255, 255))
    return im


def _to_rgb(x: np.ndarray) -> np.ndarray:
    """``(3, h, w)`` in [-1, 1] -> ``(h, w, 3)`` uint8."""
    return np.clip((x.transpose(1, 2, 0) + 1) * 127.5, 0, 255).astype(np.uint8)


def maps_panel(maps: dict[str, np.ndarray]) -> Image.Image:
    """Normals, layout and weights side by side (each at the network's resolution, at least 240
    pixels wide), each under its caption (:data:`MAP_CAPTIONS`): a white strip of two lines."""
    normals = _to_rgb(maps["frames"][:3])
    layout = _to_rgb(maps["layout"])
    w = maps["weights"]
    weights = np.clip(w / max(float(w.max()), 1e-6) * 255, 0, 255).astype(np.uint8).transpose(1, 2, 0)
    h, width = normals.shape[:2]
    scale = max(1, -(-240 // width))  # whole pixels: the captions must fit above each panel
    strip, gap = 28, 4
    sheet = Image.new("RGB", (3 * width * scale + 2 * gap, h * scale + strip), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for i, (panel, (title, key)) in enumerate(zip((normals, layout, weights), MAP_CAPTIONS, strict=True)):
        x = i * (width * scale + gap)
        image = Image.fromarray(panel).resize((width * scale, h * scale), Image.Resampling.NEAREST)
        sheet.paste(image, (x, strip))
        draw.text((x + 2, 2), title, fill=(0, 0, 0))
        draw.text((x + 2, 14), key, fill=(90, 90, 90))
    return sheet
