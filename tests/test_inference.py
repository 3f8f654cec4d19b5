import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest
import torch
from PIL import Image

import uprightnet
from tests.helpers import manhattan_segments
from uprightnet.data.images import ImageError, load_image
from uprightnet.inference import (
    Estimator,
    EstimatorConfig,
    combine_turn_probabilities,
    focal_from_35mm,
    square_views,
    turn_decision,
)
from uprightnet.inference.parallel import can_fork
from uprightnet.lines.fit import LineConfig
from uprightnet.lines.focal import FocalSearch, intrinsics

# the turn decision from a (monkeypatched) classifier's answer as it is: weight 1, no network head,
# no prior, the threshold these tests exercise (the defaults are set on held-out photos)
CLASSIFIER_ALONE = {
    "orientation_model": "any",
    "classifier_turn_weight": 1.0,
    "head_turn_weight": 0.0,
    "turn_prior": (1, 1, 1, 1),
    "turn_threshold": 0.98,
    "turn_glance": None,  # always the four looks (test_a_glance_settles_only_a_sure_upright_photo)
}


def draw_room(up, K, size=(640, 480), seed=0):
    """A synthetic photo: dark Manhattan segments drawn on a light background."""
    import cv2

    segs, _ = manhattan_segments(up, K, size=size, n_vertical=40, n_horizontal=60, seed=seed)
    img = np.full((size[1], size[0], 3), 215, np.uint8)
    for x1, y1, x2, y2 in segs:
        p1 = (round(x1 * 16), round(y1 * 16))
        p2 = (round(x2 * 16), round(y2 * 16))
        cv2.line(img, p1, p2, (40, 40, 40), 3, cv2.LINE_AA, shift=4)
    return img


def up_deg(pitch, roll):
    return uprightnet.up_from_pitch_roll(
        torch.tensor(math.radians(pitch), dtype=torch.float64),
        torch.tensor(math.radians(roll), dtype=torch.float64),
    ).numpy()


def classifier_says(monkeypatch, probs) -> list:
    """The quarter-turn classifier replaced by one that answers ``probs`` about every photo; the
    shapes of the photos it was asked about."""
    asked = []

    def says(self, rgb, times=None, views=None, centre=None, looks=4, side=None):
        asked.append(rgb.shape)
        return np.array(probs)

    monkeypatch.setattr(Estimator, "turn_probabilities", says)
    return asked


@pytest.fixture(scope="module")
def estimator():
    return Estimator(EstimatorConfig(method="hybrid"))


def test_hybrid_on_a_drawn_room_with_and_without_K(estimator):
    K = intrinsics(520.0, 640, 480)
    up = up_deg(12.0, -6.0)
    img = draw_room(up, K)
    est = estimator.estimate(img, K=K)
    assert est.focal_source == "given"
    assert math.degrees(math.acos(min(1.0, float(est.up @ up)))) < 0.5
    assert est.pitch_deg == pytest.approx(12.0, abs=0.5) and est.roll_deg == pytest.approx(-6.0, abs=0.5)
    assert not est.weak and est.n_vertical >= 10
    assert all(math.isfinite(s) and s > 0 for s in est.sigma_deg)
    # the horizon is K^-T up, in the input's pixels
    line = est.horizon
    assert abs(np.hypot(line[0], line[1]) - 1) < 1e-9
    nofocal = estimator.estimate(img)
    assert nofocal.focal_source in ("estimated", "default")
    assert abs(nofocal.pitch_deg - 12.0) < 3.0 and abs(nofocal.roll_deg + 6.0) < 1.0
    j = est.to_json()
    assert {
        "image",
        "pitch_deg",
        "roll_deg",
        "up",
        "horizon",
        "focal_px",
        "focal_source",
        "sigma_deg",
    } <= set(j)


def test_blank_and_tiny_images_give_the_network_flagged(estimator):
    for img in (
        np.full((480, 640, 3), 128, np.uint8),
        np.zeros((1, 1, 3), np.uint8),
        np.zeros((10, 1000, 3), np.uint8),
    ):
        est = estimator.estimate(img)
        assert np.isfinite(est.up).all() and est.weak
        assert est.network_up is not None and np.allclose(est.up, est.network_up)
        assert not any(math.isnan(s) for s in est.sigma_deg)


@pytest.mark.parametrize(
    "kwargs", [{"focal_px": 0}, {"focal_px": -5.0}, {"focal_px": float("nan")}, {"fov_deg": 180}]
)
def test_bad_intrinsics_are_clear_errors(estimator, kwargs):
    with pytest.raises(ValueError, match=r"focal_px|fov_deg"):
        estimator.estimate(np.zeros((48, 64, 3), np.uint8), **kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"K": np.eye(2)}, "3x3"),
        ({"K": np.full((3, 3), np.nan)}, "finite"),
        ({"K": np.diag([1.0, -1, 1])}, "positive"),
    ],
)
def test_a_bad_K_says_what_is_wrong(estimator, kwargs, message):
    with pytest.raises(ValueError, match=message):
        estimator.estimate(np.zeros((48, 64, 3), np.uint8), **kwargs)


@pytest.mark.parametrize(
    "image, message",
    [
        (np.zeros((0, 10, 3), np.uint8), r"empty image \(10x0"),
        (torch.zeros(3, 5, 0), r"empty image \(0x5"),
        (Image.new("RGB", (0, 4)), "empty image"),
        (torch.zeros(2, 3, 8, 8), "estimate_many"),
        (np.zeros((3, 8, 8), np.uint8), r"\(H, W, 3\)"),
    ],
)
def test_an_unusable_image_in_memory_is_a_clear_error(estimator, image, message):
    with pytest.raises(ValueError, match=message):
        estimator.estimate(image)


def test_image_kinds_agree(estimator):
    K = intrinsics(500.0, 320, 240)
    img = draw_room(up_deg(5.0, 3.0), K, size=(320, 240), seed=3)
    a = estimator.estimate(img, K=K).up
    b = estimator.estimate(Image.fromarray(img), K=K).up
    c = estimator.estimate(torch.from_numpy(img).permute(2, 0, 1).float() / 255, K=K).up
    np.testing.assert_allclose(a, b)
    np.testing.assert_allclose(a, c, atol=1e-6)
    with pytest.raises(ValueError, match=r"0, 1"):
        estimator.estimate(img.astype(np.float32), K=K)  # 0..255 floats are refused, not misread


def test_the_network_sees_the_photo_and_its_mirror_image():
    """Looking at the mirror image too (``mirror``: always for the network method by default),
    the network's answer for a mirrored photo is its answer for the photo, mirrored (roll
    negated, pitch kept); with ``never``, it is the photo's own answer."""
    from uprightnet.geometry import mirror

    K = intrinsics(300.0, 320, 240)
    img = draw_room(up_deg(6.0, 9.0), K, size=(320, 240), seed=4)
    img[:, :100] //= 2  # a photo that is not its own mirror image
    flipped = np.ascontiguousarray(img[:, ::-1])
    K_m, M, _ = (m.numpy() for m in mirror(torch.from_numpy(K), 320))
    both = Estimator(EstimatorConfig(method="network", detect_turns=False, second_model=None))
    one = Estimator(EstimatorConfig(method="network", detect_turns=False, mirror="never", second_model=None))
    a, b = both.estimate(img, K=K), both.estimate(flipped, K=K_m)
    np.testing.assert_allclose(b.up, M @ a.up, atol=1e-5)
    assert a.pitch_deg == pytest.approx(b.pitch_deg, abs=1e-3)
    assert a.roll_deg == pytest.approx(-b.roll_deg, abs=1e-3)
    p, q = one.estimate(img, K=K).up, M @ one.estimate(flipped, K=K_m).up
    assert np.linalg.norm(p - q) > 1e-4  # the two looks differ, so the test above means something
    mean = (p + q) / np.linalg.norm(p + q)
    np.testing.assert_allclose(a.up, mean, atol=2e-3)  # bf16: one batch of two against two of one


def test_a_principal_point_off_centre_turns_the_networks_answer():
    """The network never sees ``K``: for the same pixels, a principal point ``d`` px below the
    centre turns its answer by ``atan(d / f)`` about the camera's x axis, less pitched up (the ray
    through the image centre, which it answers for, points that much up); with
    ``recentre=False`` the answer is the same."""
    img = draw_room(up_deg(6.0, 9.0), intrinsics(300.0, 320, 240), size=(320, 240), seed=4)
    centred = intrinsics(300.0, 320, 240)
    shifted = centred.copy()
    shifted[1, 2] += 12.0
    on = Estimator(EstimatorConfig(method="network", detect_turns=False, mirror="never"))
    off = Estimator(EstimatorConfig(method="network", detect_turns=False, mirror="never", recentre=False))
    a, b = on.estimate(img, K=centred), on.estimate(img, K=shifted)
    turn = math.degrees(math.acos(np.clip(a.up @ b.up, -1.0, 1.0)))
    about_x = math.degrees(math.atan(12.0 / 300.0)) * math.sqrt(1 - a.up[0] ** 2)
    assert turn == pytest.approx(about_x, abs=0.02)
    assert a.pitch_deg - b.pitch_deg == pytest.approx(turn, abs=0.1)
    np.testing.assert_allclose(off.estimate(img, K=shifted).up, off.estimate(img, K=centred).up, atol=1e-9)
    np.testing.assert_allclose(off.estimate(img, K=centred).up, a.up, atol=1e-9)


def test_the_hybrid_asks_about_the_mirror_image_only_where_its_lines_are_weak():
    """``mirror="weak"``: a photo without lines gets the network's two-look answer (that of the
    network method), a photo with good lines the one-look prior, and ``always`` two looks there."""
    blank = np.random.default_rng(0).integers(100, 140, (240, 320, 3), dtype=np.uint8)
    hybrid, network = Estimator(method="hybrid"), Estimator(method="network")
    plain = Estimator(method="network", mirror="never")
    est = hybrid.estimate(blank, focal_px=300.0)
    assert est.weak and est.network_up is not None
    two = network.estimate(blank, focal_px=300.0).up
    np.testing.assert_allclose(est.network_up, two, atol=1e-6)
    assert np.linalg.norm(two - plain.estimate(blank, focal_px=300.0).up) > 1e-5
    K = intrinsics(300.0, 320, 240)
    room = draw_room(up_deg(5.0, -7.0), K, size=(320, 240), seed=6)
    lined = hybrid.estimate(room, K=K)
    assert not lined.weak
    np.testing.assert_allclose(lined.network_up, plain.estimate(room, K=K).up, atol=1e-6)
    always = Estimator(method="hybrid", mirror="always").estimate(room, K=K)
    np.testing.assert_allclose(always.network_up, network.estimate(room, K=K).up, atol=1e-6)
    with pytest.raises(ValueError, match="mirror"):
        EstimatorConfig(mirror="sometimes")


def test_a_second_network_is_asked_where_the_mirror_image_is():
    """``second_model``: the network method's answer is the mean direction of the two networks'
    two-look answers; the hybrid asks it only where the lines are weak, as it asks the mirror."""
    K = intrinsics(300.0, 320, 240)
    room = draw_room(up_deg(5.0, -7.0), K, size=(320, 240), seed=6)
    blank = np.random.default_rng(0).integers(100, 140, (240, 320, 3), dtype=np.uint8)
    first = Estimator(method="network", detect_turns=False, second_model=None)
    second = Estimator(method="network", detect_turns=False, model="synthetic-r18", second_model=None)
    both = Estimator(method="network", detect_turns=False, second_model="synthetic-r18")
    for img in (room, blank):
        a, b = first.estimate(img, K=K).up, second.estimate(img, K=K).up
        assert np.degrees(np.arccos(np.clip(a @ b, -1, 1))) > 0.5  # two networks that disagree
        np.testing.assert_allclose(both.estimate(img, K=K).up, (a + b) / np.linalg.norm(a + b), atol=1e-6)
    hybrid = Estimator(method="hybrid", detect_turns=False, second_model="synthetic-r18")
    weak = hybrid.estimate(blank, K=K)
    assert weak.weak
    np.testing.assert_allclose(weak.network_up, both.estimate(blank, K=K).up, atol=1e-6)
    fresh = Estimator(method="hybrid", detect_turns=False, second_model="synthetic-r18")
    lined = fresh.estimate(room, K=K)
    assert not lined.weak and "second_model" not in fresh.networks.loaded()  # good lines: not even loaded
    with pytest.raises(ValueError, match="quarter-turn classifier"):
        Estimator(second_model="orientation-lite1").estimate(blank, K=K)


def test_one_photo_and_a_batch_give_the_same_estimate(estimator, tmp_path):
    """``estimate_iter`` decodes and finds the segments in a thread ahead of the network: the
    same answer as ``estimate``, every stage timed; a bad file in a batch is its error, in its
    place."""
    K = intrinsics(400.0, 320, 240)
    img = draw_room(up_deg(-4.0, 6.0), K, size=(320, 240), seed=5)
    one = estimator.estimate(img, K=K)
    bad = tmp_path / "bad.jpg"
    bad.write_text("not a photo")
    many = list(estimator.estimate_iter([img, bad, img], K=K))
    assert isinstance(many[1], ImageError) and "bad.jpg" in str(many[1])
    for est in (many[0], many[2]):
        np.testing.assert_allclose(est.up, one.up, atol=1e-9)
        assert est.n_vertical == one.n_vertical > 10
    assert {"decode", "resize", "network", "lines", "solver"} <= set(one.timings)
    assert all(v >= 0 for v in one.timings.values())


@pytest.mark.skipif(not can_fork(), reason="worker processes are forked (Linux)")
def test_a_batch_in_worker_processes_is_the_same_estimates_in_order(estimator, tmp_path):
    K = intrinsics(400.0, 320, 240)
    photos = []
    for i, (pitch, roll) in enumerate([(-4.0, 6.0), (7.0, -3.0), (2.0, 1.0)]):
        path = tmp_path / f"room{i}.png"
        Image.fromarray(draw_room(up_deg(pitch, roll), K, size=(320, 240), seed=i)).save(path)
        photos.append(path)
    bad = tmp_path / "bad.jpg"
    bad.write_text("not a photo")
    images = [photos[0], bad, photos[1], photos[2]]
    here = list(estimator.estimate_iter(images, K=K))
    apart = list(estimator.estimate_iter(images, K=K, workers=2))
    assert isinstance(apart[1], ImageError) and "bad.jpg" in str(apart[1])
    for a, b in zip(here[::2] + here[3:], apart[::2] + apart[3:], strict=True):
        assert a.image == b.image and a.n_vertical == b.n_vertical > 10
        assert float(a.up @ b.up) > math.cos(math.radians(0.01))  # one thread or two: the same answer
    with pytest.raises(ValueError, match="workers"):
        next(estimator.estimate_iter(images, workers=0))


def test_lines_method_needs_no_network():
    est = Estimator(method="lines")
    K = intrinsics(500.0, 640, 480)
    out = est.estimate(draw_room(up_deg(-8.0, 4.0), K, seed=2), K=K)
    assert "model" not in est.networks.loaded() and out.network_up is None
    assert out.pitch_deg == pytest.approx(-8.0, abs=0.5)


def test_default_focal_is_the_long_sides():
    # a photo with no lines: the default focal length, the same for the camera held either way
    est = Estimator(method="lines", default_fov_deg=50.0)
    wide = est.estimate(np.full((480, 640, 3), 128, dtype=np.uint8))
    tall = est.estimate(np.full((640, 480, 3), 128, dtype=np.uint8))
    assert wide.focal_source == tall.focal_source == "default"
    assert wide.focal_px == tall.focal_px == pytest.approx(320 / math.tan(math.radians(25.0)))
    assert est.default_focal(480, 640) == est.default_focal(640, 480) == pytest.approx(wide.focal_px)


def test_focal_from_35mm():
    # a 36x24 mm frame at 3600x2400 px: 1 mm = 100 px, so 50 mm -> 5000 px
    assert focal_from_35mm(50.0, 3600, 2400) == pytest.approx(5000.0)


def test_config_rejects_bad_values():
    with pytest.raises(ValueError):
        EstimatorConfig(method="magic")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        EstimatorConfig(default_fov_deg=0.0)
    for prior in ((1, 1, 1), (1, 0, 1, 1), (1, float("inf"), 1, 1)):
        with pytest.raises(ValueError, match="turn_prior"):
            EstimatorConfig(turn_prior=prior)  # type: ignore[arg-type]
    for weight in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="head_turn_weight"):
            EstimatorConfig(head_turn_weight=weight)
        with pytest.raises(ValueError, match="classifier_turn_weight"):
            EstimatorConfig(classifier_turn_weight=weight)
    for doubt in (-0.1, 1.5):
        with pytest.raises(ValueError, match="turn_doubt"):
            EstimatorConfig(turn_doubt=doubt)
    for aspect in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match="network_aspect"):
            EstimatorConfig(network_aspect=aspect)
    assert EstimatorConfig(network_aspect=None).network_aspect is None
    for glance in (0.0, 1.5):
        with pytest.raises(ValueError, match="turn_glance"):
            EstimatorConfig(turn_glance=glance)
    with pytest.raises(ValueError, match="turn_glance_side"):
        EstimatorConfig(turn_glance_side=16)
    assert EstimatorConfig(turn_glance=None).turn_glance is None


def model_that_says(tmp_path, turned: int, strength: float = 20.0):
    """The shipped UprightNet with an orientation head that always answers ``turned``."""
    import dataclasses

    from uprightnet.checkpoints import save_checkpoint
    from uprightnet.config import to_dict
    from uprightnet.models import UprightNet
    from uprightnet.registry import load_model

    base = load_model("real-lite0-turns")
    config = dataclasses.replace(base.config, orientation_head=True)
    model = UprightNet(config)
    model.load_state_dict(base.state_dict(), strict=False)
    with torch.no_grad():
        model.orientation.weight.zero_()
        model.orientation.bias.copy_(torch.nn.functional.one_hot(torch.tensor(turned), 4) * strength)
    path = tmp_path / f"turned{turned}.pt"
    save_checkpoint(path, {"model": model.state_dict(), "model_config": to_dict(config)})
    return path


@pytest.mark.parametrize("turned", [1, 2, 3])
def test_a_turned_photo_is_estimated_upright_and_reported_in_its_own_frame(tmp_path, turned):
    from uprightnet.geometry import quarter_turn

    K = intrinsics(520.0, 640, 480)
    up = up_deg(8.0, 5.0)
    img = draw_room(up, K)
    photo = np.ascontiguousarray(np.rot90(img, turned))  # taken sideways, no EXIF to say so
    K_t, R, _ = (m.numpy() for m in quarter_turn(torch.from_numpy(K), 640, 480, turned))
    up_t = R @ up
    said = str(model_that_says(tmp_path, turned))
    estimator = Estimator(EstimatorConfig(model=said, orientation_model=None))
    for kwargs in ({"K": K_t}, {}):
        est = estimator.estimate(photo, return_maps=True, **kwargs)
        assert est.turned == turned and est.to_json()["turned"] == turned
        assert (est.width, est.height) == (photo.shape[1], photo.shape[0])
        assert math.degrees(math.acos(min(1.0, float(est.up @ up_t)))) < (0.5 if kwargs else 3.0)
        assert abs(est.roll_deg - math.degrees(math.atan2(up_t[0], -up_t[1]))) < (0.5 if kwargs else 3.0)
        if kwargs:
            np.testing.assert_allclose(est.K, K_t)
        # the horizon and the segments are in the photo's pixels: the vertical inliers meet at K up
        assert est.segments is not None and est.vertical is not None and est.vertical.sum() >= 10
        m = np.cross(
            np.c_[est.segments[:, :2], np.ones(len(est.segments))],
            np.c_[est.segments[:, 2:], np.ones(len(est.segments))],
        )
        m /= np.linalg.norm(m, axis=1, keepdims=True)
        vp = est.vertical_vanishing_point / np.linalg.norm(est.vertical_vanishing_point)
        assert np.median(np.abs(m[est.vertical] @ vp)) < 0.01
        assert est.maps["frames"].shape[1:] in ((256, 192), (192, 256))
        tall = est.maps["frames"].shape[1] > est.maps["frames"].shape[2]
        assert tall == (photo.shape[0] > photo.shape[1])
    plain = Estimator(EstimatorConfig(model=said, orientation_model=None, detect_turns=False))
    assert plain.estimate(photo, K=K_t).turned == 0


def test_the_quarter_turn_classifier_decides_when_there_is_one(monkeypatch):
    K = intrinsics(520.0, 640, 480)
    photo = np.ascontiguousarray(np.rot90(draw_room(up_deg(8.0, 5.0), K), 1))
    asked = classifier_says(monkeypatch, [0.004, 0.99, 0.003, 0.003])
    # the classifier alone (head weight 0): the shipped network's own head has no say
    alone = {**CLASSIFIER_ALONE, "orientation_views": 1}
    est = Estimator(EstimatorConfig(**alone)).estimate(photo)
    assert est.turned == 1 and asked == [photo.shape] and abs(est.roll_deg + 90 - 5.0) < 3.0
    sure = Estimator(EstimatorConfig(**{**alone, "turn_threshold": 0.995}))
    assert sure.estimate(photo).turned == 0


def test_the_classifier_and_the_network_head_decide_together(monkeypatch, tmp_path):
    K = intrinsics(520.0, 640, 480)
    photo = np.ascontiguousarray(np.rot90(draw_room(up_deg(8.0, 5.0), K), 1))
    monkeypatch.setattr(
        Estimator,
        "turn_probabilities",
        lambda self, rgb, times=None, views=None, centre=None, looks=4, side=None: np.array([0.1, 0.9, 0, 0]),
    )

    def turned(head_says: int, weight: float, strength: float = 3.0) -> int:
        model = str(model_that_says(tmp_path, head_says, strength))
        config = EstimatorConfig(**{**CLASSIFIER_ALONE, "model": model, "head_turn_weight": weight})
        return Estimator(config).estimate(photo, K=K).turned

    assert turned(1, 0.0) == 0  # the classifier alone is not sure enough (0.9 < 0.98)
    assert turned(1, 1.0) == 1  # a head that agrees makes it sure
    assert turned(0, 1.0) == 0  # one that disagrees does not
    assert turned(1, 1.0, strength=0.0) == 0  # an indifferent head changes nothing


@pytest.mark.parametrize(
    "says, turned",
    [
        ([0.0005, 0.999, 0.0, 0.0005], 1),  # sure it is sideways: turned
        ([0.0005, 0.0005, 0.999, 0.0], 0),  # as sure it is upside down: not enough, that is rarer
        ([0.02, 0.98, 0.0, 0.0], 0),  # sure enough without the prior, not with it
    ],
)
def test_the_turn_prior_asks_more_evidence_for_rarer_turns(monkeypatch, says, turned):
    K = intrinsics(520.0, 640, 480)
    photo = draw_room(up_deg(8.0, 5.0), K)
    monkeypatch.setattr(
        Estimator,
        "turn_probabilities",
        lambda self, rgb, times=None, views=None, centre=None, looks=4, side=None: np.array(says),
    )
    # the default prior, the classifier's answer as it is
    config = EstimatorConfig(**{**CLASSIFIER_ALONE, "turn_prior": EstimatorConfig.turn_prior})
    assert Estimator(config).estimate(photo, K=K).turned == turned


@pytest.mark.parametrize(
    "centre, more, looks, turned",
    [
        ([0.999, 0.0005, 0.0, 0.0005], None, [1], 0),  # surely upright: one look at the centre
        ([0.6, 0.4, 0.0, 0.0], [0.01, 0.99, 0.0, 0.0], [1, None], 1),  # in doubt: all the views
        ([0.6, 0.4, 0.0, 0.0], [0.9, 0.1, 0.0, 0.0], [1, None], 0),
    ],
)
def test_the_classifier_looks_at_more_only_when_in_doubt(monkeypatch, centre, more, looks, turned):
    K = intrinsics(520.0, 640, 480)
    photo = draw_room(up_deg(8.0, 5.0), K)
    asked = []

    def says(self, rgb, times=None, views=None, **given):
        asked.append(views)
        if views is None:  # the centre square's answer is passed on, not asked again
            np.testing.assert_allclose(given["centre"], centre)
        return np.array(centre if views == 1 else more)

    monkeypatch.setattr(Estimator, "turn_probabilities", says)
    config = EstimatorConfig(**CLASSIFIER_ALONE)
    assert Estimator(config).estimate(photo, K=K).turned == turned
    assert asked == looks
    asked.clear()
    assert Estimator(replace(config, orientation_views=1)).estimate(photo, K=K).turned == 0
    assert asked == [1]


@pytest.mark.parametrize(
    "glance, four, asked_four, turned",
    [
        ([0.99, 0.01, 0.0, 0.0], [0.01, 0.99, 0.0, 0.0], False, 0),  # a sure upright glance settles it
        ([0.6, 0.4, 0.0, 0.0], [0.01, 0.99, 0.0, 0.0], True, 1),  # in doubt: the four looks decide
        ([0.0, 1.0, 0.0, 0.0], [0.9, 0.1, 0.0, 0.0], True, 0),  # a glance never turns a photo
    ],
)
def test_a_glance_settles_only_a_sure_upright_photo(monkeypatch, glance, four, asked_four, turned):
    K = intrinsics(520.0, 640, 480)
    photo = draw_room(up_deg(8.0, 5.0), K)
    asked = []

    def says(self, rgb, times=None, views=None, centre=None, looks=4, side=None):
        asked.append((looks, side))
        return np.array(glance if looks == 1 else four)

    monkeypatch.setattr(Estimator, "turn_probabilities", says)
    config = EstimatorConfig(**{**CLASSIFIER_ALONE, "turn_glance": 0.9, "orientation_views": 1})
    est = Estimator(config).estimate(photo, K=K)
    assert est.turned == turned and asked == ([(1, None), (4, None)] if asked_four else [(1, None)])
    asked.clear()
    Estimator(replace(config, turn_glance_side=128)).estimate(photo, K=K)
    assert asked[0] == (1, 128)  # the glance on its own square; the four looks on orientation_side
    assert all(side is None for looks, side in asked[1:])
    if not asked_four:  # the glance's answer is the decision's (times the flat prior of the test)
        assert est.turn_probabilities == pytest.approx(glance, abs=1e-3)


@pytest.mark.parametrize(
    "says, turned, doubt",
    [
        ([0.40, 0.55, 0.0, 0.05], 0, True),  # not sure enough to turn, nor that it is upright
        ([0.90, 0.10, 0.0, 0.0], 0, False),  # likely upright
        ([0.001, 0.999, 0.0, 0.0], 1, False),  # sure: turned, and no doubt left
    ],
)
def test_an_orientation_in_doubt_is_reported_with_its_odds(monkeypatch, says, turned, doubt):
    K = intrinsics(520.0, 640, 480)
    photo = draw_room(up_deg(8.0, 5.0), K)
    monkeypatch.setattr(
        Estimator,
        "turn_probabilities",
        lambda self, rgb, times=None, views=None, centre=None, looks=4, side=None: np.array(says),
    )
    config = EstimatorConfig(**CLASSIFIER_ALONE)
    est = Estimator(config).estimate(photo, K=K)
    assert est.turned == turned and est.orientation_doubt == doubt
    assert est.turn_probabilities is not None
    np.testing.assert_allclose(est.turn_probabilities, says, atol=1e-9)
    j = est.to_json()
    assert j["orientation_doubt"] == doubt and j["turn_probabilities"] == pytest.approx(says, abs=1e-4)
    if doubt:  # the reported orientation's odds and the likeliest other one's
        note = "orientation in doubt: upright 0.40, turned 90 deg counter-clockwise 0.55"
        assert est.orientation_note == note
    else:
        assert est.orientation_note == ""
    # a lower bar leaves it unmarked; without turn detection there are no odds to tell
    assert not Estimator(replace(config, turn_doubt=0.3)).estimate(photo, K=K).orientation_doubt
    blind = Estimator(replace(config, detect_turns=False)).estimate(photo, K=K)
    assert blind.turn_probabilities is None and not blind.orientation_doubt
    assert blind.to_json()["turn_probabilities"] is None


def test_combined_turn_probabilities():
    p = np.array([0.5, 0.3, 0.1, 0.1])
    q = np.array([0.1, 0.6, 0.2, 0.1])
    np.testing.assert_allclose(combine_turn_probabilities(p, None), p)
    assert combine_turn_probabilities(None, None) is None
    np.testing.assert_allclose(combine_turn_probabilities(None, q), q)
    prior = np.array([0.7, 0.1, 0.1, 0.1])
    expected = p * prior / (p * prior).sum()
    np.testing.assert_allclose(combine_turn_probabilities(p, None, prior=prior), expected)
    np.testing.assert_allclose(combine_turn_probabilities(p, q, (1.0, 0.0)), p)
    both = combine_turn_probabilities(p, q)
    np.testing.assert_allclose(both, p * q / (p * q).sum())
    np.testing.assert_allclose(combine_turn_probabilities(p, np.full(4, 0.25), (1.0, 2.0)), p)
    sharper = combine_turn_probabilities(p, None, (2.0, 1.0))
    np.testing.assert_allclose(sharper, p**2 / (p**2).sum())
    assert sharper[0] > p[0]
    assert np.isfinite(combine_turn_probabilities(np.array([1.0, 0, 0, 0]), np.array([0, 1.0, 0, 0]))).all()


def test_the_turn_decision_asks_the_other_views_only_in_doubt_and_keeps_below_the_threshold():
    uniform = (1.0, 1.0, 1.0, 1.0)
    config = EstimatorConfig(
        turn_prior=uniform, classifier_turn_weight=1.0, head_turn_weight=1.0, turn_threshold=0.998
    )
    asked = []

    def views(answer: np.ndarray) -> Callable[[], np.ndarray]:
        return lambda: asked.append(1) or answer  # type: ignore[func-returns-value]

    sure_up = np.array([0.9991, 0.0003, 0.0003, 0.0003])
    assert turn_decision(sure_up, None, config, views(np.array([0.0, 1.0, 0, 0])))[0] == 0
    assert not asked  # the centre square was sure enough (turn_recheck 0.99)
    sure_turned = np.array([0.0001, 0.9997, 0.0001, 0.0001])
    turn, probs = turn_decision(np.array([0.5, 0.5, 0, 0]), None, config, views(sure_turned))
    assert asked and turn == 1
    np.testing.assert_allclose(probs, sure_turned / sure_turned.sum())
    # below turn_threshold (0.998) the photo is left as it is, the probabilities still reported
    unsure = np.array([0.01, 0.99, 0.0, 0.0])
    turn, probs = turn_decision(unsure, None, config)
    assert turn == 0 and probs is not None and int(np.argmax(probs)) == 1
    # the head weighs in beside the classifier; alone it decides; with neither nothing is decided
    assert turn_decision(unsure, np.array([0.001, 0.997, 0.001, 0.001]), config)[0] == 1
    assert turn_decision(None, sure_turned, config)[0] == 1
    assert turn_decision(None, None, config) == (0, None)
    # the prior: a turn it holds rare needs a surer answer
    rare = replace(config, turn_prior=(0.85, 0.07, 0.01, 0.07))
    assert turn_decision(np.array([0.0005, 0.0005, 0.9985, 0.0005]), None, config)[0] == 2
    assert turn_decision(np.array([0.0005, 0.0005, 0.9985, 0.0005]), None, rare)[0] == 0


def test_square_views_spread_along_the_long_side():
    image = np.arange(4 * 10).reshape(4, 10, 1)
    views = square_views(image, 3)
    assert [v.shape for v in views] == [(4, 4, 1)] * 3
    assert [int(v[0, 0, 0]) for v in views] == [0, 3, 6]  # left, centre, right
    (centre,) = square_views(image, 1)
    np.testing.assert_array_equal(centre, image[:, 3:7])
    tall = square_views(np.ascontiguousarray(np.rot90(image, 1)), 3)
    assert [v.shape for v in tall] == [(4, 4, 1)] * 3  # top, centre, bottom of a portrait photo
    # the views of a turned photo are the turned views
    turned = {np.rot90(v, 1).tobytes() for v in views}
    assert turned == {v.tobytes() for v in tall}
    with pytest.raises(ValueError):
        EstimatorConfig(orientation_views=0)


def test_an_unsure_head_leaves_the_photo_as_it_is(tmp_path):
    K = intrinsics(520.0, 640, 480)
    img = draw_room(up_deg(8.0, 5.0), K)
    config = EstimatorConfig(model=str(model_that_says(tmp_path, 1, strength=1.0)), orientation_model=None)
    est = Estimator(config).estimate(img, K=K)
    assert est.turned == 0 and abs(est.pitch_deg - 8.0) < 0.5


def test_the_decoded_photo_comes_with_the_maps(estimator):
    img = draw_room(up_deg(3.0, 2.0), intrinsics(520.0, 640, 480))
    with_maps = estimator.estimate(img, return_maps=True)
    assert with_maps.pixels is not None and np.array_equal(with_maps.pixels, img)
    assert estimator.estimate(img).pixels is None


def test_the_maps_come_from_the_maps_model_and_never_change_the_estimate():
    """The default network (a regression) has no maps: ``return_maps`` gives the UprightNet's
    (``maps_model``), for the photo as the estimate saw it, and the same up vector as without."""
    from uprightnet.inference import prepare_image
    from uprightnet.models.uprightnet import solve_from_maps
    from uprightnet.registry import load_model

    img = draw_room(up_deg(6.0, -3.0), intrinsics(520.0, 640, 480))
    net = Estimator(method="network", detect_turns=False)
    plain, mapped = net.estimate(img), net.estimate(img, return_maps=True)
    assert plain.maps is None and np.allclose(plain.up, mapped.up, atol=1e-12)
    maps = mapped.maps
    assert maps is not None and maps["frames"].shape == (9, 192, 256)
    x = torch.from_numpy(prepare_image(img, 256 * 192).copy()).permute(2, 0, 1)[None].float() / 255
    with torch.no_grad():
        up_maps = load_model("real-lite0-turns")(x).up[0].double().numpy()
    up_solved = solve_from_maps(*(torch.from_numpy(maps[k])[None] for k in ("frames", "layout", "weights")))
    assert math.degrees(math.acos(min(1.0, float(up_solved[0].double().numpy() @ up_maps)))) < 1.0
    none = Estimator(method="network", detect_turns=False, maps_model=None).estimate(img, return_maps=True)
    assert none.maps is None and np.allclose(none.up, plain.up, atol=1e-12)
    with pytest.raises(ValueError, match="no per-pixel maps"):
        wrong = Estimator(method="network", detect_turns=False, maps_model="real-lite0-reg")
        wrong.estimate(img, return_maps=True)


def test_the_network_sees_the_centred_4_3_window_of_a_portrait_photo(monkeypatch):
    import uprightnet.inference.estimator as inference

    shapes = []
    real = inference.prepare_image

    def spy(*args, **kwargs):
        out = real(*args, **kwargs)
        shapes.append(out.shape[:2])
        return out

    monkeypatch.setattr(inference, "prepare_image", spy)
    photo = np.random.default_rng(0).integers(0, 255, (400, 300, 3), dtype=np.uint8)
    for aspect, shape in ((4 / 3, (192, 256)), (None, (256, 192))):
        shapes.clear()
        config = EstimatorConfig(method="network", detect_turns=False, network_aspect=aspect)
        Estimator(config).estimate(photo)
        assert shapes and set(shapes) == {shape}


def test_a_phone_sized_photo_is_estimated_as_its_smaller_copy():
    """A photo four times the lines stage's pixel limit: its segments come from the photo shrunk
    to the limit, in its own pixels, with their noise scaled (so the same sigmas as the small
    copy), and the answer is the small copy's."""
    from uprightnet.examples import example_path, example_truth

    small = np.asarray(Image.open(example_path()).convert("RGB"))
    h, w = small.shape[:2]
    large = np.asarray(Image.fromarray(small).resize((2 * w, 2 * h), Image.Resampling.BICUBIC))
    K = np.array(example_truth()["K"])
    K2 = np.diag([2.0, 2.0, 1.0]) @ K
    K2[:2, 2] += 0.5  # pixel centres: x = 2 (x' + 0.5) - 0.5
    estimator = Estimator(method="lines", lines_max_pixels=w * h, detect_turns=False)
    a, b = estimator.estimate(small, K=K), estimator.estimate(large, K=K2)
    assert math.degrees(math.acos(min(1.0, float(a.up @ b.up)))) < 0.2
    assert b.sigma_pitch == pytest.approx(a.sigma_pitch, rel=0.35)
    assert b.sigma_roll == pytest.approx(a.sigma_roll, rel=0.35)
    used = b.segments[:, :2] if b.segments is not None else np.zeros((0, 2))
    assert used.max() > 1.5 * w  # in the large photo's pixels
    # at full resolution its end points are taken as twice as accurate: sigmas well below
    full = Estimator(method="lines", lines_max_pixels=None, detect_turns=False).estimate(large, K=K2)
    assert full.sigma_roll < b.sigma_roll


def test_a_large_photo_is_averaged_down_before_the_networks_window():
    """Up to six times the window's size the network's input is Pillow's one-step resampling;
    beyond, a box average first, within a few levels of it."""
    from uprightnet.examples import example_path
    from uprightnet.inference import prepare_image

    def one_step(image: np.ndarray) -> np.ndarray:
        h, w = image.shape[:2]
        return np.asarray(
            Image.fromarray(image).resize((256, 192), Image.Resampling.BILINEAR, box=(0, 0, w, h))
        )

    small = np.asarray(Image.open(example_path()).convert("RGB"))
    np.testing.assert_array_equal(prepare_image(small), one_step(small))
    for factor in (7, 8):  # a whole and a fractional box factor
        large = np.kron(small, np.ones((factor, factor, 1), np.uint8))
        difference = np.abs(prepare_image(large).astype(float) - one_step(large))
        assert difference.max() <= 4 and difference.mean() < 0.3


@pytest.mark.parametrize("tag", [1, 6, 3])
def test_a_photo_turned_by_its_exif_tag_is_not_asked_about_turns(monkeypatch, tmp_path, tag):
    K = intrinsics(520.0, 640, 480)
    upright = draw_room(up_deg(8.0, 5.0), K)
    # stored so that the tag's transpose gives the upright photo back
    stored = {1: upright, 6: np.rot90(upright, 1), 3: np.rot90(upright, 2)}[tag]
    exif = Image.Exif()
    exif[0x0112] = tag
    path = tmp_path / f"tag{tag}.jpg"
    Image.fromarray(np.ascontiguousarray(stored)).save(path, exif=exif.tobytes(), quality=95)
    asked = classifier_says(monkeypatch, [0.0005, 0.0005, 0.9985, 0.0005])  # upside down
    alone = {**CLASSIFIER_ALONE, "orientation_views": 1}
    est = Estimator(EstimatorConfig(**alone)).estimate(path, K=K)
    assert est.exif_orientation == tag and est.to_json()["exif_orientation"] == tag
    if tag == 1:  # no word from the camera: the classifier is asked, and believed
        assert asked and est.turned == 2 and est.turn_probabilities is not None
    else:
        assert not asked and est.turned == 0 and est.turn_probabilities is None
        assert abs(est.roll_deg - 5.0) < 0.5 and abs(est.pitch_deg - 8.0) < 0.5
    doubting = Estimator(EstimatorConfig(**alone, trust_exif_orientation=False)).estimate(path, K=K)
    assert doubting.turned == 2


def test_a_turn_below_the_sure_threshold_is_in_doubt_weak_and_not_confident(monkeypatch):
    """A turn made at a lowered ``turn_threshold`` but below ``turn_sure`` (the setting that gave
    no false turn) is marked, weak, and its roll sigma covers the upright answer 90 deg away."""
    K = intrinsics(520.0, 640, 480)
    photo = draw_room(up_deg(8.0, 5.0), K)
    says = np.array([0.02, 0.97, 0.0, 0.01])
    monkeypatch.setattr(
        Estimator,
        "turn_probabilities",
        lambda self, rgb, times=None, views=None, centre=None, looks=4, side=None: says,
    )
    config = replace(EstimatorConfig(**CLASSIFIER_ALONE), turn_threshold=0.9, turn_sure=0.99)
    est = Estimator(config).estimate(photo, K=K)
    assert est.turned == 1 and est.orientation_doubt and est.weak
    assert est.sigma_deg[1] >= 90.0 and "orientation in doubt" in est.reason
    sure = Estimator(replace(config, turn_sure=0.95)).estimate(photo, K=K)
    assert sure.turned == 1 and not sure.orientation_doubt and sure.sigma_deg[1] < 10.0


def test_the_field_of_view_comes_with_its_uncertainty():
    """Given: exact (0); estimated from the lines: a finite, positive sigma that grows with the
    focal search's scale; the JSON carries both."""
    K = intrinsics(520.0, 640, 480)
    photo = draw_room(up_deg(8.0, 5.0), K)
    given = Estimator().estimate(photo, K=K)
    assert given.focal_sigma_log == 0.0 and given.sigma_fov_deg == 0.0
    assert given.fov_deg == pytest.approx(math.degrees(2 * math.atan(320 / 520.0)))
    found = Estimator().estimate(photo)
    assert found.focal_source == "estimated"
    assert found.sigma_fov_deg is not None and 0 < found.sigma_fov_deg < 90
    wider = Estimator(EstimatorConfig(focal=FocalSearch(sigma_scale=0.76))).estimate(photo)
    assert wider.focal_px == pytest.approx(found.focal_px)
    assert wider.focal_sigma_log > found.focal_sigma_log  # twice the scale, unless at the cap
    j = found.to_json()
    assert j["fov_deg"] == pytest.approx(found.fov_deg, abs=1e-3)
    assert j["sigma_fov_deg"] == pytest.approx(found.sigma_fov_deg, abs=1e-3)


def test_the_network_says_how_sure_it_is_and_the_network_method_reports_it():
    from uprightnet.examples import example_path

    photo = example_path()
    network = Estimator(EstimatorConfig(method="network")).estimate(photo)
    assert network.network_sigma is not None and all(0 < s < math.radians(60) for s in network.network_sigma)
    assert (network.sigma_pitch, network.sigma_roll) == network.network_sigma  # its own, not the prior's
    said = network.to_json()["network_sigma_deg"]
    assert said == [round(math.degrees(s), 4) for s in network.network_sigma]
    hybrid = Estimator(EstimatorConfig()).estimate(photo)
    assert hybrid.network_sigma is not None and not hybrid.weak
    assert hybrid.sigma_pitch < network.sigma_pitch  # the lines' answer, not the network's width
    # a network that gives no sigma (the UprightNet) leaves it None, and its prior's width stands
    other = Estimator(EstimatorConfig(method="network", model="real-lite0-turns")).estimate(photo)
    assert other.network_sigma is None and other.sigma_pitch == pytest.approx(math.radians(10.0))


def test_the_prior_width_follows_the_network_only_where_asked():
    from uprightnet.inference.estimator import _NetworkAnswer, _prior_sigma_deg

    sure = _NetworkAnswer(np.array([0.0, -1.0, 0.0]), sigma=np.radians([1.0, 1.0]))
    unsure = replace(sure, sigma=np.radians([30.0, 40.0]))
    config = EstimatorConfig()
    assert _prior_sigma_deg(sure, config) == config.prior_sigma_deg  # the default with K: one width
    # without K (the focal length estimated) the default follows the network: 2 x its 1 deg
    assert _prior_sigma_deg(sure, config, estimated=True) == pytest.approx(2.0)
    assert _prior_sigma_deg(unsure, config, estimated=True) == config.network_prior_range_deg[1]
    unscaled = replace(config, network_prior_scale_estimated=None)
    assert _prior_sigma_deg(sure, unscaled, estimated=True) == config.prior_sigma_deg
    scaled = replace(config, network_prior_scale=3.0)
    assert _prior_sigma_deg(sure, scaled) == pytest.approx(3.0)
    assert _prior_sigma_deg(unsure, scaled) == config.network_prior_range_deg[1]
    assert _prior_sigma_deg(replace(sure, sigma=None), scaled) == config.prior_sigma_deg
    assert _prior_sigma_deg(replace(sure, sigma=np.radians([0.1, 0.1])), scaled) == 2.0
    with pytest.raises(ValueError, match="network_prior_scale"):
        EstimatorConfig(network_prior_scale=0.0)
    with pytest.raises(ValueError, match="network_prior_range_deg"):
        EstimatorConfig(network_prior_range_deg=(5.0, 1.0))
    # the line fit's reach likewise, only where asked
    from uprightnet.inference.estimator import _line_config

    lines = LineConfig()
    assert _line_config(lines, sure, config) is lines
    reach = replace(config, network_range_scale=7.5)
    assert _line_config(lines, sure, reach).max_from_prior_deg == 8.0  # 7.5 deg, at least 8
    wide = _line_config(lines, replace(sure, sigma=np.radians([2.0, 2.0])), reach)
    assert wide.max_from_prior_deg == wide.gate_deg == pytest.approx(15.0)
    assert _line_config(lines, unsure, reach).gate_deg == config.network_range_deg[1]
    with pytest.raises(ValueError, match="network_range_scale"):
        EstimatorConfig(network_range_scale=-1.0)
    # the two looks' answers are averaged, and so are their sigmas
    both = sure.averaged(replace(unsure, up=np.array([0.0, -1.0, 0.1]) / math.hypot(1, 0.1)))
    np.testing.assert_allclose(both.sigma, np.radians([15.5, 20.5]))
    assert abs(float(np.linalg.norm(both.up)) - 1) < 1e-12


def test_mirrored_looks_answer_each_turn_of_the_photo_as_the_four_looks_do():
    """orientation_mirror: the mirror images' answers, their 90 and 270 deg swapped back, agree
    with the four looks' on the example turned every way (a swap the wrong way round would turn
    the quarter-turns' answers into each other's)."""
    rgb = load_image(uprightnet.example_path()).rgb
    plain = Estimator(EstimatorConfig(method="network"))
    mirrored = Estimator(EstimatorConfig(method="network", orientation_mirror=True))
    for t in range(4):
        turned = np.ascontiguousarray(np.rot90(rgb, t))
        p, q = plain.turn_probabilities(turned), mirrored.turn_probabilities(turned)
        assert int(np.argmax(p)) == int(np.argmax(q)) == t and q[t] > 0.9
        assert not np.allclose(p, q)  # the mirror images were asked
        assert mirrored.turn_probabilities(turned, looks=1) == pytest.approx(
            plain.turn_probabilities(turned, looks=1)
        )


def test_the_focal_lengths_uncertainty_enters_the_pitch_only_as_asked():
    from uprightnet.geometry import pitch_focal_sensitivity, pitch_roll_from_up, up_from_pitch_roll
    from uprightnet.inference.estimator import _focal_pitch, _NetworkAnswer

    up = up_from_pitch_roll(np.radians(20.0), np.radians(5.0))
    sigma = (math.radians(1.0), math.radians(0.3))
    assert _focal_pitch(up, sigma, 0.5, None, "off") == (up, sigma)
    same, wider = _focal_pitch(up, sigma, 0.5, None, "sigma")
    assert np.array_equal(same, up) and wider[1] == sigma[1]  # no answer moves, nor the roll's sigma
    assert wider[0] == pytest.approx(math.hypot(sigma[0], 0.5 * float(pitch_focal_sensitivity(up))))
    assert wider[0] > math.radians(8.0)  # a focal length that may be 50% off: the pitch may be 8 deg off
    net = _NetworkAnswer(up_from_pitch_roll(np.radians(5.0), np.radians(-3.0)), sigma=np.radians([2.0, 1.0]))
    fused, fused_sigma = _focal_pitch(up, sigma, 0.5, net, "fuse")
    pitch, roll = (math.degrees(float(a)) for a in pitch_roll_from_up(fused))
    assert 5.0 < pitch < 20.0 and pitch < 12.5  # towards the network's pitch, the surer of the two
    assert roll == pytest.approx(5.0)  # the lines' roll
    assert fused_sigma[0] < math.radians(2.0) and fused_sigma[1] == sigma[1]
    # a sure focal length: the two pitches weighed by their own sigmas alone (1 and 2 deg: 4 to 1)
    kept, _ = _focal_pitch(up, sigma, 1e-6, net, "fuse")
    assert math.degrees(float(pitch_roll_from_up(kept)[0])) == pytest.approx(0.8 * 20.0 + 0.2 * 5.0, abs=1e-3)
    with pytest.raises(ValueError, match="focal_pitch"):
        EstimatorConfig(focal_pitch="both")  # type: ignore[arg-type]


def test_an_assumed_focal_length_says_how_unsure_it_is():
    from uprightnet.lines.focal import FocalSearch

    spread = FocalSearch().spread_log()
    wide, narrow = math.tan(math.radians(60)), math.tan(math.radians(15))  # half of 120 and 30 deg
    assert spread == pytest.approx(math.log(wide / narrow) / math.sqrt(12))
    assert FocalSearch(min_fov_deg=50.0, max_fov_deg=70.0).spread_log() < spread  # a narrower range, surer
    rgb = np.full((240, 320, 3), 128, np.uint8)  # no lines: nothing to estimate a focal length from
    est = Estimator(EstimatorConfig(method="network")).estimate(rgb)
    assert est.focal_source == "default" and est.focal_sigma_log == pytest.approx(spread)
    assert est.sigma_fov_deg is not None and est.sigma_fov_deg > 10.0


def test_a_sure_network_replaces_a_weak_answer_only_where_asked_and_surer():
    from uprightnet.geometry import pitch_roll_from_up, up_from_pitch_roll
    from uprightnet.inference.estimator import _NetworkAnswer, _sure_network

    weak_up = up_from_pitch_roll(np.radians(12.0), np.radians(-5.0))
    weak_sigma = (math.radians(8.0), math.radians(4.0))
    net_up = up_from_pitch_roll(np.radians(-1.0), np.radians(-4.0))

    def network(pitch_deg: float, roll_deg: float) -> _NetworkAnswer:
        return _NetworkAnswer(net_up, sigma=np.radians([pitch_deg, roll_deg]))

    sure = network(2.0, 1.0)
    off = EstimatorConfig()
    assert off.sure_network_deg is None
    assert _sure_network(weak_up, weak_sigma, sure, off) == (weak_up, weak_sigma)
    on = replace(off, sure_network_deg=3.0)
    up, sigma = _sure_network(weak_up, weak_sigma, sure, on)
    assert np.array_equal(up, net_up)
    # the network's own sigma grown to cover the weak answer: 13 deg of pitch, 1 of roll apart
    assert math.degrees(sigma[0]) == pytest.approx(13.0, abs=1e-6)
    assert math.degrees(sigma[1]) == pytest.approx(1.0)
    # a network not sure enough (RMS 3.5 deg), or less sure than the answer itself: the answer stays
    assert _sure_network(weak_up, weak_sigma, network(4.0, 2.9), on)[0] is weak_up
    tight = (math.radians(1.0), math.radians(0.5))
    assert _sure_network(weak_up, tight, sure, on)[0] is weak_up
    assert _sure_network(weak_up, weak_sigma, _NetworkAnswer(net_up), on)[0] is weak_up
    assert math.degrees(float(pitch_roll_from_up(up)[0])) == pytest.approx(-1.0)
    with pytest.raises(ValueError, match="sure_network_deg"):
        EstimatorConfig(sure_network_deg=0.0)
