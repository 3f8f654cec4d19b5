"""Random problem generators shared by the tests."""

from __future__ import annotations

import torch


def random_unit(*shape: int, dtype: torch.dtype = torch.float64, generator=None) -> torch.Tensor:
    """``(*shape, 3)`` random unit vectors."""
    x = torch.randn(*shape, 3, dtype=dtype, generator=generator)
    return x / torch.linalg.vector_norm(x, dim=-1, keepdim=True)


def random_rotation(*shape: int, dtype: torch.dtype = torch.float64, generator=None) -> torch.Tensor:
    """``(*shape, 3, 3)`` random proper rotations (QR of a Gaussian matrix)."""
    q, r = torch.linalg.qr(torch.randn(*shape, 3, 3, dtype=dtype, generator=generator))
    q = q * torch.sign(torch.diagonal(r, dim1=-2, dim2=-1)).unsqueeze(-2)
    det = torch.linalg.det(q)
    q[..., :, 0] = q[..., :, 0] * det.unsqueeze(-1)
    return q
