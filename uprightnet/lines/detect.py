"""Line segments from a photo: OpenCV's LSD (von Gioi et al. 2012) at full resolution, or shrunk
to a number of pixels first where the photo is larger.

Segments come back as ``(N, 4)`` float64 ``(x1, y1, x2, y2)`` in the input's pixels (the centre of
the top-left pixel at ``(0, 0)``), sorted from longest to shortest, with at most ``max_segments``.
The photo may be searched in side-by-side strips, one thread each (OpenCV releases the GIL), the
pieces of a segment that crosses a cut joined again.
"""

from __future__ import annotations

import itertools
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

__all__ = ["detect_segments", "segment_lengths", "working_scale"]


def segment_lengths(segments: np.ndarray) -> np.ndarray:
    """``(N, 4) -> (N,)`` pixel lengths."""
    return np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])


def _to_gray(image: np.ndarray) -> np.ndarray:
    """``(H, W)``, ``(H, W, 3)`` RGB or ``(H, W, 4)`` RGBA -> ``(H, W)`` uint8 luma (ITU-R BT.601
    weights, OpenCV's fixed-point conversion: a tenth of the time of a float product)."""
    import cv2

    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (3, 4)):
        raise ValueError(f"image must be (H, W) or (H, W, 3), got {image.shape}")
    if image.dtype != np.uint8:
        image = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    if image.ndim == 3:
        image = cv2.cvtColor(np.ascontiguousarray(image[..., :3]), cv2.COLOR_RGB2GRAY)
    return np.ascontiguousarray(image)


_POOLS: dict[int, ThreadPoolExecutor] = {}


def _pool(threads: int) -> ThreadPoolExecutor:
    """A pool of ``threads`` threads, made on first use and kept (a thread's first LSD is slower)."""
    if threads not in _POOLS:
        _POOLS[threads] = ThreadPoolExecutor(threads, thread_name_prefix="lsd")
    return _POOLS[threads]


def _lsd(gray: np.ndarray, scale: float, x0: int = 0) -> np.ndarray:
    """``(N, 4)`` float64 LSD segments of ``gray``, shifted right by ``x0`` pixels."""
    import cv2

    found = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD, scale).detect(gray)[0]
    if found is None or len(found) == 0:
        return np.zeros((0, 4))
    return found.reshape(-1, 4).astype(np.float64) + np.array([x0, 0, x0, 0], dtype=np.float64)


def _join_at_cut(left: np.ndarray, right: np.ndarray, cut: float, tol: float = 1.5) -> np.ndarray:
    """``(N, 4)`` and ``(M, 4)`` segments of the strips either side of the column ``cut`` ->
    ``(K, 4)``, where each left piece ending at the cut that runs on into a right piece (each
    piece's line passes within ``tol`` pixels of the other's end at the cut) is joined with it.
    The pieces are paired longest first, each used once."""
    ends: list[tuple[np.ndarray, np.ndarray]] = []
    for segs, side in ((left, 1.0), (right, -1.0)):
        xs = segs[:, [0, 2]]
        # the end nearer the cut, and the far one
        near = np.argmax(side * xs, axis=1)  # (also for no segments: empty)
        rows = np.arange(len(segs))
        p_near = np.stack([segs[rows, 2 * near], segs[rows, 2 * near + 1]], 1)
        p_far = np.stack([segs[rows, 2 - 2 * near], segs[rows, 3 - 2 * near]], 1)
        ends.append((p_near, p_far))
    (ln, lf), (rn, rf) = ends
    at_l = np.flatnonzero(np.abs(ln[:, 0] - (cut - 0.5)) <= tol + 1)
    at_r = np.flatnonzero(np.abs(rn[:, 0] - (cut - 0.5)) <= tol + 1)
    if len(at_l) == 0 or len(at_r) == 0:
        return np.concatenate([left, right])

    def off(a: np.ndarray, b: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``(A, B)`` distances of the points ``q`` ``(B, 2)`` from the lines through ``a`` and
        ``b`` ``(A, 2)``."""
        d = b - a
        d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        v = q[None, :, :] - a[:, None, :]
        return np.abs(v[..., 0] * d[:, None, 1] - v[..., 1] * d[:, None, 0])

    fit = np.maximum(
        off(lf[at_l], ln[at_l], rn[at_r]), off(rf[at_r], rn[at_r], ln[at_l]).T
    )  # (A, B), both ways
    fit[np.linalg.norm(ln[at_l][:, None] - rn[at_r][None], axis=2) > 4 * tol] = np.inf
    joined, used_l, used_r = [], set(), set()
    order = np.argsort(
        -(segment_lengths(left[at_l])[:, None] + segment_lengths(right[at_r])[None]), axis=None
    )
    for flat in order:
        i, j = divmod(int(flat), len(at_r))
        if fit[i, j] <= tol and i not in used_l and j not in used_r:
            used_l.add(i)
            used_r.add(j)
            joined.append([*lf[at_l[i]], *rf[at_r[j]]])
    keep_l = np.setdiff1d(np.arange(len(left)), at_l[list(used_l)])
    keep_r = np.setdiff1d(np.arange(len(right)), at_r[list(used_r)])
    return np.concatenate([left[keep_l], right[keep_r], np.reshape(joined, (-1, 4))])


def working_scale(width: int, height: int, max_pixels: int | None) -> float:
    """The factor (at most 1) by which :func:`detect_segments` shrinks a ``width x height`` image
    before LSD so that it has at most ``max_pixels`` pixels (``None``: no limit, 1)."""
    if max_pixels is None or width * height <= max_pixels:
        return 1.0
    return math.sqrt(max_pixels / (width * height))


def detect_segments(
    image: np.ndarray,
    min_length: float = 0.0,
    max_segments: int = 600,
    scale: float = 0.8,
    strips: int = 1,
    max_pixels: int | None = None,
) -> np.ndarray:
    """LSD line segments of an RGB or grayscale uint8 image.

    Args:
        image: ``(H, W, 3)`` or ``(H, W)`` uint8.
        min_length: drop segments shorter than this (pixels of ``image``).
        max_segments: keep at most this many, the longest.
        scale: LSD's internal Gaussian down-scaling (0.8 is LSD's default).
        strips: cut the image into this many side-by-side strips, each searched in its own
            thread (OpenCV releases the GIL); the pieces of a segment crossing a cut are joined
            again (:func:`_join_at_cut`).
        max_pixels: a larger image is first shrunk by :func:`working_scale` (area averaging) and
            its segments put back into ``image``'s pixels: LSD's time grows with the pixels (about
            1 s for a 12-megapixel photo here, 0.06 s at 1.2 megapixels), and a phone photo's
            detail does not need them all. ``None``: full resolution.

    Returns:
        ``(N, 4)`` float64 end points in ``image``'s pixels, longest first; ``(0, 4)`` where none
        is found or the image is too small for LSD.
    """
    gray = _to_gray(image)
    h, w = gray.shape
    if min(h, w) < 8:
        return np.zeros((0, 4))
    r = working_scale(w, h, max_pixels)
    if r < 1:
        import cv2

        small = (max(8, round(w * r)), max(8, round(h * r)))
        gray = cv2.resize(gray, small, interpolation=cv2.INTER_AREA)
        found = detect_segments(gray, 0.0, max_segments, scale, strips)
        sx, sy = small[0] / w, small[1] / h  # pixel centres: x = (x' + 0.5) / sx - 0.5
        found = (found + 0.5) / np.array([sx, sy, sx, sy]) - 0.5
        found = found[np.argsort(-segment_lengths(found), kind="stable")]
        return found[segment_lengths(found) >= max(min_length, 1e-6)]
    cuts = np.linspace(0, w, max(1, min(strips, w // 32)) + 1).round().astype(int)
    if len(cuts) == 2:
        segments = _lsd(gray, scale)
    else:
        parts = [(np.ascontiguousarray(gray[:, a:b]), scale, a) for a, b in itertools.pairwise(cuts)]
        pieces = list(_pool(len(parts)).map(lambda p: _lsd(*p), parts))
        segments = pieces[0]
        for cut, right in zip(cuts[1:-1], pieces[1:], strict=True):
            segments = _join_at_cut(segments, right, float(cut))
    lengths = segment_lengths(segments)
    keep = np.isfinite(segments).all(1) & (lengths >= max(min_length, 1e-6))
    segments, lengths = segments[keep], lengths[keep]
    order = np.argsort(-lengths, kind="stable")[:max_segments]
    return segments[order]
