"""Neighbour list: identical to brute force (periodic z), overflow reported, O(N) build."""

import numpy as np

from rotdisp.dem.neighbour import brute_force_pairs, build, pairs_of


def random_spheres(n: int, seed: int, length: float = 0.012):
    rng = np.random.default_rng(seed)
    pos = np.empty((n, 3))
    pos[:, 0] = rng.uniform(-0.01, 0.01, n)
    pos[:, 1] = rng.uniform(-0.02, 0.005, n)
    pos[:, 2] = rng.uniform(0.0, length, n)
    pos[: n // 10, 2] = rng.uniform(0.0, 3e-4, n // 10)  # crowd both sides of the boundary
    pos[n // 10 : n // 5, 2] = rng.uniform(length - 3e-4, length, n // 10)
    radius = rng.uniform(1.425e-3, 1.575e-3, n)
    return pos, radius, length


def test_neighbour_list_equals_brute_force():
    """Half list == O(N^2) reference pair set, with the minimum image along z, for two seeds."""
    for seed in (0, 1):
        pos, radius, length = random_spheres(600, seed)
        nbr = np.zeros((600, 64), np.int32)
        nn = np.zeros(600, np.int32)
        need = build(pos, radius, 3e-4, length, nbr, nn)
        assert need <= 64
        got = pairs_of(nbr, nn)
        ref = brute_force_pairs(pos, radius, 3e-4, length)
        assert len(ref) > 600  # dense enough to matter, pairs across z = 0 included
        assert any(abs(pos[i, 2] - pos[j, 2]) > length / 2 for i, j in ref)
        assert got == ref


def test_overflow_is_reported():
    """A row capacity below the need returns the need (> capacity) instead of failing silently."""
    pos, radius, length = random_spheres(600, 2)
    nbr = np.zeros((600, 64), np.int32)
    nn = np.zeros(600, np.int32)
    need = build(pos, radius, 3e-4, length, nbr, nn)
    small = np.zeros((600, need - 1), np.int32)
    assert build(pos, radius, 3e-4, length, small, nn) == need > small.shape[1]
