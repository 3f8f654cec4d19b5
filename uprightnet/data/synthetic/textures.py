"""A deterministic bank of material textures: procedural ones plus scikit-image's photographs.

Every texture is a square ``(S, S, 3)`` float32 image of *linear* reflectance in ``[0, 1]``. The bank
is built once per process from a fixed seed, so every worker and machine holds the same bank; the
per-sample variety comes from tints, scales and which texture a surface draws.

Kinds (``TextureBank.kinds`` maps a kind to its texture indices): ``wood`` (floor planks), ``tiles``,
``carpet``, ``wallpaper``, ``plaster``, ``brick``, ``fabric``, ``painted``, ``stone``, ``veneer``
(furniture wood), ``poster`` (photographs and prints for picture frames), ``metal``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from skimage import data as skdata
from skimage.transform import resize

TEXTURE_SIZE = 256
BANK_SEED = 20191027  # fixed: the bank is part of the dataset's definition


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """sRGB-encoded values in [0, 1] to linear ones (IEC 61966-2-1)."""
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] to sRGB-encoded ones."""
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def value_noise(rng: np.random.Generator, size: int, cells: int, octaves: int = 4) -> np.ndarray:
    """Tileable fractal value noise in [0, 1], ``(size, size)``; ``cells`` is the coarsest grid."""
    total = np.zeros((size, size))
    amplitude, norm = 1.0, 0.0
    for octave in range(octaves):
        n = cells * 2**octave
        grid = rng.random((n, n))
        grid = np.concatenate((grid, grid[:1]), 0)
        grid = np.concatenate((grid, grid[:, :1]), 1)  # wrap so that the noise tiles
        layer = resize(grid, (size + size // n, size + size // n), order=3, mode="edge")[:size, :size]
        total += amplitude * layer
        norm += amplitude
        amplitude *= 0.5
    total /= norm
    return (total - total.min()) / max(total.max() - total.min(), 1e-9)


def _rgb(color: tuple[float, float, float]) -> np.ndarray:
    return srgb_to_linear(np.asarray(color, dtype=np.float64))


def _wood(rng: np.random.Generator, s: int, base: np.ndarray, planks: int) -> np.ndarray:
    y, x = np.mgrid[0:s, 0:s] / s
    plank = np.floor(y * planks).astype(int)
    offsets = rng.random(planks)
    tone = 0.75 + 0.5 * rng.random(planks)
    grain_noise = value_noise(rng, s, 4, 5)
    grain = 0.5 + 0.5 * np.sin((y * planks * 9 + grain_noise * 6 + offsets[plank] * 20) * np.pi)
    img = base * tone[plank][..., None] * (0.78 + 0.22 * grain[..., None])
    img *= 0.9 + 0.1 * value_noise(rng, s, 8, 3)[..., None]
    # end joints of the planks, staggered, and the dark gaps between them
    joint = ((x + offsets[plank]) % 0.5) < 0.006
    gap = (y * planks) % 1 < 0.03
    img[joint | gap] *= 0.35
    return img


def _tiles(rng: np.random.Generator, s: int, base: np.ndarray, n: int, grout: np.ndarray) -> np.ndarray:
    y, x = np.mgrid[0:s, 0:s] / s
    ix, iy = np.floor(x * n).astype(int), np.floor(y * n).astype(int)
    var = 0.9 + 0.2 * rng.random((n, n))
    img = base * var[iy, ix][..., None] * (0.92 + 0.08 * value_noise(rng, s, 16, 2))[..., None]
    lines = ((x * n) % 1 < 0.04) | ((y * n) % 1 < 0.04)
    img[lines] = grout
    return img


def _wallpaper(rng: np.random.Generator, s: int, base: np.ndarray, accent: np.ndarray) -> np.ndarray:
    y, x = np.mgrid[0:s, 0:s] / s
    style = rng.integers(3)
    if style == 0:  # stripes
        k = rng.integers(4, 12)
        pattern = (np.sin(x * k * 2 * np.pi) > 0.3).astype(float)
    elif style == 1:  # damask-like motif
        k = rng.integers(2, 5)
        pattern = (np.sin(x * k * 2 * np.pi) * np.sin(y * k * 2 * np.pi * 1.5) > 0.35).astype(float)
        pattern = np.maximum(pattern, (np.cos((x + y) * k * 4 * np.pi) > 0.92).astype(float))
    else:  # dots
        k = rng.integers(6, 14)
        pattern = (((x * k) % 1 - 0.5) ** 2 + ((y * k) % 1 - 0.5) ** 2 < 0.04).astype(float)
    img = base * (1 - pattern[..., None]) + accent * pattern[..., None]
    return img * (0.95 + 0.05 * value_noise(rng, s, 8, 3))[..., None]


def _fabric(rng: np.random.Generator, s: int, base: np.ndarray) -> np.ndarray:
    y, x = np.mgrid[0:s, 0:s] / s
    k = rng.integers(60, 120)
    weave = 0.5 + 0.25 * np.sin(x * k * 2 * np.pi) + 0.25 * np.sin(y * k * 2 * np.pi)
    img = base * (0.8 + 0.2 * weave[..., None]) * (0.85 + 0.15 * value_noise(rng, s, 8, 4))[..., None]
    return img


def _brick_procedural(rng: np.random.Generator, s: int, base: np.ndarray) -> np.ndarray:
    y, x = np.mgrid[0:s, 0:s] / s
    rows = 8
    row = np.floor(y * rows).astype(int)
    xs = x * 4 + 0.5 * (row % 2)
    col = np.floor(xs).astype(int) % 4
    var = 0.75 + 0.45 * rng.random((rows, 4))
    img = base * var[row, col][..., None] * (0.8 + 0.2 * value_noise(rng, s, 16, 3))[..., None]
    mortar = ((y * rows) % 1 < 0.08) | ((xs % 1) < 0.03)
    img[mortar] = _rgb((0.72, 0.70, 0.66))
    return img


def _gray_photo(name: str, s: int) -> np.ndarray:
    img = getattr(skdata, name)().astype(np.float64) / 255.0
    return resize(img, (s, s), anti_aliasing=True)


def _color_photo(name: str, s: int) -> np.ndarray:
    img = getattr(skdata, name)()
    img = np.asarray(img[0] if isinstance(img, tuple) else img)  # stereo pairs: the left view
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, -1)
    img = img[..., :3].astype(np.float64) / 255.0
    return srgb_to_linear(resize(img, (s, s, 3), anti_aliasing=True))


POSTER_PHOTOS = (
    "astronaut",
    "chelsea",
    "coffee",
    "rocket",
    "hubble_deep_field",
    "stereo_motorcycle",
    "immunohistochemistry",
    "colorwheel",
)
GRAY_POSTERS = ("camera", "moon", "clock", "page", "text", "coins")


@dataclass(frozen=True)
class TextureBank:
    """All textures stacked into one atlas ``(T, S, S, 3)`` and their kinds."""

    atlas: np.ndarray
    kinds: dict[str, tuple[int, ...]]

    def pick(self, rng: np.random.Generator, kind: str) -> int:
        """A random texture index of ``kind``."""
        options = self.kinds[kind]
        return int(options[rng.integers(len(options))])


@lru_cache(maxsize=1)
def texture_bank(size: int = TEXTURE_SIZE) -> TextureBank:
    """The process-wide bank (built on first use, about a second)."""
    rng = np.random.default_rng(BANK_SEED)
    s = size
    textures: list[np.ndarray] = []
    kinds: dict[str, list[int]] = {}

    def add(kind: str, img: np.ndarray) -> None:
        kinds.setdefault(kind, []).append(len(textures))
        textures.append(np.clip(img, 0, 1).astype(np.float32))

    add("flat", np.ones((s, s, 3)))
    woods = [
        (0.55, 0.38, 0.22),
        (0.70, 0.52, 0.33),
        (0.42, 0.28, 0.17),
        (0.80, 0.66, 0.48),
        (0.50, 0.42, 0.36),
    ]
    for color in woods:
        add("wood", _wood(rng, s, _rgb(color), planks=int(rng.integers(4, 8))))
        add("veneer", _wood(rng, s, _rgb(color), planks=1))
    for color, grout, n in (
        ((0.85, 0.85, 0.82), (0.55, 0.55, 0.52), 4),
        ((0.60, 0.62, 0.64), (0.35, 0.35, 0.35), 2),
        ((0.78, 0.70, 0.60), (0.50, 0.45, 0.40), 3),
        ((0.35, 0.38, 0.42), (0.75, 0.75, 0.75), 6),
    ):
        add("tiles", _tiles(rng, s, _rgb(color), n, _rgb(grout)))
    grass = _gray_photo("grass", s)
    gravel = _gray_photo("gravel", s)
    for color in ((0.55, 0.50, 0.45), (0.35, 0.40, 0.50), (0.60, 0.35, 0.30), (0.45, 0.45, 0.42)):
        add("carpet", _rgb(color) * (0.7 + 0.3 * grass[..., None]))
    for base, accent in (
        ((0.85, 0.82, 0.74), (0.75, 0.70, 0.60)),
        ((0.70, 0.78, 0.80), (0.60, 0.66, 0.70)),
        ((0.88, 0.86, 0.84), (0.70, 0.55, 0.50)),
        ((0.75, 0.80, 0.70), (0.85, 0.85, 0.80)),
    ):
        add("wallpaper", _wallpaper(rng, s, _rgb(base), _rgb(accent)))
    for color in ((0.90, 0.89, 0.86), (0.92, 0.90, 0.84), (0.85, 0.86, 0.88), (0.88, 0.84, 0.78)):
        add("plaster", _rgb(color) * (0.9 + 0.1 * value_noise(rng, s, 4, 5))[..., None])
    brick = _gray_photo("brick", s)
    add("brick", _rgb((0.62, 0.36, 0.28)) * (0.55 + 0.6 * brick[..., None]))
    add("brick", _brick_procedural(rng, s, _rgb((0.60, 0.32, 0.24))))
    add("brick", _rgb((0.85, 0.84, 0.80)) * (0.6 + 0.5 * brick[..., None]))  # painted brick
    for color in (
        (0.30, 0.35, 0.50),
        (0.55, 0.20, 0.20),
        (0.40, 0.45, 0.35),
        (0.70, 0.65, 0.58),
        (0.25, 0.25, 0.27),
    ):
        add("fabric", _fabric(rng, s, _rgb(color)))
    for color in (
        (0.80, 0.80, 0.78),
        (0.30, 0.40, 0.55),
        (0.85, 0.75, 0.55),
        (0.20, 0.22, 0.24),
        (0.60, 0.25, 0.22),
    ):
        add("painted", _rgb(color) * (0.97 + 0.03 * value_noise(rng, s, 8, 2))[..., None])
    add("stone", _rgb((0.62, 0.60, 0.57)) * (0.6 + 0.5 * gravel[..., None]))
    add("stone", _rgb((0.75, 0.72, 0.68)) * (0.75 + 0.3 * value_noise(rng, s, 6, 5))[..., None])
    for color in ((0.75, 0.75, 0.76), (0.45, 0.45, 0.47)):
        add("metal", _rgb(color) * (0.9 + 0.1 * value_noise(rng, s, 32, 2))[..., None])
    for name in POSTER_PHOTOS:
        add("poster", _color_photo(name, s))
    for name in GRAY_POSTERS:
        add("poster", srgb_to_linear(np.repeat(_gray_photo(name, s)[..., None], 3, -1)))
    return TextureBank(np.stack(textures), {k: tuple(v) for k, v in kinds.items()})
