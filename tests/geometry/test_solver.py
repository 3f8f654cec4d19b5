import math

import numpy as np
import pytest
import torch
from scipy.optimize import minimize

from tests.helpers import random_rotation, random_unit
from uprightnet import solve_up
from uprightnet.geometry import (
    angular_error,
    layout_from_frames,
    normal_equations,
    solve_unit_norm_lstsq,
    surface_frames,
    up_from_pitch_roll,
)
from uprightnet.geometry.solver import FALLBACK_UP

F64 = torch.float64


def planted_problem(batch, n, generator, dtype=F64):
    """Noise-free frames of random surfaces (floors, ceilings, walls, slanted) for random cameras."""
    up = up_from_pitch_roll(
        (torch.rand(batch, generator=generator, dtype=F64) - 0.5) * 1.0,
        (torch.rand(batch, generator=generator, dtype=F64) - 0.5) * 0.7,
    )
    normals = random_unit(batch, n, generator=generator)
    kind = torch.randint(0, 4, (batch, n, 1), generator=generator)
    side = torch.linalg.cross(up[:, None].expand(-1, n, -1), normals)
    side = side / side.norm(dim=-1, keepdim=True)
    normals = torch.where(kind == 0, up[:, None], torch.where(kind == 1, -up[:, None], normals))
    normals = torch.where(kind == 2, side, normals)
    frames = surface_frames(normals, up[:, None])
    layout = layout_from_frames(frames, up[:, None])
    return frames.to(dtype), layout.to(dtype), up.to(dtype)


def objective(u, H, g):
    return (u @ H * u).sum(-1) - 2 * (u * g).sum(-1)


def brute_force_minimum(H, g):
    """Independent global search: a dense Fibonacci grid, then BFGS from the best grid points."""
    H, g = H.numpy(), g.numpy()
    k = 40000
    i = np.arange(k) + 0.5
    z = 1 - 2 * i / k
    phi = math.pi * (1 + 5**0.5) * i
    grid = np.stack((np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z), -1)
    values = np.einsum("kc,cd,kd->k", grid, H, grid) - 2 * grid @ g

    def f(angles):
        th, ph = angles
        u = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
        return u @ H @ u - 2 * g @ u

    best_u, best_v = None, np.inf
    for start in grid[np.argsort(values)[:3]]:
        th0, ph0 = math.acos(np.clip(start[2], -1, 1)), math.atan2(start[1], start[0])
        res = minimize(f, [th0, ph0], method="BFGS", options={"gtol": 1e-12})
        if res.fun < best_v:
            th, ph = res.x
            best_v = res.fun
            best_u = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
    return torch.from_numpy(best_u), best_v


# ---------------------------------------------------------------- known values and recovery


def test_recovers_planted_up_noise_free(dtype):
    g = torch.Generator().manual_seed(0)
    frames, layout, up = planted_problem(6, 300, g, dtype)
    u = solve_up(frames, layout)
    assert u.dtype == dtype and u.shape == (6, 3)
    tol = 1e-5 if dtype == torch.float32 else 1e-11
    torch.testing.assert_close(u, up, atol=tol, rtol=0)
    _, lam = solve_unit_norm_lstsq(*normal_equations(frames, layout))
    lam_tol = 1e-3 if dtype == torch.float32 else 1e-8
    assert lam.abs().max().item() < lam_tol


def test_level_camera_worked_example():
    floor = torch.stack(
        (torch.tensor([0.0, -1, 0]), torch.tensor([0.0, 0, 1]), torch.tensor([-1.0, 0, 0])), -1
    ).to(F64)
    wall = torch.stack(
        (torch.tensor([0.0, 0, -1]), torch.tensor([0.0, -1, 0]), torch.tensor([-1.0, 0, 0])), -1
    ).to(F64)
    frames = torch.stack((floor, wall))
    layout = torch.tensor([[1.0, 0, 0], [0, 1, 0]], dtype=F64)
    u, lam = solve_unit_norm_lstsq(*normal_equations(frames, layout))
    torch.testing.assert_close(u, torch.tensor([0.0, -1.0, 0.0], dtype=F64))
    assert abs(lam.item()) < 1e-12


def test_recovers_planted_up_with_noise():
    g = torch.Generator().manual_seed(1)
    frames, layout, up = planted_problem(16, 4000, g)
    noisy = frames + 0.1 * torch.randn(frames.shape, generator=g, dtype=F64)
    noisy_layout = layout + 0.1 * torch.randn(layout.shape, generator=g, dtype=F64)
    err = torch.rad2deg(angular_error(solve_up(noisy, noisy_layout), up))
    assert err.max().item() < 2.0
    assert err.max().item() > 0  # the noise does move the answer


def test_weights_suppress_outliers():
    g = torch.Generator().manual_seed(2)
    frames, layout, up = planted_problem(4, 2000, g)
    bad = torch.rand(4, 2000, generator=g) < 0.3
    corrupt = torch.where(bad[..., None], random_unit(4, 2000, generator=g), layout)
    weights = torch.where(bad[..., None], 0.0, 1.0).to(F64).expand(-1, -1, 3)
    err_plain = angular_error(solve_up(frames, corrupt), up)
    err_weighted = angular_error(solve_up(frames, corrupt, weights), up)
    assert err_plain.min().item() > 1e-3
    assert err_weighted.max().item() < 1e-10


def test_zero_weights_equal_removing_pixels():
    g = torch.Generator().manual_seed(3)
    frames = random_rotation(2, 50, generator=g)
    layout = random_unit(2, 50, generator=g)
    weights = torch.rand(2, 50, 3, generator=g, dtype=F64)
    weights[:, 25:] = 0
    full = solve_up(frames, layout, weights)
    kept = solve_up(frames[:, :25], layout[:, :25], weights[:, :25])
    torch.testing.assert_close(full, kept)


def test_scale_invariance_of_weights():
    g = torch.Generator().manual_seed(4)
    frames = random_rotation(3, 40, generator=g)
    layout = random_unit(3, 40, generator=g)
    weights = torch.rand(3, 40, 3, generator=g, dtype=F64)
    torch.testing.assert_close(solve_up(frames, layout, weights), solve_up(frames, layout, 1e3 * weights))


# ---------------------------------------------------------------- global optimality


def random_weighted_problems(count, generator):
    frames = random_rotation(count, 12, generator=generator)
    layout = (
        random_unit(count, 12, generator=generator)
        * torch.rand(count, 12, 1, generator=generator, dtype=F64)
        * 2
    )
    weights = torch.rand(count, 12, 3, generator=generator, dtype=F64) ** 3
    return frames, layout, weights


def test_matches_brute_force_on_random_weighted_problems():
    g = torch.Generator().manual_seed(5)
    frames, layout, weights = random_weighted_problems(300, g)
    H, gv = normal_equations(frames, layout, weights)
    u, _ = solve_unit_norm_lstsq(H, gv)
    worst_angle = 0.0
    for i in range(300):
        ref_u, ref_v = brute_force_minimum(H[i], gv[i])
        value = objective(u[i], H[i], gv[i]).item()
        scale = H[i].trace().item() + gv[i].norm().item()
        assert value <= ref_v + 1e-10 * scale, f"problem {i}: not the global minimum"
        worst_angle = max(worst_angle, angular_error(u[i], ref_u).item())
    assert worst_angle < 1e-4


def test_global_minimum_where_a_local_one_exists():
    # H with well-separated eigenvalues and g along the middle eigenvector: two stationary points
    # along the smallest eigenvector direction compete; only the global one is acceptable.
    H = torch.diag(torch.tensor([1.0, 2.0, 5.0], dtype=F64))
    for g in ([0.3, 0.2, 0.0], [0.05, 0.0, 0.4], [0.001, 1.5, 0.0]):
        gv = torch.tensor(g, dtype=F64)
        u, lam = solve_unit_norm_lstsq(H, gv)
        _ref_u, ref_v = brute_force_minimum(H, gv)
        assert objective(u, H, gv).item() <= ref_v + 1e-12
        assert lam.item() <= 1.0 + 1e-12  # lambda below the smallest eigenvalue of H


def test_gander_matches_secular_on_generic_problems():
    g = torch.Generator().manual_seed(6)
    frames, layout, weights = random_weighted_problems(200, g)
    H, gv = normal_equations(frames, layout, weights)
    u1, lam1 = solve_unit_norm_lstsq(H, gv)
    u2, lam2 = solve_unit_norm_lstsq(H, gv, method="gander")
    torch.testing.assert_close(u1, u2, atol=1e-8, rtol=0)
    torch.testing.assert_close(lam1, lam2, atol=1e-8, rtol=0)


def test_stationarity_conditions():
    g = torch.Generator().manual_seed(7)
    frames, layout, weights = random_weighted_problems(100, g)
    H, gv = normal_equations(frames, layout, weights)
    u, lam = solve_unit_norm_lstsq(H, gv)
    residual = ((H - lam[:, None, None] * torch.eye(3, dtype=F64)) @ u[..., None])[..., 0] - gv
    assert residual.abs().max().item() < 1e-10
    assert (lam <= torch.linalg.eigvalsh(H)[:, 0] + 1e-10).all()


def test_rotation_equivariance():
    g = torch.Generator().manual_seed(8)
    frames, layout, weights = random_weighted_problems(20, g)
    R = random_rotation(20, generator=g)
    u = solve_up(frames, layout, weights)
    u_rot = solve_up(R[:, None] @ frames, layout, weights)
    torch.testing.assert_close(u_rot, (R @ u[..., None])[..., 0])


# ---------------------------------------------------------------- batching and shapes


def test_batch_shapes():
    g = torch.Generator().manual_seed(9)
    frames = random_rotation(2, 3, 30, generator=g)
    layout = random_unit(2, 3, 30, generator=g)
    u = solve_up(frames, layout)
    assert u.shape == (2, 3, 3)
    torch.testing.assert_close(u[1, 2], solve_up(frames[1, 2], layout[1, 2]))
    assert solve_up(frames[0, 0], layout[0, 0]).shape == (3,)


def test_half_precision_inputs_are_promoted():
    g = torch.Generator().manual_seed(10)
    frames, layout, up = planted_problem(2, 500, g)
    u = solve_up(frames.to(torch.bfloat16), layout.to(torch.bfloat16))
    assert u.dtype == torch.float32
    assert torch.rad2deg(angular_error(u.double(), up)).max() < 1.0


def test_bad_shapes():
    frames = torch.zeros(2, 10, 3, 3)
    with pytest.raises(ValueError, match="layout"):
        solve_up(frames, torch.zeros(2, 9, 3))
    with pytest.raises(ValueError, match="weights"):
        solve_up(frames, torch.zeros(2, 10, 3), torch.zeros(2, 10, 1))
    with pytest.raises(ValueError, match="frames"):
        solve_up(torch.zeros(2, 10, 3), torch.zeros(2, 10, 3))
    with pytest.raises(ValueError, match="method"):
        solve_up(frames, torch.zeros(2, 10, 3), method="svd")


# ---------------------------------------------------------------- gradients


def test_gradcheck_float64():
    g = torch.Generator().manual_seed(11)
    frames, layout, weights = random_weighted_problems(3, g)
    frames = (frames + 0.05 * torch.randn(frames.shape, generator=g, dtype=F64)).requires_grad_()
    layout.requires_grad_()
    weights = (weights + 0.1).requires_grad_()
    assert torch.autograd.gradcheck(solve_up, (frames, layout, weights), eps=1e-6, atol=1e-7)


def test_gradcheck_through_normal_equations_only_in_closed_form():
    # the backward pass solves a 2x2 system; it must agree with finite differences of (H, g)
    g = torch.Generator().manual_seed(12)
    A = torch.randn(4, 3, 3, dtype=F64, generator=g)
    H = (A @ A.mT).requires_grad_()
    gv = torch.randn(4, 3, dtype=F64, generator=g).requires_grad_()
    assert torch.autograd.gradcheck(lambda H, gv: solve_unit_norm_lstsq(H, gv)[0], (H, gv))


def test_float32_gradients_match_float64():
    g = torch.Generator().manual_seed(13)
    frames, layout, up = planted_problem(4, 2000, g)
    frames = frames + 0.05 * torch.randn(frames.shape, generator=g, dtype=F64)
    weights = torch.rand(layout.shape, generator=g, dtype=F64) + 0.5
    grads = {}
    for dt in (torch.float32, F64):
        args = [t.to(dt).requires_grad_() for t in (frames, layout, weights)]
        loss = angular_error(solve_up(*args), up.to(dt)).sum()
        loss.backward()
        grads[dt] = [a.grad for a in args]
    for g32, g64 in zip(grads[torch.float32], grads[F64], strict=True):
        assert torch.isfinite(g32).all()
        rel = (g32.double() - g64).norm() / g64.norm()
        assert rel.item() < 1e-3


def degenerate_cases():
    level = torch.tensor([0.0, -1.0, 0.0], dtype=F64)
    floor = surface_frames(level, level)
    n = 64
    same_frames = floor.expand(n, 3, 3).clone()
    cases = {}
    gen = torch.Generator().manual_seed(14)
    frames, layout, _ = planted_problem(1, n, gen)
    cases["noise_free"] = (frames[0], layout[0], torch.ones(n, 3, dtype=F64))
    cases["equal_weights"] = (frames[0], layout[0], torch.full((n, 3), 0.7, dtype=F64))
    # all normals identical and only normals weighted: H has rank one, a circle of minimisers
    w_normals = torch.zeros(n, 3, dtype=F64)
    w_normals[:, 0] = 1
    cases["rank_deficient"] = (
        same_frames,
        torch.tensor([0.5, 0.0, 0.0], dtype=F64).expand(n, 3),
        w_normals,
    )
    # g = 0: zero layout vectors
    cases["g_zero"] = (frames[0], torch.zeros(n, 3, dtype=F64), torch.ones(n, 3, dtype=F64))
    # hard case: g orthogonal to the smallest eigenvector and too short to reach the sphere
    cases["hard_case"] = (
        same_frames,
        torch.tensor([0.0, 0.3, 0.0], dtype=F64).expand(n, 3),
        torch.tensor([0.3, 1.0, 1.0], dtype=F64).expand(n, 3),
    )
    cases["all_zero_weights"] = (frames[0], layout[0], torch.zeros(n, 3, dtype=F64))
    return cases


@pytest.mark.parametrize("case", list(degenerate_cases()))
@pytest.mark.parametrize("dt", [torch.float32, F64], ids=["float32", "float64"])
def test_degenerate_inputs_finite_forward_and_backward(case, dt):
    frames, layout, weights = (t.to(dt).clone().requires_grad_() for t in degenerate_cases()[case])
    u = solve_up(frames, layout, weights)
    assert torch.isfinite(u).all()
    assert abs(u.norm().item() - 1) < 1e-5
    target = torch.tensor([0.3, -0.9, 0.3], dtype=dt)
    (u * target).sum().backward()
    for t in (frames, layout, weights):
        assert torch.isfinite(t.grad).all(), case


def test_degenerate_results_are_minimisers():
    for name, (frames, layout, weights) in degenerate_cases().items():
        H, gv = normal_equations(frames, layout, weights)
        u, _ = solve_unit_norm_lstsq(H, gv)
        if name == "all_zero_weights":
            torch.testing.assert_close(u, torch.tensor(FALLBACK_UP, dtype=F64))
            continue
        _, ref_v = brute_force_minimum(H, gv)
        scale = H.trace().item() + gv.norm().item()
        assert objective(u, H, gv).item() <= ref_v + 1e-9 * scale, name


def test_hard_case_solution():
    # H = diag(1, 2, 2) with g = (0, 0.5, 0): lambda = 1, u = (+-sqrt(0.75), 0.5, 0)
    H = torch.diag(torch.tensor([1.0, 2.0, 2.0], dtype=F64))
    gv = torch.tensor([0.0, 0.5, 0.0], dtype=F64)
    u, lam = solve_unit_norm_lstsq(H, gv)
    assert lam.item() == pytest.approx(1.0, abs=1e-9)
    assert u[1].item() == pytest.approx(0.5, abs=1e-9)
    assert abs(u[0].item()) == pytest.approx(math.sqrt(0.75), abs=1e-9)


def test_all_zero_weights_fallback_has_zero_gradient():
    frames, layout, weights = (t.clone().requires_grad_() for t in degenerate_cases()["all_zero_weights"])
    u = solve_up(frames, layout, weights)
    torch.testing.assert_close(u, torch.tensor(FALLBACK_UP, dtype=F64))
    u.sum().backward()
    assert (frames.grad == 0).all() and (weights.grad == 0).all()


def test_the_torch_steps_of_other_devices_match_the_numpy_steps_of_the_cpu():
    """Off the CPU the forward runs in torch; on it, the same steps run in numpy (faster for 3x3
    problems). Both, on random, degenerate and empty problems in one batch."""
    from uprightnet.geometry.solver import _solve_arrays

    gen = torch.Generator().manual_seed(3)
    A = torch.randn(40, 6, 3, generator=gen, dtype=F64)
    H = A.transpose(-1, -2) @ A
    g = torch.randn(40, 3, generator=gen, dtype=F64)
    for frames, layout, weights in degenerate_cases().values():  # all_zero_weights comes last
        H_d, g_d = normal_equations(frames, layout, weights)
        H, g = torch.cat((H, H_d[None])), torch.cat((g, g_d[None]))
    tiny = torch.finfo(F64).tiny
    ours = _solve_arrays(torch, H, g, "secular", tiny)
    with np.errstate(all="ignore"):
        ref = _solve_arrays(np, H.numpy(), g.numpy(), "secular", tiny)
    for a, b in zip(ours, ref, strict=True):
        np.testing.assert_allclose(a.numpy(), np.asarray(b), rtol=1e-12, atol=1e-12)
    assert bool(ours[-1][-1]) and not bool(ours[-1][:40].any())  # the empty problem is told apart
    u, _ = solve_unit_norm_lstsq(H, g)  # the public path on the CPU
    torch.testing.assert_close(u, ours[1], rtol=0, atol=1e-12)


def test_a_solve_without_gradients_is_the_same_solve():
    """Where no gradient is wanted the solver skips autograd; the answer is the same."""
    from uprightnet.geometry.solver import solve_unit_norm_lstsq

    gen = torch.Generator().manual_seed(3)
    A = torch.randn(5, 3, 3, dtype=torch.float64, generator=gen)
    H = A @ A.transpose(-1, -2)
    g = torch.randn(5, 3, dtype=torch.float64, generator=gen)
    with torch.no_grad():
        u0, lam0 = solve_unit_norm_lstsq(H, g)
    H.requires_grad_(True)
    u1, lam1 = solve_unit_norm_lstsq(H, g)
    assert u1.requires_grad and not u0.requires_grad
    torch.testing.assert_close(u0, u1.detach(), rtol=0, atol=0)
    torch.testing.assert_close(lam0, lam1.detach(), rtol=0, atol=0)
    assert torch.allclose(torch.linalg.vector_norm(u0, dim=-1), torch.ones(5, dtype=torch.float64))


def test_the_numpy_solve_and_equations_are_the_tensor_ones():
    """The line fit's inner loop solves on numpy arrays: the same problems, the same answers
    (an empty problem included), and its equations are the same matrices."""
    from uprightnet.geometry.solver import (
        orthogonality_equations,
        solve_unit_norm_lstsq,
        solve_unit_norm_lstsq_numpy,
    )

    gen = torch.Generator().manual_seed(4)
    v = torch.randn(4, 30, 3, dtype=torch.float64, generator=gen)
    w = torch.rand(4, 30, dtype=torch.float64, generator=gen)
    w[3] = 0  # no data: the level camera
    H = orthogonality_equations(v, w)
    H_np = orthogonality_equations(v.numpy(), w.numpy())
    assert isinstance(H_np, np.ndarray)
    np.testing.assert_allclose(H_np, H.numpy(), rtol=1e-12, atol=1e-12)
    g = torch.randn(3, dtype=torch.float64, generator=gen)
    g = torch.stack([g, g * 0, g, g * 0])
    u, lam = solve_unit_norm_lstsq(H, g)
    u_np, lam_np = solve_unit_norm_lstsq_numpy(H_np, g.numpy())
    np.testing.assert_allclose(u_np, u.numpy(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(lam_np, lam.numpy(), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u_np[3], FALLBACK_UP)
    with pytest.raises(ValueError, match="H must have shape"):
        solve_unit_norm_lstsq_numpy(np.zeros((3, 2)), np.zeros(3))


def test_the_single_problem_path_gives_the_batched_numbers_bit_for_bit():
    """The line fit's one-problem solve (Python floats) is the vectorised solve, to the last bit,
    on random, rank-one, hard-case (``g`` orthogonal to the smallest eigenvector) and empty
    problems."""
    from uprightnet.geometry import solver as S

    rng = np.random.default_rng(0)
    for i in range(3000):
        A = rng.normal(size=(int(rng.integers(1, 8)), 3)) * rng.choice([1e-3, 1.0, 1e3])
        H = A.T @ A
        if i % 5 == 0:
            v = rng.normal(size=3)
            H = np.outer(v, v)
        g = rng.normal(size=3) * rng.choice([0.0, 1e-6, 1.0, 10.0])
        if i % 11 == 0:
            g = np.linalg.eigh(H)[1][:, 1] * rng.normal()
        if i % 17 == 0:
            H, g = np.zeros((3, 3)), np.zeros(3) if i % 2 else g
        with np.errstate(all="ignore"):
            one = S._solve_arrays(np, H, g, "secular", S.TINY)
            batched = S._solve_arrays(np, H[None], g[None], "secular", S.TINY)
        for a, b in zip(one, batched, strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b)[0])
