import math

import numpy as np
import pytest
import torch

from uprightnet.geometry import quarter_turn, up_from_pitch_roll
from uprightnet.lines.focal import intrinsics
from uprightnet.straighten import largest_rectangle, straighten


def up_deg(pitch: float, roll: float) -> np.ndarray:
    p, r = (torch.tensor(math.radians(a), dtype=torch.float64) for a in (pitch, roll))
    return up_from_pitch_roll(p, r).numpy()


@pytest.mark.parametrize("turned", [0, 1, 2, 3])
@pytest.mark.parametrize("roll_only", [False, True])
def test_straightened_photo_is_upright_even_when_taken_sideways(turned, roll_only):
    """The vertical vanishing point K up goes to the image's 'up' direction (0, -1, 0) at infinity
    (or, roll only, onto the centre column above the image), and a sideways photo comes out upright."""
    K = intrinsics(500.0, 320, 240)
    up = up_deg(10.0, 6.0)
    image = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    photo = np.ascontiguousarray(np.rot90(image, turned))
    K_t, R, _ = (m.numpy() for m in quarter_turn(torch.from_numpy(K), 320, 240, turned))
    out = straighten(photo, K_t, R @ up, roll_only=roll_only, crop="none")
    assert out.image.shape == image.shape  # upright, with the upright size
    vp = out.homography @ (K_t @ (R @ up))  # H = K R_level K^-1 (A): no arbitrary sign
    if roll_only:  # level horizon, looking up: the vanishing point straight above the centre
        assert vp[2] > 0 and vp[1] / vp[2] < 0
        assert vp[0] / vp[2] == pytest.approx(K[0, 2], abs=1e-6)
    else:  # at infinity, towards the top of the image (not the bottom: not upside down)
        np.testing.assert_allclose(vp / np.linalg.norm(vp), [0.0, -1.0, 0.0], atol=1e-9)
    # the photo's own content turned back: the image's top stays at the top
    cropped = straighten(photo, K_t, R @ up, crop="max")
    assert 0 < cropped.image.shape[0] <= 240 and 0 < cropped.image.shape[1] <= 320


def test_largest_rectangle():
    mask = np.zeros((5, 6), bool)
    mask[1:4, 2:6] = True
    mask[0, 0] = True
    assert largest_rectangle(mask) == (2, 1, 4, 3)
    assert largest_rectangle(np.zeros((3, 3), bool)) == (0, 0, 0, 0)


def test_auto_crop_keeps_the_pitch_where_removing_it_leaves_a_thin_strip():
    """A camera pitched 40 degrees up: removing the pitch keeps a thin strip of the photo, so
    ``crop="auto"`` removes the roll alone and says why; ``"max"`` removes both as asked; a mild
    tilt is removed whole by either."""
    K = intrinsics(400.0, 640, 480)
    photo = np.random.default_rng(1).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    steep = up_deg(40.0, 4.0)
    both = straighten(photo, K, steep, crop="max")
    share = both.image.shape[0] * both.image.shape[1] / (480 * 640)
    assert share < 0.4 and not both.roll_only and both.note == ""
    auto = straighten(photo, K, steep)
    assert auto.roll_only and "roll only" in auto.note and f"{both.box[2]}x{both.box[3]}" in auto.note
    assert auto.image.shape[0] * auto.image.shape[1] >= 0.4 * 480 * 640
    np.testing.assert_array_equal(auto.image, straighten(photo, K, steep, roll_only=True).image)
    mild = straighten(photo, K, up_deg(5.0, 3.0))
    assert not mild.roll_only and mild.note == ""
    np.testing.assert_array_equal(mild.image, straighten(photo, K, up_deg(5.0, 3.0), crop="max").image)
