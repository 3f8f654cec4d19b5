"""The three training losses of UprightNet (paper, section 3.3).

All maps are channel-first: camera frames ``(B, 9, H, W)`` with channels ``[n_xyz, t_xyz, b_xyz]``
(see :func:`uprightnet.geometry.frame_map_to_frames`), layout vectors ``(B, 3, H, W)``. Masks are
``(B, H, W)`` or ``(B, 1, H, W)``, true (or non-zero) where a pixel has ground truth. Each loss is
averaged per image over its valid pixels, then over the images that have any; a batch without valid
pixels gives a zero loss that still backpropagates (zero gradients).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from uprightnet.geometry.frames import frame_columns

__all__ = ["frame_loss", "gradient_loss", "orientation_loss"]

ACOS_SWITCH_EPS = 1e-6
"""Above ``u_hat . u = 1 - eps`` the orientation loss switches from ``acos`` to ``1 - dot``."""


def orientation_loss(
    up_pred: Tensor, up_gt: Tensor, valid: Tensor | None = None, eps: float = ACOS_SWITCH_EPS
) -> Tensor:
    """Angular distance ``acos(u_hat . u)`` between predicted and true up vectors.

    As in the paper, where ``u_hat . u > 1 - eps`` (the gradient of ``acos`` diverges at 1) the loss
    is ``1 - u_hat . u`` instead. Example: perpendicular vectors give ``pi / 2``; ``dot = 1 - 1e-7``
    gives ``1e-7``.

    Args:
        up_pred: ``(B, 3)`` unit vectors.
        up_gt: ``(B, 3)`` unit vectors.
        valid: optional ``(B,)`` mask of images with ground truth.
        eps: the switch point.

    Returns:
        Scalar: the mean over valid images.
    """
    if up_pred.shape != up_gt.shape or up_pred.shape[-1] != 3:
        raise ValueError(
            f"up_pred and up_gt must both be (B, 3), got {tuple(up_pred.shape)} and {tuple(up_gt.shape)}"
        )
    dot = (up_pred * up_gt).sum(-1)
    angle = torch.acos(dot.clamp(-1 + eps, 1 - eps))
    loss = torch.where(dot > 1 - eps, 1 - dot, angle)
    return _masked_mean(loss, None if valid is None else valid.to(loss.dtype))


def frame_loss(
    frames_pred: Tensor,
    frames_gt: Tensor,
    layout_pred: Tensor,
    layout_gt: Tensor,
    mask: Tensor,
    camera: float = 1.0,
    layout: float = 1.0,
    columns: str = "ntb",
) -> Tensor:
    """Surface-frame loss ``2 - mean_i mean_f cos(f_hat, f) - mean_i cos(l_hat, l)``.

    ``f`` runs over the camera-frame columns ``n, t, b``; ``l`` is the layout vector. A perfect
    prediction gives 0, a fully reversed one 4. For the ablations, ``camera`` and ``layout`` weigh
    the two terms (``camera (1 - cos f) + layout (1 - cos l)``), and ``columns`` (a subset of
    ``"ntb"``) keeps only those frame columns and layout components (one component: ``|l_hat - l|``).

    Args:
        frames_pred, frames_gt: ``(B, 9, H, W)``.
        layout_pred, layout_gt: ``(B, 3, H, W)``.
        mask: ``(B, H, W)`` or ``(B, 1, H, W)`` validity.

    Returns:
        Scalar.
    """
    _check_maps(frames_pred, frames_gt, 9, "frames")
    _check_maps(layout_pred, layout_gt, 3, "layout")
    b, _, h, w = frames_pred.shape
    m = _mask(mask, b, h, w, frames_pred.dtype)  # (B, H, W)
    keep = frame_columns(columns)
    cos_frames = F.cosine_similarity(
        frames_pred.reshape(b, 3, 3, h, w)[:, keep],
        frames_gt.reshape(b, 3, 3, h, w)[:, keep],
        dim=2,
        eps=1e-8,
    ).mean(1)  # (B, H, W): mean over the columns
    if len(keep) == 1:
        layout_term = (layout_pred[:, keep[0]] - layout_gt[:, keep[0]]).abs()
    else:
        layout_term = 1 - F.cosine_similarity(layout_pred[:, keep], layout_gt[:, keep], dim=1, eps=1e-8)
    per_pixel = camera * (1 - cos_frames) + layout * layout_term
    count = m.sum((1, 2))
    per_image = (per_pixel * m).sum((1, 2)) / count.clamp_min(1)
    return _masked_mean(per_image, (count > 0).to(per_image.dtype))


def gradient_loss(
    frames_pred: Tensor,
    frames_gt: Tensor,
    layout_pred: Tensor,
    layout_gt: Tensor,
    mask: Tensor,
    scales: int = 4,
    camera: float = 1.0,
    layout: float = 1.0,
    columns: str = "ntb",
) -> Tensor:
    """Multi-scale gradient consistency: the L1 error of finite differences, at ``scales`` scales.

    Scale ``s`` takes every ``2^s``-th pixel (nearest-neighbour downsampling) of predictions, ground
    truth and mask. Horizontal and vertical differences count where both of their pixels are valid.
    Per scale, the camera-frame term is ``sum |grad f_hat - grad f|_1 / (3 N_s)`` over the 9
    channels and the layout term ``sum |grad l_hat - grad l|_1 / N_s`` over its 3, with ``N_s`` the
    valid pixels at that scale; scales are summed. Example: one frame channel off by the ramp
    ``x`` on a 2x4 image, one scale: 6 unit differences over ``3 * 8`` gives 0.25.

    Args:
        frames_pred, frames_gt: ``(B, 9, H, W)``.
        layout_pred, layout_gt: ``(B, 3, H, W)``.
        mask: ``(B, H, W)`` or ``(B, 1, H, W)`` validity.
        scales: number of scales ``S`` (the paper uses 4).
        camera, layout, columns: as in :func:`frame_loss` (with ``k`` columns the camera-frame
            term is divided by ``k``).

    Returns:
        Scalar.
    """
    _check_maps(frames_pred, frames_gt, 9, "frames")
    _check_maps(layout_pred, layout_gt, 3, "layout")
    if scales < 1:
        raise ValueError(f"scales must be at least 1, got {scales}")
    b, _, h, w = frames_pred.shape
    m = _mask(mask, b, h, w, frames_pred.dtype).unsqueeze(1)  # (B, 1, H, W)
    keep = frame_columns(columns)
    channels = [3 * c + i for c in keep for i in range(3)]
    diff_frames = (frames_pred - frames_gt)[:, channels]
    diff_layout = (layout_pred - layout_gt)[:, keep]
    total = frames_pred.new_zeros(b)
    any_valid = torch.zeros(b, dtype=torch.bool, device=frames_pred.device)
    for s in range(scales):
        step = 2**s
        ms = m[..., ::step, ::step]
        count = ms.sum((1, 2, 3))
        if ms.shape[-1] < 2 and ms.shape[-2] < 2:
            break
        frames_term = _grad_l1(diff_frames[..., ::step, ::step], ms)
        layout_term = _grad_l1(diff_layout[..., ::step, ::step], ms)
        total = total + (camera * frames_term / len(keep) + layout * layout_term) / count.clamp_min(1)
        any_valid = any_valid | (count > 0)
    return _masked_mean(total, any_valid.to(total.dtype))


def _grad_l1(diff: Tensor, mask: Tensor) -> Tensor:
    """``(B, C, H, W)``, ``(B, 1, H, W)`` -> ``(B,)``: summed |d/dx| and |d/dy| of ``diff``."""
    gx = (diff[..., :, 1:] - diff[..., :, :-1]).abs() * (mask[..., :, 1:] * mask[..., :, :-1])
    gy = (diff[..., 1:, :] - diff[..., :-1, :]).abs() * (mask[..., 1:, :] * mask[..., :-1, :])
    return gx.sum((1, 2, 3)) + gy.sum((1, 2, 3))


def _masked_mean(values: Tensor, weights: Tensor | None) -> Tensor:
    if weights is None:
        return values.mean()
    return (values * weights).sum() / weights.sum().clamp_min(1)


def _mask(mask: Tensor, b: int, h: int, w: int, dtype: torch.dtype) -> Tensor:
    if mask.ndim == 4 and mask.shape[1] == 1:
        mask = mask[:, 0]
    if mask.shape != (b, h, w):
        raise ValueError(f"mask must be (B, H, W) or (B, 1, H, W) = ({b}, {h}, {w}), got {tuple(mask.shape)}")
    return (mask != 0).to(dtype)


def _check_maps(pred: Tensor, gt: Tensor, channels: int, name: str) -> None:
    if pred.ndim != 4 or pred.shape[1] != channels or pred.shape != gt.shape:
        raise ValueError(
            f"{name} prediction and ground truth must both be (B, {channels}, H, W), got "
            f"{tuple(pred.shape)} and {tuple(gt.shape)}"
        )
