"""From rendered radiance to a photo: exposure, white balance, tone curve, camera effects."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image, ImageFilter

from uprightnet.data.synthetic.config import EffectsConfig
from uprightnet.data.synthetic.textures import linear_to_srgb


def develop(radiance: np.ndarray, rng: np.random.Generator, effects: EffectsConfig) -> np.ndarray:
    """``(H, W, 3)`` linear HDR radiance -> ``(H, W, 3)`` uint8 sRGB photo."""
    lum = radiance @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    key = float(np.percentile(lum, rng.uniform(50, 70) if effects.enabled else 60))
    stops = rng.uniform(-effects.exposure_stops, effects.exposure_stops) if effects.enabled else 0.0
    x = radiance * (0.22 * 2.0**stops / max(key, 1e-6))
    if effects.enabled:
        tilt = rng.normal(0, effects.white_balance)
        gains = np.exp(np.array([tilt, 0.0, -tilt]) + rng.normal(0, effects.white_balance / 3, 3))
        x = x * (gains / (gains @ np.array([0.2126, 0.7152, 0.0722])))
    x = x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14)  # filmic curve (ACES fit)
    img = linear_to_srgb(np.clip(x, 0, 1))
    if not effects.enabled:
        return _to_uint8(img)
    h, w = img.shape[:2]
    if rng.random() < effects.vignette_prob:
        yy, xx = np.mgrid[0:h, 0:w]
        r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
        img = img * (1 - rng.uniform(0, effects.vignette_max) * r2)[..., None]
    pil = Image.fromarray(_to_uint8(img))
    if rng.random() < effects.blur_prob:
        pil = pil.filter(ImageFilter.GaussianBlur(rng.uniform(0.2, effects.blur_max_px)))
    out = np.asarray(pil).astype(np.float32) / 255
    if rng.random() < effects.noise_prob:
        sigma = rng.uniform(0.003, effects.noise_max)
        out = out + rng.normal(0, 1, out.shape).astype(np.float32) * sigma * np.sqrt(np.clip(out, 0.02, 1))
    out8 = _to_uint8(out)
    if rng.random() < effects.jpeg_prob:
        buf = io.BytesIO()
        Image.fromarray(out8).save(buf, format="JPEG", quality=int(rng.integers(*effects.jpeg_quality)))
        out8 = np.array(Image.open(io.BytesIO(buf.getvalue())).convert("RGB"))
    return out8


def _to_uint8(img: np.ndarray) -> np.ndarray:
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
