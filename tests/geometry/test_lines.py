import numpy as np
import pytest
import torch

from tests.helpers import manhattan_segments, random_unit
from uprightnet.geometry import (
    normal_equations,
    orthogonality_equations,
    solve_unit_norm_lstsq,
    solve_up,
    up_from_pitch_roll,
)
from uprightnet.geometry.lines import segment_normals, segment_residual_std, segment_residuals
from uprightnet.geometry.uncertainty import pitch_roll_std, up_covariance

K = torch.tensor([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]], dtype=torch.float64)
LEVEL = torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64)


def test_worked_example_vertical_segment():
    seg = torch.tensor([[419.5, 100.0, 419.5, 300.0]], dtype=torch.float64)
    m = segment_normals(seg, K)[0]
    expected = torch.tensor([1.0, 0.0, -0.2], dtype=torch.float64)
    expected = expected / expected.norm()
    assert torch.allclose(m.abs(), expected.abs(), atol=1e-12)
    assert segment_residuals(m[None], LEVEL)[0].abs() < 1e-12
    # a tilted segment is not vertical for a level camera
    tilted = torch.tensor([[419.5, 100.0, 439.5, 300.0]], dtype=torch.float64)
    assert segment_residuals(segment_normals(tilted, K), LEVEL).abs()[0] > 0.05


def test_normals_batched_and_zero_length():
    segs = torch.tensor([[[0.0, 0.0, 10.0, 5.0], [3.0, 3.0, 3.0, 3.0]]] * 2, dtype=torch.float64)
    m = segment_normals(segs, K.expand(2, 3, 3))
    assert m.shape == (2, 2, 3)
    assert torch.allclose(m[:, 0].norm(dim=-1), torch.ones(2, dtype=torch.float64))
    assert (m[:, 1] == 0).all()
    with pytest.raises(ValueError):
        segment_normals(torch.zeros(3, 3), K)


def test_residual_std_matches_monte_carlo():
    up = up_from_pitch_roll(torch.tensor(0.2, dtype=torch.float64), torch.tensor(-0.1, dtype=torch.float64))
    segs, _ = manhattan_segments(up.numpy(), K.numpy(), n_vertical=5, n_horizontal=0, seed=1)
    segs_t = torch.from_numpy(segs)
    predicted = segment_residual_std(segs_t, K, up, sigma_px=1.0)
    gen = torch.Generator().manual_seed(0)
    noisy = segs_t.unsqueeze(0) + torch.randn(4000, *segs_t.shape, generator=gen, dtype=torch.float64)
    r = segment_residuals(segment_normals(noisy, K), up)  # (4000, 5)
    assert torch.allclose(r.std(0), predicted, rtol=0.08)


def test_orthogonal_constraints_recover_up_and_add_to_H():
    up = up_from_pitch_roll(torch.tensor(0.3, dtype=torch.float64), torch.tensor(0.15, dtype=torch.float64))
    segs, vertical = manhattan_segments(up.numpy(), K.numpy(), n_horizontal=0)
    m = segment_normals(torch.from_numpy(segs[vertical]), K)
    estimate = solve_up(None, None, orthogonal=m)
    assert torch.allclose(estimate, up, atol=1e-9)  # on the level camera's side of the sign
    # the combined problem is the sum of both H's, solved by the one solver
    frames = torch.linalg.qr(torch.randn(50, 3, 3, dtype=torch.float64))[0]
    layout = torch.einsum("nki,k->ni", frames, up)
    w = torch.rand(len(m), dtype=torch.float64)
    both = solve_up(frames, layout, orthogonal=m, orthogonal_weights=w)
    H, g = normal_equations(frames, layout)
    direct = solve_unit_norm_lstsq(H + orthogonality_equations(m, w), g)[0]
    assert torch.allclose(both, direct, atol=1e-12)
    assert torch.allclose(both, up, atol=1e-8)


def test_orthogonal_constraints_gradcheck():
    v = random_unit(6, generator=torch.Generator().manual_seed(3)).requires_grad_()
    w = torch.rand(6, dtype=torch.float64).requires_grad_()
    frames = torch.linalg.qr(torch.randn(8, 3, 3, dtype=torch.float64))[0]
    layout = torch.randn(8, 3, dtype=torch.float64)
    assert torch.autograd.gradcheck(
        lambda v, w: solve_up(frames, layout, orthogonal=v, orthogonal_weights=w), (v, w)
    )


def test_solve_up_argument_errors():
    with pytest.raises(ValueError):
        solve_up(None, None)
    with pytest.raises(ValueError):
        solve_up(torch.zeros(3, 3, 3), None)
    with pytest.raises(ValueError):
        orthogonality_equations(torch.zeros(4, 3), torch.zeros(3))


def test_covariance_worked_example():
    H = torch.diag(torch.tensor([100.0, 0.0, 100.0], dtype=torch.float64))
    u, lam = solve_unit_norm_lstsq(H, torch.zeros(3, dtype=torch.float64))
    assert torch.allclose(u, LEVEL) and abs(float(lam)) < 1e-12
    cov = up_covariance(H, u, lam)
    assert torch.allclose(cov, torch.diag(torch.tensor([0.01, 0.0, 0.01], dtype=torch.float64)), atol=1e-12)
    std = pitch_roll_std(u, cov)
    assert torch.allclose(std, torch.tensor([0.1, 0.1], dtype=torch.float64), atol=1e-12)
    # an unconstrained direction gives an infinite standard deviation, never NaN
    H1 = torch.diag(torch.tensor([100.0, 0.0, 0.0], dtype=torch.float64))
    std1 = pitch_roll_std(u, up_covariance(H1, u, lam))
    assert not torch.isnan(std1).any() and torch.isinf(std1).any()


def test_covariance_is_calibrated_for_planted_noise():
    """Monte Carlo: with known end-point noise, the Hessian's covariance matches the spread."""
    up = up_from_pitch_roll(torch.tensor(0.25, dtype=torch.float64), torch.tensor(0.1, dtype=torch.float64))
    clean, vertical = manhattan_segments(up.numpy(), K.numpy(), n_vertical=30, n_horizontal=0, seed=4)
    clean = torch.from_numpy(clean[vertical])
    gen = torch.Generator().manual_seed(1)
    z = []
    for _ in range(300):
        noisy = clean + torch.randn(clean.shape, generator=gen, dtype=torch.float64)
        m = segment_normals(noisy, K)
        s = segment_residual_std(noisy, K, up)
        H = orthogonality_equations(m, 1 / s**2)
        u, lam = solve_unit_norm_lstsq(H, torch.zeros(3, dtype=torch.float64))
        std = pitch_roll_std(u, up_covariance(H, u, lam))
        err = torch.stack(
            (torch.asin(u[2]) - torch.asin(up[2]), torch.atan2(u[0], -u[1]) - torch.atan2(up[0], -up[1]))
        )
        z.append((err / std).abs())
    z = torch.stack(z)
    within1 = (z < 1).double().mean(0)
    within2 = (z < 2).double().mean(0)
    assert ((within1 > 0.6) & (within1 < 0.76)).all(), within1
    assert ((within2 > 0.91) & (within2 < 0.98)).all(), within2


def test_the_line_geometry_answers_arrays_as_it_answers_tensors():
    """The line fit runs on numpy arrays: each shared function gives an array for arrays, the
    numbers it gives for tensors."""
    from uprightnet.geometry import angular_error
    from uprightnet.geometry.lines import segment_directions, segment_residuals
    from uprightnet.geometry.solver import tangent_basis

    gen = torch.Generator().manual_seed(5)
    seg = torch.rand(2, 40, 4, dtype=torch.float64, generator=gen) * 600
    K = torch.tensor([[500.0, 0, 319.5], [0, 510.0, 239.5], [0, 0, 1]], dtype=torch.float64)
    up = torch.nn.functional.normalize(torch.randn(2, 3, dtype=torch.float64, generator=gen), dim=-1)
    m = segment_normals(seg, K)
    H = (m.transpose(-1, -2) @ m) * 50
    lam = torch.full((2,), -0.5, dtype=torch.float64)
    cov = up_covariance(H, up, lam)
    cases = [
        (segment_normals, (seg, K)),
        (segment_directions, (seg,)),
        (segment_residuals, (m, up)),
        (segment_residual_std, (seg, K, up, 0.5)),
        (up_covariance, (H, up, lam)),
        (pitch_roll_std, (up, cov)),
        (angular_error, (up, up[:1])),
        (tangent_basis, (up,)),
    ]
    for fn, args in cases:
        expected = fn(*args)
        got = fn(*(a.numpy() if isinstance(a, torch.Tensor) else a for a in args))
        assert isinstance(got, np.ndarray), fn.__name__
        np.testing.assert_allclose(got, expected.numpy(), rtol=1e-10, atol=1e-12, err_msg=fn.__name__)
    with pytest.raises(TypeError, match=r"torch\.Tensor"):
        segment_residuals([[1.0, 0.0, 0.0]], up)
