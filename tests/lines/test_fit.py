import math

import numpy as np
import pytest
import torch

from tests.helpers import manhattan_segments
from uprightnet.geometry import up_from_pitch_roll
from uprightnet.lines.fit import LineConfig, fit_up
from uprightnet.lines.focal import FocalSearch, focal_from_fov, intrinsics, search_focal

K = intrinsics(500.0, 640, 480)
SIZE = (640, 480)


def up_deg(pitch, roll):
    return (
        up_from_pitch_roll(torch.tensor(math.radians(pitch)), torch.tensor(math.radians(roll)))
        .double()
        .numpy()
    )


def angle(a, b):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return math.degrees(math.acos(min(1.0, abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b)))))


@pytest.mark.parametrize("pitch, roll", [(0.0, 0.0), (20.0, -10.0), (-25.0, 15.0), (3.0, 1.0)])
def test_recovers_planted_up_with_noise_and_outliers(pitch, roll):
    up = up_deg(pitch, roll)
    segs, vertical = manhattan_segments(up, K, noise_px=0.5, n_outliers=30, seed=int(pitch + 100))
    prior = up_deg(pitch + 7.0, roll - 5.0)  # a coarse network answer
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert angle(fit.up, up) < 0.3
    assert not fit.weak and fit.lines_used
    assert int(fit.vertical.sum()) >= 0.8 * vertical.sum()
    assert np.isfinite(fit.sigma).all() and (fit.sigma > 0).all()
    assert len(fit.vanishing) == 2  # both horizontal Manhattan directions
    assert np.abs(fit.vanishing @ fit.up).max() < 0.02


def test_lines_without_a_network_prior():
    up = up_deg(15.0, 8.0)
    segs, _ = manhattan_segments(up, K, noise_px=0.3, n_outliers=20, seed=5)
    fit, _ = fit_up(segs, K, SIZE, None, 45.0)
    assert angle(fit.up, up) < 0.3
    assert fit.up[1] < 0  # the level camera's side of the sign


def test_outliers_are_rejected_not_averaged():
    up = up_deg(5.0, 5.0)
    segs, _ = manhattan_segments(up, K, n_horizontal=0, noise_px=0.2, seed=2)
    # a second, wrong "vertical" family 6 degrees off, with a third as many segments
    wrong = up_deg(5.0, 11.0)
    bad, _ = manhattan_segments(wrong, K, n_vertical=13, n_horizontal=0, seed=3)
    fit, _ = fit_up(
        np.concatenate([segs, bad]), K, SIZE, up_deg(0.0, 0.0), 10.0, LineConfig(horizontal=False)
    )
    assert angle(fit.up, up) < 0.3


@pytest.mark.parametrize(
    "segments",
    [
        np.zeros((0, 4)),
        np.array([[100.0, 100.0, 100.0, 300.0]]),  # one segment
        np.array([[100.0 + 5 * i, 100.0, 100.0 + 5 * i, 300.0] for i in range(20)]),  # all parallel
        np.full((5, 4), np.nan),
        np.array([[10.0, 10.0, 10.0, 10.0]] * 8),  # zero length
    ],
    ids=["none", "one", "parallel", "nan", "zero-length"],
)
def test_degenerate_inputs_keep_the_prior_finite(segments):
    prior = up_deg(4.0, -3.0)
    fit, _ = fit_up(segments, K, SIZE, prior, 10.0)
    assert np.isfinite(fit.up).all() and abs(float(np.linalg.norm(fit.up)) - 1) < 1e-9
    assert not np.isnan(fit.sigma).any()
    assert angle(fit.up, prior) < 5.0
    if len(segments) < 2 or not np.isfinite(segments).all():
        assert fit.weak and not fit.lines_used and fit.reason


def test_disagreeing_lines_are_flagged_and_the_prior_kept():
    up = up_deg(25.0, 0.0)
    segs, _ = manhattan_segments(up, K, n_horizontal=0, seed=4)
    prior = up_deg(-25.0, 25.0)  # far outside the gate and the hypotheses' reach
    fit, _ = fit_up(segs, K, SIZE, prior, 3.0)
    assert fit.weak
    # a few stray segments move it, within two of the prior's sigmas; the lines' answer is 50 deg away
    assert angle(fit.up, prior) < 6.0
    assert angle(fit.up, up) > 45.0


def test_the_fine_gate_keeps_a_slanted_family_out():
    # 12 true verticals, and 30 parallel slanted edges (a family 12 deg from up, like a sofa's)
    # that the wide gate alone lets in and that outvote them
    up, slant = up_deg(-10.0, 5.0), up_deg(-10.0, 17.0)
    true, _ = manhattan_segments(up, K, n_vertical=12, n_horizontal=40, noise_px=0.3, seed=21)
    other, _ = manhattan_segments(slant, K, n_vertical=30, n_horizontal=0, noise_px=0.3, seed=22)
    segs = np.concatenate([true, other])
    prior = up_deg(-8.0, 7.0)  # a good network answer
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert angle(fit.up, up) < 0.5 and not fit.weak
    wide, _ = fit_up(segs, K, SIZE, prior, 10.0, LineConfig(fine_gate_deg=None))
    assert angle(wide.up, slant) < 0.5  # what the wide gate alone does


def test_a_prior_far_off_still_finds_the_verticals_through_the_wide_gate():
    up = up_deg(5.0, 2.0)
    segs, _ = manhattan_segments(up, K, noise_px=0.3, seed=23)
    prior = up_deg(5.0, 14.0)  # 12 deg off in roll: beyond the fine gate, within the wide one
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert angle(fit.up, up) < 0.3 and not fit.weak
    fine_only, _ = fit_up(
        segs, K, SIZE, prior, 10.0, LineConfig(gate_deg=8.0, fine_gate_deg=None, far_from_prior_deg=None)
    )
    assert fine_only.weak  # the fine gate alone misses them


def test_a_prior_badly_off_gives_way_to_lines_that_explain_far_more():
    # the network fooled (a curtain's folds, a wide lens looking down): 40 deg off, beyond both gates
    up = up_deg(-25.0, 10.0)
    segs, vertical = manhattan_segments(up, K, noise_px=0.3, n_outliers=20, seed=41)
    prior = up_deg(10.0, 30.0)
    assert 35.0 < angle(prior, up) < 45.0
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert angle(fit.up, up) < 0.3 and fit.strong
    assert "from the network's up vector" in fit.reason
    assert int(fit.vertical.sum()) >= 0.8 * vertical.sum()
    near, _ = fit_up(segs, K, SIZE, prior, 10.0, LineConfig(far_from_prior_deg=None))
    assert angle(near.up, up) > 10.0  # what the gated fit alone says


def test_hypotheses_stay_near_the_prior_where_a_family_further_off_outvotes_the_verticals():
    # 40 true verticals, and 60 parallel edges of a family 20 deg off in pitch (a photo studio's
    # converging backdrop): more than the verticals, less than the far search's twice. RANSAC
    # hypotheses within 15 deg of the prior never start from that family; within 30 they do
    up, slant = up_deg(-5.0, 3.0), up_deg(15.0, 3.0)
    true, _ = manhattan_segments(up, K, n_vertical=40, n_horizontal=30, noise_px=0.3, seed=10)
    other, _ = manhattan_segments(slant, K, n_vertical=60, n_horizontal=0, noise_px=0.3, seed=20)
    segs, prior = np.concatenate([true, other]), up_deg(-3.0, 2.0)
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert LineConfig().max_from_prior_deg == 15.0
    assert angle(fit.up, up) < 1.0 and fit.strong
    wider, _ = fit_up(segs, K, SIZE, prior, 10.0, LineConfig(max_from_prior_deg=30.0))
    assert angle(wider.up, slant) < 1.0  # what the wider range does


def test_the_far_search_keeps_verticals_that_explain_as_much_as_a_slanted_family():
    # 20 true verticals, and 15 parallel edges of a family 35 deg off (a staircase's rails)
    up, slant = up_deg(5.0, -5.0), up_deg(5.0, 30.0)
    true, _ = manhattan_segments(up, K, n_vertical=20, n_horizontal=30, noise_px=0.3, seed=43)
    other, _ = manhattan_segments(slant, K, n_vertical=15, n_horizontal=0, noise_px=0.3, seed=44)
    fit, _ = fit_up(np.concatenate([true, other]), K, SIZE, up_deg(3.0, -2.0), 10.0)
    assert angle(fit.up, up) < 0.3 and fit.strong and fit.reason == ""


def test_the_far_search_keeps_a_frame_of_vanishing_points_over_a_slanted_family():
    # looking down at a tiled pavement (two horizontal families, two short verticals) beside 15
    # parallel edges of a family 25 deg from the prior: the first fit's vanishing points pin the
    # up vector; the slanted family explains more as verticals, not more as a whole frame
    up, slant = up_deg(-35.0, 5.0), up_deg(-35.0, 40.0)
    ground, _ = manhattan_segments(up, K, n_vertical=2, n_horizontal=60, noise_px=0.3, seed=62)
    other, _ = manhattan_segments(slant, K, n_vertical=15, n_horizontal=0, noise_px=0.3, seed=72)
    segs, prior = np.concatenate([ground, other]), up_deg(-31.0, 10.0)
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert angle(fit.up, up) < 1.0 and len(fit.vanishing) == 2
    assert "from the network's up vector" not in fit.reason
    counting_verticals, _ = fit_up(segs, K, SIZE, prior, 10.0, LineConfig(far_frame_ratio=None))
    assert angle(counting_verticals.up, up) > 20.0  # what comparing verticals alone says


def test_a_sloping_family_is_not_taken_for_a_horizontal_vanishing_point():
    # a camera near level (its verticals nearly parallel pin the pitch poorly) under a ceiling
    # that slopes 6 deg as it recedes (an attic's planks): its vanishing point is off the horizon
    up = up_deg(-2.0, 3.0)
    a = np.cross(up, [0.0, 0.0, 1.0])
    away = np.cross(up, a / np.linalg.norm(a))
    t = math.radians(6.0)
    slope = math.cos(t) * away + math.sin(t) * up
    true, _ = manhattan_segments(up, K, n_vertical=8, n_horizontal=0, noise_px=0.5, seed=51)
    ceiling, _ = manhattan_segments(slope, K, n_vertical=40, n_horizontal=0, noise_px=0.3, seed=52)
    segs, prior = np.concatenate([true, ceiling]), up_deg(0.0, 5.0)
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert angle(fit.up, up) < 1.0 and len(fit.vanishing) == 0
    trusting, _ = fit_up(segs, K, SIZE, prior, 10.0, LineConfig(vanishing_check_sigmas=None))
    assert len(trusting.vanishing) == 1 and angle(trusting.up, up) > 3.0  # pulled by it


def test_an_imprecise_fine_fit_gives_way_to_a_precise_wide_one():
    # the prior is 11 deg off in roll: the fine gate misses the 30 true verticals and keeps 7 short,
    # clustered edges of a family 13 deg off, a strong fit but a poorly determined one
    up, slant = up_deg(3.0, 0.0), up_deg(3.0, 13.0)
    true, _ = manhattan_segments(up, K, n_vertical=30, n_horizontal=40, noise_px=0.3, seed=31)
    vp, rng, spurious = K @ slant, np.random.default_rng(5), []
    for _ in range(7):
        p = np.array([rng.uniform(290, 350), rng.uniform(200, 280)])
        d = vp[:2] - p * vp[2]
        d /= np.linalg.norm(d)
        spurious.append(np.r_[p - 20 * d, p + 20 * d])
    segs = np.concatenate([true, np.array(spurious)])
    prior = up_deg(3.0, 11.0)
    fit, _ = fit_up(segs, K, SIZE, prior, 10.0)
    assert angle(fit.up, up) < 0.3 and not fit.weak
    stay, _ = fit_up(
        segs, K, SIZE, prior, 10.0, LineConfig(wide_precision_ratio=100.0, far_from_prior_deg=None)
    )
    assert angle(stay.up, up) > 10.0  # what the fine fit alone says


def test_fit_is_deterministic():
    segs, _ = manhattan_segments(up_deg(10.0, 3.0), K, noise_px=1.0, n_outliers=40, seed=9)
    a, _ = fit_up(segs, K, SIZE, up_deg(12.0, 0.0))
    b, _ = fit_up(segs, K, SIZE, up_deg(12.0, 0.0))
    assert np.array_equal(a.up, b.up)


@pytest.mark.parametrize("focal", [350.0, 500.0, 800.0])
def test_focal_from_a_manhattan_scene(focal):
    Kf = intrinsics(focal, 640, 480)
    up = up_deg(12.0, 4.0)
    segs, _ = manhattan_segments(up, Kf, n_vertical=40, n_horizontal=80, noise_px=0.3, seed=11, yaw=0.6)
    f = _focal(segs, SIZE, up_deg(10.0, 2.0), 10.0)
    assert f is not None and abs(f / focal - 1) < 0.06


def test_focal_prior_is_weak_and_pulls_towards_the_typical_focal():
    Kf = intrinsics(500.0, 640, 480)
    segs, _ = manhattan_segments(
        up_deg(12.0, 4.0), Kf, n_vertical=40, n_horizontal=80, noise_px=0.3, seed=11, yaw=0.6
    )
    short = _focal(segs, SIZE, up_deg(10.0, 2.0), 10.0, typical_focal_px=250.0)
    long = _focal(segs, SIZE, up_deg(10.0, 2.0), 10.0, typical_focal_px=1000.0)
    assert short is not None and long is not None
    assert abs(short / 500 - 1) < 0.06 and abs(long / 500 - 1) < 0.06  # the lines decide
    assert short < long  # but the prior leans where it is told
    off = _focal(
        segs, SIZE, up_deg(10.0, 2.0), 10.0, search=FocalSearch(prior_weight=0.0), typical_focal_px=250.0
    )
    assert off == _focal(segs, SIZE, up_deg(10.0, 2.0), 10.0)
    with pytest.raises(ValueError, match="typical_focal_px"):
        _focal(segs, SIZE, None, typical_focal_px=-1.0)
    with pytest.raises(ValueError, match="prior_weight"):
        FocalSearch(prior_weight=float("nan"))
    with pytest.raises(ValueError, match="min_fov_deg"):
        FocalSearch(min_fov_deg=90.0, max_fov_deg=60.0)


def test_a_coarse_focal_search_fits_fewer_candidates_and_finds_the_focal(monkeypatch):
    import uprightnet.lines.focal as focal_module

    Kf = intrinsics(500.0, 640, 480)
    segs, _ = manhattan_segments(
        up_deg(12.0, 4.0), Kf, n_vertical=40, n_horizontal=80, noise_px=0.3, seed=11, yaw=0.6
    )
    calls = []
    real = focal_module.fit_up_each

    def counted(segments, Ks, *args, **kwargs):
        calls.extend([1] * len(Ks))  # one candidate a K
        return real(segments, Ks, *args, **kwargs)

    monkeypatch.setattr(focal_module, "fit_up_each", counted)
    full = _focal(segs, SIZE, up_deg(10.0, 2.0), 10.0)
    n_full = len(calls)
    calls.clear()
    coarse = _focal(segs, SIZE, up_deg(10.0, 2.0), 10.0, search=FocalSearch(coarse=1))
    assert n_full == 16 and 8 < len(calls) <= 12
    assert full is not None and coarse is not None and abs(coarse / 500 - 1) < 0.06
    with pytest.raises(ValueError, match="coarse"):
        FocalSearch(coarse=-1)


def test_focal_search_spans_the_long_side_of_a_portrait_photo():
    # 1050 px on a 480 x 640 portrait photo: 34 deg across its long side (in the range), 26 deg
    # across its width (below a range taken along the width)
    size = (480, 640)
    Kf = intrinsics(1050.0, *size)
    segs, _ = manhattan_segments(
        up_deg(20.0, 3.0), Kf, size=size, n_vertical=40, n_horizontal=80, noise_px=0.2, seed=4, yaw=0.6
    )
    f = _focal(segs, size, up_deg(18.0, 2.0), 10.0)
    assert f is not None and abs(f / 1050 - 1) < 0.06
    assert (
        focal_from_fov(60.0, 480, 640)
        == focal_from_fov(60.0, 640, 480)
        == pytest.approx(320 / math.tan(math.pi / 6))
    )


def test_focal_candidates_far_from_the_prior_explain_nothing():
    Kf = intrinsics(500.0, 640, 480)
    up = up_deg(12.0, 4.0)
    segs, _ = manhattan_segments(up, Kf, n_vertical=40, n_horizontal=80, noise_px=0.3, seed=11, yaw=0.6)
    # a prior of sigma 5 deg reaches 10 deg (2 sigmas): the frame 8 deg away counts, 12 deg away not
    f = _focal(segs, SIZE, up_deg(12.0, 12.0), 5.0)
    assert f is not None and abs(f / 500 - 1) < 0.02
    assert _focal(segs, SIZE, up_deg(12.0, 16.0), 5.0) is None
    wide = _focal(segs, SIZE, up_deg(12.0, 16.0), 5.0, search=FocalSearch(max_from_prior_sigmas=10.0))
    assert wide is not None and abs(wide / 500 - 1) < 0.02


def test_focal_unidentifiable_without_horizontal_lines():
    segs, _ = manhattan_segments(up_deg(2.0, 1.0), K, n_horizontal=0, seed=1)
    assert _focal(segs, SIZE, None) is None
    assert _focal(np.zeros((0, 4)), SIZE, None) is None


@pytest.mark.parametrize("focal", [0.0, -300.0, float("nan"), float("inf")])
def test_invalid_focal_keeps_the_prior_flagged(focal):
    segs, _ = manhattan_segments(up_deg(5.0, 5.0), K, seed=3)
    bad = K.copy()
    bad[0, 0] = bad[1, 1] = focal
    fit, _ = fit_up(segs, bad, SIZE, up_deg(4.0, 4.0))
    assert fit.weak and "intrinsics" in fit.reason
    assert np.isfinite(fit.up).all() and not np.isnan(fit.sigma).any()


def _focal(*args, **kwargs):
    """The focal length :func:`search_focal` finds, or ``None``."""
    found = search_focal(*args, **kwargs)
    return None if found is None else found.focal


def test_a_batch_of_robust_fits_is_each_fit_alone():
    """The horizontal vanishing directions are fitted in one batch, each on its own segments:
    the same directions as one fit at a time on those segments alone."""
    from uprightnet.geometry.lines import segment_normals
    from uprightnet.lines.fit import _irls

    up = up_deg(10.0, -5.0)
    segs, _ = manhattan_segments(up, K, noise_px=0.5, n_outliers=20, seed=4)
    seg = np.asarray(segs, dtype=np.float64)
    normals = segment_normals(seg, K)
    starts = np.array([[0.9, 0.1, 0.4], [0.3, 0.2, -0.9]])
    starts /= np.linalg.norm(starts, axis=-1, keepdims=True)
    masks = np.random.default_rng(0).random((2, len(seg))) < 0.6
    config = LineConfig()
    batch = _irls(normals, seg, K, starts, starts, 0.0, config, mask=masks.astype(float))
    assert batch.u.shape == (2, 3) and batch.z.shape == (2, len(seg))
    for k in range(2):
        alone = _irls(normals[masks[k]], seg[masks[k]], K, starts[k], starts[k], 0.0, config)
        assert angle(batch.u[k], alone.u) < 1e-4
        np.testing.assert_allclose(batch.z[k][masks[k]], alone.z, atol=1e-4)
    assert angle(batch.u[0], batch.u[1]) > 1.0  # two different answers


@pytest.mark.parametrize("prior_deg", [(10.0, 2.0), (25.0, -8.0), None])
def test_fits_in_one_batch_are_each_fit_alone(prior_deg):
    """fit_up_each on a batch of intrinsics (the focal search's candidates) gives each fit_up's
    answer, its flags and its vanishing points, the cost of each the same: the batch stops each
    robust fit where it alone would stop, and draws each candidate's RANSAC pairs as alone."""
    from uprightnet.lines.fit import fit_up_each, manhattan_cost, manhattan_costs

    Kf = intrinsics(500.0, 640, 480)
    segs, _ = manhattan_segments(
        up_deg(12.0, 4.0), Kf, n_vertical=40, n_horizontal=80, noise_px=0.3, n_outliers=30, seed=11, yaw=0.6
    )
    prior = None if prior_deg is None else up_deg(*prior_deg)
    focals = [250.0, 400.0, 500.0, 620.0, 900.0, 1500.0]
    Ks = np.stack([intrinsics(f, 640, 480) for f in focals])
    Ks[3, 0, 0] = -1.0  # one invalid K keeps the prior, as alone
    batch, used = fit_up_each(segs, Ks, SIZE, prior, 10.0)
    assert len(batch) == len(focals)
    kinds = set()
    for b, K_b in enumerate(Ks):
        alone, used_alone = fit_up(segs, K_b, SIZE, prior, 10.0)
        got = batch[b]
        assert angle(got.up, alone.up) < 1e-5
        np.testing.assert_allclose(got.sigma, alone.sigma, rtol=1e-6)
        assert (got.weak, got.reason, got.lines_used, got.doubt) == (
            alone.weak,
            alone.reason,
            alone.lines_used,
            alone.doubt,
        )
        assert np.array_equal(got.vertical, alone.vertical) and len(got.vanishing) == len(alone.vanishing)
        for d, e in zip(got.vanishing, alone.vanishing, strict=True):
            assert abs(float(d @ e)) > 1 - 1e-9
        if alone.lines_used:
            assert manhattan_cost(got, used, K_b) == pytest.approx(
                manhattan_cost(alone, used_alone, K_b), rel=1e-9
            )
        kinds.add((alone.lines_used, len(alone.vanishing)))
    assert (False, 0) in kinds and any(lines and n for lines, n in kinds)  # both kinds of answer in the batch
    usable = [b for b, f in enumerate(batch) if f.lines_used]
    costs = manhattan_costs([batch[b] for b in usable], used, Ks[usable])
    assert costs.shape == (len(usable),) and np.ptp(costs) > 0.01  # the focal length shows in the cost
