"""LSD segments: found where edges were drawn, the same from every accepted image layout."""

import numpy as np
import pytest

from uprightnet.lines.detect import detect_segments, segment_lengths, working_scale


def _boxes() -> np.ndarray:
    """A 240x320 RGB image with a dark box (x 60-260, y 40-200) on a light ground."""
    image = np.full((240, 320, 3), 200, np.uint8)
    image[40:200, 60:260] = (40, 60, 90)
    return image


def test_segments_follow_the_drawn_edges() -> None:
    segments = detect_segments(_boxes())
    assert segments.shape[1] == 4 and len(segments) >= 4
    lengths = segment_lengths(segments)
    assert np.all(np.diff(lengths) <= 1e-9)  # longest first
    # the four longest run along the box's edges: each end point within 2 px of an edge line
    for x1, y1, x2, y2 in segments[:4]:
        vertical = abs(x2 - x1) < abs(y2 - y1)
        if vertical:
            assert min(abs(x1 - 59.5), abs(x1 - 259.5)) < 2 and abs(x2 - x1) < 2
        else:
            assert min(abs(y1 - 39.5), abs(y1 - 199.5)) < 2 and abs(y2 - y1) < 2
    assert lengths[0] > 150


@pytest.mark.parametrize("layout", ["gray", "rgba", "float"])
def test_every_image_layout_gives_the_same_segments(layout: str) -> None:
    rgb = _boxes()
    image = {
        "gray": rgb @ np.array([0.299, 0.587, 0.114]),
        "rgba": np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)]),
        "float": rgb.astype(np.float64),
    }[layout]
    np.testing.assert_allclose(detect_segments(image), detect_segments(rgb), atol=0.5)


def test_small_or_malformed_images() -> None:
    assert detect_segments(np.zeros((5, 400, 3), np.uint8)).shape == (0, 4)
    assert detect_segments(np.full((64, 64, 3), 128, np.uint8)).shape == (0, 4)  # no edges
    with pytest.raises(ValueError, match="must be"):
        detect_segments(np.zeros((10, 10, 2), np.uint8))


def test_strips_join_the_pieces_of_a_segment_across_a_cut() -> None:
    """Searched in two strips (one thread each), the box's long edges, which cross the cut at
    x = 160, come back whole; two edges that meet at the cut 6 px apart stay apart."""
    image = _boxes()
    whole, halves = detect_segments(image), detect_segments(image, strips=2)
    np.testing.assert_allclose(segment_lengths(halves)[:4], segment_lengths(whole)[:4], atol=1.5)
    stepped = np.full((240, 320, 3), 200, np.uint8)
    stepped[100:, :160] = 40
    stepped[106:, 160:] = 40  # the edge steps down 6 px at the cut
    pieces = detect_segments(stepped, strips=2)
    long = pieces[segment_lengths(pieces) > 100]
    assert len(long) >= 2 and np.all(segment_lengths(long) < 170)  # two pieces, not joined


def test_a_large_image_is_searched_shrunk_and_its_segments_come_back_in_its_pixels() -> None:
    """The box drawn four times larger and shrunk to the small one's pixels before LSD: the same
    edges, in the large image's pixels (x = 4 (x' + 0.5) - 0.5)."""
    small = _boxes()
    large = np.kron(small, np.ones((4, 4, 1), np.uint8))  # 960x1280, each pixel 4x4
    h, w = small.shape[:2]
    assert working_scale(4 * w, 4 * h, w * h) == pytest.approx(0.25)
    assert working_scale(w, h, w * h) == 1.0 and working_scale(w, h, None) == 1.0
    found = detect_segments(large, max_pixels=w * h)
    expected = (detect_segments(small) + 0.5) * 4 - 0.5
    assert len(found) == len(expected) and np.all(np.diff(segment_lengths(found)) <= 1e-9)
    np.testing.assert_allclose(found[:4], expected[:4], atol=1e-6)
    # and at full resolution the same edges, found on the large pixels themselves
    full = detect_segments(large)
    np.testing.assert_allclose(segment_lengths(full[:4]), segment_lengths(found[:4]), rtol=0.02)
