"""The Monte Carlo's stationary start (start = "stationary", rotdisp.montecarlo.landing): the landing
chain's stationary law, the start's distribution, and a run that is stationary from t = 0."""

import math

import numpy as np
import pytest
import xarray as xr
from numba import njit

from rotdisp import geometry
from rotdisp.montecarlo import MonteCarloParams, simulate
from rotdisp.montecarlo.kernel import arc_half_angle, stationary_position
from rotdisp.montecarlo.landing import landing_cdf, start_table, stationary_law, uniform_centres
from rotdisp.montecarlo.rng import stream


@njit
def draw_starts(n, seed, d, W, omega, weights):
    """(w1, t1, T(w1)) of particles 0 .. n - 1, each from its own stream, as the kernel draws them."""
    out = np.empty((n, 3))
    for i in range(n):
        _, w, t1, period = stationary_position(stream(seed, i), d, W, omega, weights)
        out[i] = w, t1, period
    return out


BINS = 20
FILL, BETA, GAMMA, RPS, R = 0.26, 7.5, 28.0, 1 / 12, 0.05


def memory_table():
    """A chain with memory that never lands below w/W = 0.3 (as a DEM's cycles: docs/validation.md)."""
    x = uniform_centres(BINS)
    f = np.exp(-((x[None, :] - x[:, None]) ** 2) / (2 * 0.15**2)) * (x[None, :] >= 0.3)
    return f / f.sum(axis=1, keepdims=True) * BINS


def write_table(tmp_path, f):
    x = uniform_centres(BINS)
    ds = xr.Dataset(
        {"landing_density": (("w1_frac", "w2_frac"), f)}, coords={"w1_frac": x, "w2_frac": x}
    )  # fmt: skip
    path = tmp_path / "table.nc"
    ds.to_netcdf(path)
    return str(path)


def bed():
    h = geometry.depth_from_fill(FILL, R)
    return R - h, geometry.half_chord(h, R)


def test_the_stationary_law_is_the_chains_and_unique():
    # two bins: from 0 stay with 0.9, from 1 go to 0 with 0.3: pi = (0.75, 0.25)
    cdf = landing_cdf(np.array([[0.9, 0.1], [0.3, 0.7]]) * 2)
    np.testing.assert_allclose(stationary_law(cdf), [0.75, 0.25], rtol=1e-12)
    # the table above: pi P = pi, no weight where the chain never lands
    cdf = landing_cdf(memory_table())
    pi = stationary_law(cdf)
    np.testing.assert_allclose(pi @ np.diff(cdf, axis=1), pi, atol=1e-12)
    assert pi[:6].max() == 0.0 and pi.sum() == pytest.approx(1.0)
    # no mixing at all (w2 in the bin of w1): every law is stationary, so none is the start
    with pytest.raises(ValueError, match=r"20 stationary laws .* use start = bed"):
        stationary_law(landing_cdf(np.eye(BINS) * BINS), "t.nc")


def test_the_start_has_the_density_pi_times_the_arc_time_and_a_uniform_phase():
    """40000 starts against the law pi_k T(w) (bin probabilities by quadrature); each bin's count within
    5 binomial standard deviations (a deterministic draw: fixed streams), the phase t1 / T(w1) uniform
    to 5 standard errors of its mean (1 / sqrt(12 n))."""
    d, W = bed()
    omega = 2 * math.pi * RPS
    cdf = landing_cdf(memory_table())
    weights = start_table(cdf, d, W)
    n = 40_000
    w, t1, period = draw_starts(n, 7, d, W, omega, weights).T
    np.testing.assert_allclose(period, 2 * np.arctan2(w, d) / omega, rtol=1e-12)
    w1, phase = w / W, t1 / period
    pi = stationary_law(cdf)
    fine = (np.arange(BINS * 200) + 0.5) / (BINS * 200)
    arc = np.arctan2(fine * W, d).reshape(BINS, 200).mean(axis=1)
    p = pi * arc / np.sum(pi * arc)
    counts = np.histogram(w1, bins=BINS, range=(0, 1))[0]
    assert np.all(np.abs(counts - n * p) <= 5 * np.sqrt(n * p * (1 - p)) + 1e-9), (counts, n * p)
    assert abs(phase.mean() - 0.5) < 5 / math.sqrt(12 * n) and phase.min() >= 0.0 and phase.max() < 1.0


def test_a_stationary_start_gives_a_constant_avalanche_rate_from_t_0(tmp_path):
    """In the stationary state of a renewal process the mean number of events by t is t / mu, mu the
    mean cycle (here the arc T(w) of the landing point, instantaneous avalanches), exactly and at every
    t. 20000 particles: the count per particle by 24 s (about five cycles) has a standard deviation
    below 1, so the mean's standard error is below 1/sqrt(20000); tolerance 5 of them. The start
    uniform over the bed is not stationary for this chain (its particles near the surface centre make
    short cycles first) and misses t / mu by more than that."""
    table = write_table(tmp_path, memory_table())
    d, W = bed()
    omega = 2 * math.pi * RPS
    pi = stationary_law(landing_cdf(memory_table()))
    fine = (np.arange(BINS * 200) + 0.5) / (BINS * 200)
    mean_arc = np.array([arc_half_angle(x * W, d) for x in fine]).reshape(BINS, 200).mean(axis=1)
    mu = float(np.sum(pi * 2 * mean_arc / omega))
    n = 20_000
    runs = {
        start: simulate(FILL, BETA, GAMMA, "tabulated", 0.0, n, 3, 24.0, 0.12, R, RPS, landing_table=table, start=start)
        for start in ("stationary", "bed")
    }
    t = runs["bed"].t.values
    tol = 5 / math.sqrt(n)
    assert np.max(np.abs(runs["stationary"].avalanches.values - t / mu)) < tol
    assert np.max(np.abs(runs["bed"].avalanches.values - t / mu)) > tol


def test_the_stationary_start_is_only_for_a_tabulated_landing(tmp_path):
    base = dict(fill=FILL, beta=BETA, gamma=GAMMA, sigma=0.0, particles=10, seed=1, t_end=1.0, dt_out=0.5)
    with pytest.raises(ValueError, match="start = 'stationary' is out of range: allowed only with mixing tabulated"):
        MonteCarloParams(mixing="perfect", start="stationary", **base)
    with pytest.raises(ValueError, match="start"):
        MonteCarloParams(mixing="perfect", start="warm", **base)
    p = MonteCarloParams(
        mixing="tabulated", landing_table=write_table(tmp_path, memory_table()), start="stationary", **base
    )
    assert p.start == "stationary"
