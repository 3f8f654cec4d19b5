"""RANSAC's pairs drawn without torch (:func:`uprightnet.lines.fit.length_weighted_draws`) are
the pairs ``torch.multinomial`` drew for the same seed."""

from __future__ import annotations

import numpy as np
import torch

from uprightnet.lines.fit import length_weighted_draws


def test_the_draws_are_torchs():
    rng = np.random.default_rng(0)
    for _ in range(300):
        n, count, seed = int(rng.integers(2, 900)), int(rng.integers(2, 400)), int(rng.integers(0, 2**31))
        lengths = rng.exponential(30.0, n) * (rng.random(n) > 0.05) + 1e-3
        p = lengths / lengths.sum()
        gen = torch.Generator().manual_seed(seed)
        pt = torch.from_numpy(p).float()
        want = [torch.multinomial(pt, count, replacement=True, generator=gen).numpy() for _ in range(2)]
        got = length_weighted_draws(p, count, seed)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


def test_the_draws_follow_the_weights():
    p = np.array([0.0, 0.7, 0.0, 0.3])
    i, j = length_weighted_draws(p, 20000, 5)
    assert set(np.unique(np.concatenate([i, j]))) == {1, 3}
    assert abs((i == 1).mean() - 0.7) < 0.02
