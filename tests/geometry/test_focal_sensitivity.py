"""The pitch's sensitivity to the focal length, against a vertical vanishing point moved through K."""

import numpy as np
import pytest

from uprightnet.geometry import pitch_focal_sensitivity, pitch_roll_from_up, up_from_pitch_roll


def _up_through(vp: np.ndarray, f: float, c: np.ndarray) -> np.ndarray:
    """The up vector whose vertical vanishing point is the image point ``vp`` with focal ``f``,
    principal point ``c`` (the sign that points up, y down)."""
    d = np.array([(vp[0] - c[0]) / f, (vp[1] - c[1]) / f, 1.0])
    d /= np.linalg.norm(d)
    return d if d[1] < 0 else -d


@pytest.mark.parametrize("pitch_deg, roll_deg", [(20.0, 5.0), (-35.0, -12.0), (3.0, 0.0), (60.0, 20.0)])
def test_matches_the_vanishing_point_moved_through_k(pitch_deg: float, roll_deg: float) -> None:
    f, c = 500.0, np.array([320.0, 240.0])
    up = up_from_pitch_roll(np.radians(pitch_deg), np.radians(roll_deg))
    vp = c + f * up[:2] / up[2]  # where the verticals meet in the image
    eps = 1e-5
    p1 = pitch_roll_from_up(_up_through(vp, f * np.exp(eps), c))
    p0 = pitch_roll_from_up(_up_through(vp, f * np.exp(-eps), c))
    assert np.allclose(pitch_roll_from_up(_up_through(vp, f, c))[0], np.radians(pitch_deg))
    numeric = (p1[0] - p0[0]) / (2 * eps)
    assert np.isclose(pitch_focal_sensitivity(up), numeric, rtol=1e-5, atol=1e-9)
    assert np.isclose(p1[1], p0[1], atol=1e-9)  # the roll does not move


def test_level_and_batched() -> None:
    ups = np.stack([up_from_pitch_roll(np.radians(p), np.float64(0.0)) for p in (0.0, 45.0, -45.0)])
    assert np.allclose(pitch_focal_sensitivity(ups), [0.0, 0.5, -0.5])
