"""Photometric augmentation: colour, tone, blur, sensor noise and JPEG compression.

None of it moves a pixel, so the ground truth (up vector, normals, ``K``) stays exact. It widens
what the network sees of its few real scenes (100 training panoramas): real photos differ from
each other and from our renders in white balance, exposure, sharpness, noise and compression far
more than in geometry. The operations are torchvision's (Pillow's for the JPEG compression); the
parameters come from a numpy generator, so a sample's jitter depends only on the seed it is given
(as the crops do).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
import torch
from PIL import Image

__all__ = ["Photometric", "photometric_jitter"]


@dataclass(frozen=True)
class Photometric:
    """The ranges of :func:`photometric_jitter` (each operation applied with its own probability)."""

    brightness: float = 0.3
    """Gain drawn from ``[1 - b, 1 + b]``."""
    contrast: float = 0.3
    saturation: float = 0.4
    hue: float = 0.03
    """Hue shift drawn from ``[-h, h]`` (a fraction of the colour circle)."""
    gamma: tuple[float, float] = (0.8, 1.25)
    blur_sigma: tuple[float, float] = (0.3, 1.2)
    """Gaussian blur's standard deviation in pixels, applied with probability ``p_blur``."""
    noise_sigma: tuple[float, float] = (0.003, 0.02)
    """Gaussian noise's standard deviation on [0, 1] values, applied with probability ``p_noise``."""
    jpeg_quality: tuple[int, int] = (35, 95)
    """JPEG re-compression's quality, applied with probability ``p_jpeg``."""
    p_colour: float = 0.8
    p_blur: float = 0.25
    p_noise: float = 0.25
    p_jpeg: float = 0.3


def photometric_jitter(
    image: np.ndarray, rng: np.random.Generator, ranges: Photometric | None = None
) -> np.ndarray:
    """``(H, W, 3)`` uint8 RGB -> the same shape and dtype, jittered: brightness, contrast,
    saturation, hue and gamma (together, with probability ``p_colour``), then blur, noise and JPEG
    compression, each with its own probability. Deterministic for a given ``rng`` state."""
    import torchvision.transforms.v2.functional as F

    p = ranges or Photometric()
    x = torch.from_numpy(np.array(image, dtype=np.uint8)).permute(2, 0, 1)  # a writable copy
    u = rng.random(4)
    if u[0] < p.p_colour:
        b, c, s = (1 + rng.uniform(-r, r) for r in (p.brightness, p.contrast, p.saturation))
        x = F.adjust_brightness(x, float(b))
        x = F.adjust_contrast(x, float(c))
        x = F.adjust_saturation(x, float(s))
        x = F.adjust_hue(x, float(rng.uniform(-p.hue, p.hue)))
        x = F.adjust_gamma(x, float(np.exp(rng.uniform(*np.log(p.gamma)))))
    if u[1] < p.p_blur:
        sigma = float(rng.uniform(*p.blur_sigma))
        size = 2 * int(np.ceil(3 * sigma)) + 1
        x = F.gaussian_blur(x, [size, size], [sigma, sigma])
    if u[2] < p.p_noise:
        noise = torch.from_numpy(rng.standard_normal(x.shape).astype(np.float32))
        y = x.float() / 255 + float(rng.uniform(*p.noise_sigma)) * noise
        x = (y.clamp(0, 1) * 255).round().to(torch.uint8)
    out = x.permute(1, 2, 0).numpy()
    if u[3] < p.p_jpeg:  # Pillow's encoder (torchvision's image coding is deprecated)
        buffer = io.BytesIO()
        quality = int(rng.integers(p.jpeg_quality[0], p.jpeg_quality[1] + 1))
        Image.fromarray(np.ascontiguousarray(out)).save(buffer, format="JPEG", quality=quality)
        out = np.asarray(Image.open(buffer).convert("RGB"))
    return out
