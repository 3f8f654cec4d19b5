import math

import pytest
import torch

from tests.helpers import random_unit
from uprightnet.geometry import frames_to_frame_map, layout_from_frames, surface_frames
from uprightnet.training import frame_loss, gradient_loss, orientation_loss

F64 = torch.float64


def test_orientation_loss_known_values():
    a = torch.tensor([[0.0, -1, 0], [0.0, -1, 0], [1.0, 0, 0]], dtype=F64)
    b = torch.tensor([[0.0, -1, 0], [0.0, 0, 1], [math.cos(0.3), math.sin(0.3), 0]], dtype=F64)
    per = [orientation_loss(a[i : i + 1], b[i : i + 1]).item() for i in range(3)]
    assert per == pytest.approx([0.0, math.pi / 2, 0.3])
    assert orientation_loss(a, b).item() == pytest.approx((math.pi / 2 + 0.3) / 3)


def test_orientation_loss_switches_near_one():
    angle = math.acos(1 - 1e-7)
    u = torch.tensor([[math.sin(angle), -math.cos(angle), 0.0]], dtype=F64)
    gt = torch.tensor([[0.0, -1.0, 0.0]], dtype=F64)
    assert orientation_loss(u, gt).item() == pytest.approx(1e-7, rel=1e-6)
    angle = math.acos(1 - 1e-5)  # below the switch: the angle itself
    u = torch.tensor([[math.sin(angle), -math.cos(angle), 0.0]], dtype=F64)
    assert orientation_loss(u, gt).item() == pytest.approx(angle, rel=1e-6)


def test_orientation_loss_gradients_finite_when_exact_and_opposite():
    gt = torch.tensor([[0.0, -1.0, 0.0], [0.0, -1.0, 0.0]], dtype=F64)
    u = torch.tensor([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]], dtype=F64, requires_grad=True)
    orientation_loss(u, gt).backward()
    assert torch.isfinite(u.grad).all()
    assert u.grad[0].abs().sum() > 0  # the 1 - dot branch still pulls


def test_orientation_loss_valid_mask():
    a = torch.tensor([[0.0, -1, 0], [0.0, 0, 1]], dtype=F64)
    b = torch.tensor([[0.0, -1, 0], [0.0, -1, 0]], dtype=F64)
    assert orientation_loss(a, b, valid=torch.tensor([True, False])).item() == 0.0
    assert orientation_loss(a, b, valid=torch.tensor([False, True])).item() == pytest.approx(math.pi / 2)
    assert orientation_loss(a, b, valid=torch.tensor([False, False])).item() == 0.0


def random_maps(b=2, h=6, w=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    up = random_unit(b, 1, 1, generator=g)
    frames = surface_frames(random_unit(b, h, w, generator=g), up)
    layout = layout_from_frames(frames, up)
    return frames_to_frame_map(frames), layout.permute(0, 3, 1, 2)


def test_frame_loss_known_values():
    fm, lm = random_maps()
    mask = torch.ones(2, 6, 8, dtype=torch.bool)
    assert frame_loss(fm, fm, lm, lm, mask).item() == pytest.approx(0.0, abs=1e-12)
    assert frame_loss(-fm, fm, -lm, lm, mask).item() == pytest.approx(4.0)
    # n exact, t and b perpendicular to the truth (swap t with b and negate one), layout exact:
    # per pixel 2 - (1 + 0 + 0) / 3 - 1 = 2 / 3
    swapped = torch.cat((fm[:, :3], fm[:, 6:], -fm[:, 3:6]), 1)
    assert frame_loss(swapped, fm, lm, lm, mask).item() == pytest.approx(2 / 3)


def test_frame_loss_ignores_masked_pixels():
    fm, lm = random_maps()
    mask = torch.zeros(2, 1, 6, 8, dtype=torch.bool)
    mask[..., :3, :] = True
    garbage = fm.clone()
    garbage[..., 3:, :] = torch.randn_like(garbage[..., 3:, :])
    assert frame_loss(garbage, fm, lm, lm, mask).item() == pytest.approx(0.0, abs=1e-12)
    assert frame_loss(garbage, fm, lm, lm, torch.ones_like(mask)).item() > 0.1
    # images without any valid pixel are left out of the mean
    only_first = mask.clone()
    only_first[1] = False
    assert frame_loss(-fm, fm, -lm, lm, only_first).item() == pytest.approx(4.0)


def test_gradient_loss_hand_computed():
    fm = torch.zeros(1, 9, 2, 4, dtype=F64)
    lm = torch.zeros(1, 3, 2, 4, dtype=F64)
    pred = fm.clone()
    pred[0, 0] = torch.arange(4, dtype=F64)  # a ramp of slope 1 along x in one channel
    mask = torch.ones(1, 2, 4)
    # scale 0: 2 rows x 3 unit differences over 3 * 8 pixels
    assert gradient_loss(pred, fm, lm, lm, mask, scales=1).item() == pytest.approx(6 / 24)
    # scale 1 keeps pixels x = 0, 2 of row 0: one difference of 2 over 3 * 2 pixels
    assert gradient_loss(pred, fm, lm, lm, mask, scales=2).item() == pytest.approx(6 / 24 + 2 / 6)
    # the layout term has no factor 1/3
    pred_l = lm.clone()
    pred_l[0, 1] = torch.arange(4, dtype=F64)
    assert gradient_loss(fm, fm, pred_l, lm, mask, scales=1).item() == pytest.approx(6 / 8)


def test_gradient_loss_invariant_to_offsets_and_masks():
    fm, lm = random_maps(h=16, w=16)
    mask = torch.ones(2, 16, 16)
    assert gradient_loss(fm + 0.3, fm, lm - 0.2, lm, mask).item() == pytest.approx(0, abs=1e-12)
    noisy = fm + 0.1 * torch.randn_like(fm)
    full = gradient_loss(noisy, fm, lm, lm, mask).item()
    assert full > 0
    half = mask.clone()
    half[:, :, 8:] = 0
    noisy_right = fm.clone()
    noisy_right[..., 9:] = noisy[..., 9:]  # differences touching only masked pixels
    assert gradient_loss(noisy_right, fm, lm, lm, half).item() == pytest.approx(0, abs=1e-12)


def test_losses_backpropagate_and_reject_bad_shapes():
    fm, lm = random_maps()
    pred = fm.clone().requires_grad_()
    mask = torch.ones(2, 6, 8)
    (frame_loss(pred, fm, lm, lm, mask) + gradient_loss(pred, fm, lm, lm, mask)).backward()
    assert torch.isfinite(pred.grad).all()
    with pytest.raises(ValueError, match="frames"):
        frame_loss(fm[:, :8], fm[:, :8], lm, lm, mask)
    with pytest.raises(ValueError, match="mask"):
        gradient_loss(fm, fm, lm, lm, mask[:, :3])
    with pytest.raises(ValueError, match="up_pred"):
        orientation_loss(torch.zeros(2, 2), torch.zeros(2, 2))


def test_ablation_weights_and_representations():
    frames, layout = random_maps()
    other_frames, other_layout = random_maps(seed=1)
    mask = torch.ones(2, 6, 8, dtype=torch.bool)
    full = frame_loss(other_frames, frames, other_layout, layout, mask)
    cam = frame_loss(other_frames, frames, other_layout, layout, mask, camera=1.0, layout=0.0)
    lay = frame_loss(other_frames, frames, other_layout, layout, mask, camera=0.0, layout=1.0)
    torch.testing.assert_close(cam + lay, full)
    assert cam > 0 and lay > 0
    # only the normal column: a prediction right in n and the layout's n component costs nothing
    wrong = other_frames.clone()
    wrong[:, :3] = frames[:, :3]
    wrong_layout = other_layout.clone()
    wrong_layout[:, 0] = layout[:, 0]
    assert float(frame_loss(wrong, frames, wrong_layout, layout, mask, columns="n")) == pytest.approx(
        0, abs=1e-6
    )
    assert float(frame_loss(wrong, frames, wrong_layout, layout, mask)) > 0.1
    assert float(gradient_loss(wrong, frames, wrong_layout, layout, mask, 2, columns="n")) == pytest.approx(0)
    assert float(gradient_loss(wrong, frames, wrong_layout, layout, mask, 2, columns="tb")) > 0
    with pytest.raises(ValueError, match="subset"):
        frame_loss(wrong, frames, wrong_layout, layout, mask, columns="nx")
