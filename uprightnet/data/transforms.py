"""Image-space augmentations that keep the ground truth exact.

Convention: pixel centres at integer coordinates (the top-left pixel's centre is (0, 0)). Cropping
the box ``[x0, x0 + w) x [y0, y0 + h)`` and resizing it to ``W' x H'`` maps a pixel ``x`` to
``x' = (x - x0 + 0.5) W' / w - 0.5``, so ``K' = S (K - shift)`` with
``fx' = fx W'/w``, ``cx' = (cx - x0 + 0.5) W'/w - 0.5`` (and the same for y). The up vector is
unchanged: a crop does not rotate the camera. A mirror image (:func:`mirror_sample`) negates the
x of every camera-frame vector (the up vector, the normals) and maps ``x`` to ``W - 1 - x``.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image

from uprightnet.geometry import extent_for_fov


def crop_intrinsics(K: np.ndarray, box: tuple[int, int, int, int], size: tuple[int, int]) -> np.ndarray:
    """``K`` after cropping ``box = (x0, y0, w, h)`` and resizing to ``size = (W', H')``."""
    x0, y0, w, h = box
    sx, sy = size[0] / w, size[1] / h
    K2 = np.array(K, dtype=np.float64, copy=True)
    K2[0, 0] *= sx
    K2[0, 1] *= sx
    K2[0, 2] = (K[0, 2] - x0 + 0.5) * sx - 0.5
    K2[1, 1] *= sy
    K2[1, 2] = (K[1, 2] - y0 + 0.5) * sy - 0.5
    return K2


def fov_crop_box(
    K: np.ndarray,
    image_size: tuple[int, int],
    vfov_deg: float,
    aspect: float,
    rng: np.random.Generator,
    centered: bool = False,
) -> tuple[int, int, int, int]:
    """A random box ``(x0, y0, w, h)`` with vertical field of view ``vfov_deg`` (as near as fits).

    Args:
        K: intrinsics of the full image.
        image_size: ``(W, H)``.
        vfov_deg: wanted vertical field of view of the crop.
        aspect: wanted ``w / h`` of the crop.
        centered: centre the crop on the principal point instead of placing it at random.

    An off-centre crop moves the principal point away from the image centre; a network that does
    not see ``K`` reads that as a different pitch (a crop of the top of a level photo looks like a
    camera pitched up) while the label keeps the true one. That inconsistency pulls its answers
    towards level, so training crops are centred by default (``DataConfig.fov_crop_centered``).
    """
    width, height = image_size
    h = float(extent_for_fov(math.radians(vfov_deg), float(K[1, 1])))
    h = min(h, height, width / aspect)
    w = h * aspect
    h_i, w_i = max(1, round(h)), max(1, round(w))
    if centered:  # about the principal point (as near as fits): the crop's K stays centred
        x0 = int(np.clip(round(K[0, 2] + 0.5 - w_i / 2), 0, width - w_i))
        y0 = int(np.clip(round(K[1, 2] + 0.5 - h_i / 2), 0, height - h_i))
        return x0, y0, w_i, h_i
    x0 = int(rng.integers(0, width - w_i + 1))
    y0 = int(rng.integers(0, height - h_i + 1))
    return x0, y0, w_i, h_i


def crop_resize(
    arrays: dict[str, np.ndarray], box: tuple[int, int, int, int], size: tuple[int, int]
) -> dict[str, np.ndarray]:
    """Crop and resize a sample's maps: ``image`` (uint8) bilinearly, the rest by nearest neighbour.

    Nearest neighbour keeps normals exact (no blending across edges) and masks binary.
    """
    x0, y0, w, h = box
    out: dict[str, np.ndarray] = {}
    xs = np.clip(np.round(x0 + (np.arange(size[0]) + 0.5) * w / size[0] - 0.5).astype(int), 0, None)
    ys = np.clip(np.round(y0 + (np.arange(size[1]) + 0.5) * h / size[1] - 0.5).astype(int), 0, None)
    for key, value in arrays.items():
        if key == "image":
            pil = Image.fromarray(value)
            out[key] = np.asarray(pil.resize(size, Image.Resampling.BILINEAR, box=(x0, y0, x0 + w, y0 + h)))
        else:
            out[key] = value[np.minimum(ys, value.shape[0] - 1)][:, np.minimum(xs, value.shape[1] - 1)]
    return out


def random_fov_crop(
    arrays: dict[str, np.ndarray],
    K: np.ndarray,
    rng: np.random.Generator,
    vfov_deg: tuple[float, float] = (35.0, 45.0),
    size: tuple[int, int] | None = None,
    centered: bool = False,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The paper's field-of-view augmentation: a random crop with vertical FoV in ``vfov_deg``.

    Args:
        arrays: ``image`` ``(H, W, 3)`` uint8 and optionally ``normals``, ``mask``, ``depth``.
        K: ``(3, 3)`` intrinsics of the full image.
        size: output ``(W', H')``; defaults to the input size.

    Returns:
        The cropped arrays and their exact ``K``.
    """
    height, width = arrays["image"].shape[:2]
    size = size or (width, height)
    box = fov_crop_box(K, (width, height), float(rng.uniform(*vfov_deg)), size[0] / size[1], rng, centered)
    return crop_resize(arrays, box, size), crop_intrinsics(K, box, size)


def mirror_sample(
    arrays: dict[str, np.ndarray], K: np.ndarray, up: np.ndarray
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """A sample mirrored left to right: ``image``, ``mask``, ``depth`` flipped, ``normals``
    ``(H, W, 3)`` flipped with their x negated, ``K`` and ``up`` those of the mirror image
    (:func:`uprightnet.geometry.mirror`). The surface frames the training derives from the normals
    and ``up`` stay right-handed: exact truth for the mirror image (their layout's ``n . up`` and
    ``t . up`` are those of the mirror pixel)."""
    import torch

    from uprightnet.geometry import mirror

    width = arrays["image"].shape[1]
    K_m, M, _ = (m.numpy() for m in mirror(torch.from_numpy(np.asarray(K, dtype=np.float64)), width))
    out = {k: np.ascontiguousarray(v[:, ::-1]) for k, v in arrays.items()}
    if "normals" in out:  # (H, W, 3) rows: n -> M n is n @ M^T
        out["normals"] = out["normals"] @ M.T.astype(out["normals"].dtype)
    return out, K_m, M @ np.asarray(up, dtype=np.float64)
