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
