"""Per-particle random streams (rotdisp.montecarlo.rng).

Statistical checks use fixed seeds and bounds at the 1e-4 level or stricter, so they are
deterministic and fail only if the generator is wrong.
"""

import math

import numpy as np
import pytest
from scipy import stats

from rotdisp.montecarlo import rng

N = 200_000
KS_CRIT = 1.95 / math.sqrt(N)  # Kolmogorov-Smirnov critical value at alpha = 0.001 (asymptotic)


def test_uniform_is_uniform():
    u = rng.uniforms(7, 0, N)
    assert u.min() >= 0.0 and u.max() < 1.0
    assert stats.kstest(u, "uniform").statistic < KS_CRIT


def test_normal_is_normal():
    x = rng.normals(7, 3, N)
    assert stats.kstest(x, "norm").statistic < KS_CRIT
    se = 1 / math.sqrt(N)
    assert abs(x.mean()) < 5 * se
    assert abs(x.var() - 1) < 5 * math.sqrt(2) * se
    # the tail beyond the ziggurat's base layer comes from the tail algorithm: its frequency is right
    p = 2 * stats.norm.sf(rng.ZIG_R)
    assert abs(np.mean(np.abs(x) > rng.ZIG_R) - p) < 5 * math.sqrt(p / N)


def test_ziggurat_table_closes():
    """Every layer of the ziggurat has area v and the top layer ends at the mode (x = 0)."""
    x = rng._ZX
    f = np.exp(-0.5 * x**2)
    areas = x[1:-2] * (f[2:-1] - f[1:-2])
    np.testing.assert_allclose(areas, rng.ZIG_V, rtol=1e-9)
    assert x[-2] * (1.0 - f[-2]) == pytest.approx(rng.ZIG_V, rel=1e-8)


def test_streams_reproducible_and_independent():
    np.testing.assert_array_equal(rng.uniforms(5, 11, 100), rng.uniforms(5, 11, 100))
    a, b, c = rng.uniforms(5, 11, N), rng.uniforms(5, 12, N), rng.uniforms(6, 11, N)
    bound = 5 / math.sqrt(N)
    assert abs(np.corrcoef(a, b)[0, 1]) < bound  # neighbouring particles
    assert abs(np.corrcoef(a, c)[0, 1]) < bound  # neighbouring seeds
    assert abs(np.corrcoef(a[:-1], a[1:])[0, 1]) < bound  # serial correlation
