"""The mixing models partial and tabulated and the time in the flowing layer (rotdisp.montecarlo):
perfect and none unchanged value for value, the closed forms at fill 0.5, the landing table.

Golden values: tests/data/mc_golden_5d02026.json holds the kernel's power sums (as float.hex) of
eight runs (fill 0.3 and 0.5, perfect and none, sigma 0 and 0.055, 500 particles, seed 7, t_end
30 s, dt_out 1.5 s) computed by ``rotdisp.montecarlo.kernel.moments`` at commit 5d02026 (before
these models), with that commit's package on PYTHONPATH.

Statistical tolerance (as in tests/test_mc_model.py): an estimate is compared with its exact value
within Z = 5 of the run's own sampling standard errors (rmsd_se = sqrt((mu4 - rmsd^2) / N),
mean_dz_se = sqrt(rmsd / N)); one value fails by chance with probability 5.7e-7, a test of M
values below M * 5.7e-7. Where a table's binning biases the model against the one it stands
for, the bias is computed and shown to be far below that tolerance.
"""

import dataclasses
import json
import math
from pathlib import Path

import numba
import numpy as np
import pytest
import xarray as xr
from helpers import (
    MC_GOOD,
    PAPER,
    TAU,
    Z,
    assert_within,
    diagonal_table,
    perfect_table,
    run_mc as run,
    serial_numba,
    write_table,
)

from rotdisp import geometry, montecarlo as mc
from rotdisp.montecarlo import kernel, landing, reference, theory
from rotdisp.montecarlo.rng import stream

GOLDEN = Path(__file__).parent / "data" / "mc_golden_5d02026.json"
N = 100_000


# ------------------------------------------------------------------ perfect and none unchanged


def golden_cases():
    return json.loads(GOLDEN.read_text())["cases"]


@pytest.mark.usefixtures("one_thread")
@pytest.mark.parametrize(
    "case", golden_cases(), ids=lambda c: f"{c['params']['mixing']}-{c['params']['fill']}-{c['params']['sigma']}"
)
def test_perfect_and_none_are_the_numbers_of_before_and_partial_p1_p0_are_them(case):
    """Bitwise the golden power sums; partial with p = 1 draws exactly perfect's numbers and with
    p = 0 none's (one uniform decides and draws: u < p, w2 = W sqrt(u / p))."""
    p = mc.MonteCarloParams(**case["params"])
    want = np.array([[float.fromhex(x) for x in row] for row in case["sums"]])
    np.testing.assert_array_equal(kernel.moments(p), want)
    as_partial = dataclasses.replace(p, mixing="partial", mixing_p=1.0 if p.mixing == "perfect" else 0.0)
    np.testing.assert_array_equal(kernel.moments(as_partial), want)
    zero_layer = dataclasses.replace(p, transit_t0=0.0, transit_slope=0.0)
    np.testing.assert_array_equal(kernel.moments(zero_layer), want)


# ------------------------------------------------------------------ closed forms at fill 0.5


@pytest.mark.parametrize("sigma", [0.0, mc.SIGMA_PAPER])
@pytest.mark.parametrize("p_mix", [0.15, 0.6])
def test_partial_mixing_half_fill_closed_form(p_mix, sigma):
    """Fill 0.5, partial mixing: RMSD at 240 times over 10 half-periods equals the exact expectation."""
    ds = run(mixing="partial", mixing_p=p_mix, sigma=sigma, seed=71)
    t = ds.t.values[1:]
    exact = theory.half_fill_rmsd(t, **PAPER, mixing="partial", sigma=sigma, mixing_p=p_mix)
    assert_within(ds.rmsd.values[1:], ds.rmsd_se.values[1:], exact)


@pytest.mark.parametrize("mixing, p_mix", [("partial", 0.4), ("perfect", None), ("none", None)])
def test_constant_layer_time_half_fill_closed_form(mixing, p_mix):
    """Fill 0.5 and a constant time t_s = 1.7 s in the layer: every cycle is tau + t_s, the count
    law P(m >= k) = clip((t - t_s/2 - (k - 1)(tau + t_s)) / tau, 0, 1); RMSD and mean exact."""
    ds = run(mixing=mixing, mixing_p=p_mix, sigma=mc.SIGMA_PAPER, seed=72, transit_t0=1.7)
    moved = ds.t.values > 0.85  # nothing moves before the middle of the first passage, t_s / 2
    assert np.all(ds.rmsd.values[~moved] == 0.0) and np.all(ds.mean_dz.values[~moved] == 0.0)
    t = ds.t.values[moved]
    exact = theory.half_fill_rmsd(t, **PAPER, mixing=mixing, sigma=mc.SIGMA_PAPER, mixing_p=p_mix, transit_t0=1.7)
    assert_within(ds.rmsd.values[moved], ds.rmsd_se.values[moved], exact)
    mean = theory.half_fill_mean(t, **PAPER, transit_t0=1.7)
    assert_within(ds.mean_dz.values[moved], ds.mean_dz_se.values[moved], mean)


@pytest.mark.parametrize("mixing, p_mix", [("partial", 0.4), ("perfect", None), ("none", None)])
def test_a_cycle_shorter_than_its_arc_half_fill_closed_form(mixing, p_mix):
    """Fill 0.5 and a constant t_s = -1.5 s (the DEM's cycles: a thick layer takes a particle out of
    rigid rotation before its circle reaches the surface): every cycle is tau - 1.5 s; a step booked
    before t = 0 is not counted, and the exact count law (theory._counted_survival) gives RMSD and
    mean. Against the t_s >= 0 law (which counts that step) the run fails: the test tells them apart."""
    ds = run(mixing=mixing, mixing_p=p_mix, sigma=mc.SIGMA_PAPER, seed=74, transit_t0=-1.5)
    t = ds.t.values[1:]
    exact = theory.half_fill_rmsd(t, **PAPER, mixing=mixing, sigma=mc.SIGMA_PAPER, mixing_p=p_mix, transit_t0=-1.5)
    assert_within(ds.rmsd.values[1:], ds.rmsd_se.values[1:], exact)
    mean = theory.half_fill_mean(t, **PAPER, transit_t0=-1.5)
    assert_within(ds.mean_dz.values[1:], ds.mean_dz_se.values[1:], mean)
    assert ds.mean_dz.values[0] == 0.0 and ds.rmsd.values[0] == 0.0  # z(0) is after any skipped step
    k = np.arange(1, 40, dtype=float)  # the same cycles, every first step counted (what the skip corrects)
    counted = np.clip((t[:, None] + 0.75 - (k - 1.0) * (TAU - 1.5)) / TAU, 0.0, 1.0).sum(axis=1)
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(
            ds.mean_dz.values[1:], ds.mean_dz_se.values[1:], 4.0 * 0.05 / 3.0 * counted * geometry.tan_alpha(**PAPER)
        )


@pytest.mark.parametrize("mixing, p_mix", [("partial", 0.4), ("perfect", None), ("none", None)])
def test_the_step_line_half_fill_closed_form(mixing, p_mix):
    """Fill 0.5, the step c0 + c1 (w1 + w2) + sigma (w1 + w2) xi of a DEM's cycles (c0 = 7.5 mm, c1 = 0.28,
    sigma 0.077) and t_s = 1.7 s: the offset shifts every step alike, so Var S_m keeps c1 and the mean step
    is c0 + 4 c1 R / 3 (theory.half_fill_rmsd); RMSD and mean exact. Eq. 7 (c0 = 0, c1 = tan alpha) fails."""
    line = dict(step_offset=0.0075, step_slope=0.28)
    ds = run(mixing=mixing, mixing_p=p_mix, sigma=0.077, seed=75, transit_t0=1.7, **line)
    moved = ds.t.values > 0.85
    t = ds.t.values[moved]
    kw = dict(mixing=mixing, mixing_p=p_mix, sigma=0.077, transit_t0=1.7)
    assert_within(ds.rmsd.values[moved], ds.rmsd_se.values[moved], theory.half_fill_rmsd(t, **PAPER, **kw, **line))
    mean = theory.half_fill_mean(t, **PAPER, transit_t0=1.7, **line)
    assert_within(ds.mean_dz.values[moved], ds.mean_dz_se.values[moved], mean)
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(ds.rmsd.values[moved], ds.rmsd_se.values[moved], theory.half_fill_rmsd(t, **PAPER, **kw))


@pytest.mark.parametrize("mixing, p_mix", [("partial", 0.4), ("perfect", None)])
def test_a_noisy_layer_time_half_fill_closed_form(mixing, p_mix):
    """Fill 0.5, t_s = 3 s + 0.5 s eta: the k-th step is booked at a normal of sd 0.5 sqrt(k - 3/4) s about its
    noiseless time, which smooths the count law (theory._noisy_survival; t0 = 6 noise: a step out of order
    or before t = 0 has probability < 1e-9). RMSD and mean exact; the noiseless law fails after a few cycles."""
    kw = dict(mixing=mixing, mixing_p=p_mix, sigma=mc.SIGMA_PAPER, transit_t0=3.0)
    ds = run(**kw, seed=76, transit_noise=0.5, t_end=90.0)
    moved = ds.t.values >= 2.0  # the first steps come from t0 / 2 - a few 0.25 s on
    t, rmsd, rmsd_se = ds.t.values[moved], ds.rmsd.values[moved], ds.rmsd_se.values[moved]
    assert_within(rmsd, rmsd_se, theory.half_fill_rmsd(t, **PAPER, **kw, transit_noise=0.5))
    mean = theory.half_fill_mean(t, **PAPER, transit_t0=3.0, transit_noise=0.5)
    assert_within(ds.mean_dz.values[moved], ds.mean_dz_se.values[moved], mean)
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(rmsd, rmsd_se, theory.half_fill_rmsd(t, **PAPER, **kw))


@pytest.mark.parametrize("mixing, p_mix", [("partial", 0.4), ("perfect", None), ("none", None)])
def test_a_step_made_over_a_time_half_fill_closed_form(mixing, p_mix):
    """Fill 0.5, t_s = 2 s and each step made at a uniform rate over 1.65 s about the middle of t_s (the
    DEM's rise): booked at every output time it covers, its RMSD and mean are the quadrature over the
    start's phase of theory.half_fill_ramp. The step made at once (the same run without the width) fails."""
    kw = dict(mixing=mixing, mixing_p=p_mix, sigma=0.077, transit_t0=2.0, step_offset=0.0075, step_slope=0.28)
    ds = run(**kw, seed=77, step_width=1.65, dt_out=0.12)
    moved = ds.t.values > 0.2  # the first steps start at t0 / 2 - 1.65 / 2 = 0.175 s
    t, rmsd, rmsd_se = ds.t.values[moved], ds.rmsd.values[moved], ds.rmsd_se.values[moved]
    assert np.all(ds.rmsd.values[~moved] == 0.0)
    assert_within(rmsd, rmsd_se, theory.half_fill_rmsd(t, **PAPER, **kw, step_width=1.65))
    mean = theory.half_fill_mean(t, **PAPER, transit_t0=2.0, step_offset=0.0075, step_slope=0.28, step_width=1.65)
    assert_within(ds.mean_dz.values[moved], ds.mean_dz_se.values[moved], mean)
    at_once = run(**kw, seed=77, dt_out=0.12)
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(rmsd, rmsd_se, at_once.rmsd.values[moved])
    # the avalanches are counted at the middle of their steps, as without a width
    np.testing.assert_allclose(ds.avalanches.values, at_once.avalanches.values, atol=3e-3)


def test_the_step_line_and_a_coupled_noisy_layer_time_agree_with_the_numpy_reference():
    """No closed form for a layer time coupled to the collisional step (kappa): at fill 0.26 with partial
    mixing, the step line and t_s = 0.5 s + 13 s/m L + 44 s/m sigma L xi + 0.4 s eta (a DEM's cycles), the
    kernel and the independent numpy event loop agree within Z sqrt(se1^2 + se2^2); without kappa and the
    noise they do not."""
    p = mc.MonteCarloParams(
        0.26, 7.5, 28.0, "partial", 0.077, 50_000, 78, 60.0, 1.0, mixing_p=0.3, transit_t0=0.5,
        transit_slope=13.0, transit_kappa=44.0, transit_noise=0.4, step_offset=0.0075, step_slope=0.28,
    )  # fmt: skip
    a = mc.summarise(kernel.moments(p), p.particles)
    b = mc.summarise(reference.power_sums_numpy(p), p.particles)
    for name in ("rmsd", "mean_dz"):
        se = np.hypot(a[f"{name}_se"], b[f"{name}_se"])[1:]
        assert_within(a[name][1:] - b[name][1:], se, 0.0)
    c = mc.summarise(kernel.moments(dataclasses.replace(p, transit_kappa=0.0, transit_noise=0.0)), p.particles)
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(a["rmsd"][1:] - c["rmsd"][1:], np.hypot(a["rmsd_se"], c["rmsd_se"])[1:], 0.0)


def renewal_velocity(cdf, p):
    """v = E[dz] / E[t_s + T(w2)] over a cycle drawn by the landing chain's stationary law pi (w uniform within
    a bin, so E[w1 + w2] = 2 pi . w_mid; T averaged over each bin by a midpoint rule of 200 nodes; E[xi] = 0),
    the mean velocity of a stationary run."""
    n = cdf.shape[0]
    W = geometry.half_chord(p.depth, p.radius)
    pi = landing.stationary_law(cdf)
    chord = 2.0 * float(pi @ ((np.arange(n) + 0.5) / n * W))
    nodes = (np.arange(n)[:, None] + (np.arange(200) + 0.5) / 200) / n * W
    arc = float(pi @ (2.0 * np.arctan2(nodes, p.radius - p.depth) / (2.0 * math.pi * p.rps)).mean(axis=1))
    c0, c1, _ = p.step
    return (c0 + c1 * chord) / (p.transit_t0 + p.transit_slope * chord + arc)


def test_the_renewal_start_is_stationary_from_t_0(tmp_path):
    """start renewal: a particle anywhere in a cycle drawn by its length, the layer included, so the run is
    stationary at once: <z(t)> = v t and the avalanche count t / E[cycle] from t = 0 on (a stationary marked
    point process), with a noisy, coupled layer time and a step width. The stationary start (nobody in the
    layer at t = 0) lags by about t_s / 2 and fails."""
    table = write_table(tmp_path / "t.nc", perfect_table(20) * 0.5 + diagonal_table(20) * 0.5)
    p = mc.MonteCarloParams(
        0.3, 7.5, 28.0, "tabulated", 0.077, 100_000, 79, 12.0, 0.12, landing_table=table, transit_t0=2.0,
        transit_slope=5.0, transit_kappa=20.0, transit_noise=0.2, step_offset=0.005, step_slope=0.28,
        step_width=1.0, start="renewal",
    )  # fmt: skip
    ds = mc.simulate(**dataclasses.asdict(p))
    v = renewal_velocity(landing.read_landing_cdf(table), p)
    t = ds.t.values[1:]
    assert_within(ds.mean_dz.values[1:], ds.mean_dz_se.values[1:], v * t)
    stationary = mc.simulate(**{**dataclasses.asdict(p), "start": "stationary"})
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(stationary.mean_dz.values[1:], np.hypot(stationary.mean_dz_se, ds.mean_dz_se)[1:], v * t)


@pytest.mark.parametrize("fill", [0.5, 0.3])
def test_a_cycle_shorter_than_its_arc_agrees_with_the_numpy_reference(fill):
    """Partial mixing with t_s = -1 s + 10 s/m (w1 + w2) < 0 on every chord (no closed form: the count
    depends on the landing points; at fill 0.3 the floor -min(T(w1), T(w2)) / 2 binds near the
    surface's centre): the kernel and the numpy event loop agree within Z sqrt(se1^2 + se2^2), the
    first steps before t = 0 skipped in both."""
    p = mc.MonteCarloParams(
        fill, 7.5, 28.0, "partial", mc.SIGMA_PAPER, 50_000, 77, 40.0, 0.5,
        mixing_p=0.3, transit_t0=-1.0, transit_slope=10.0,
    )  # fmt: skip
    a = mc.summarise(kernel.moments(p), p.particles)
    b = mc.summarise(reference.power_sums_numpy(p), p.particles)
    for name in ("rmsd", "mean_dz"):
        se = np.hypot(a[f"{name}_se"], b[f"{name}_se"])[1:]
        assert_within(a[name][1:] - b[name][1:], se, 0.0)


def test_layer_time_growing_with_the_span_without_mixing_half_fill():
    """Fill 0.5, no mixing, t_s = 0.4 s + 25 s/m (w1 + w2): each particle keeps w and its cycle
    tau + t_s(w); the exact RMSD and mean (a quadrature over w, theory.half_fill_rmsd)."""
    kw = dict(transit_t0=0.4, transit_slope=25.0)
    ds = run(mixing="none", sigma=mc.SIGMA_PAPER, seed=73, **kw)
    moved = ds.t.values >= 1.0  # the first passages (t_s >= 0.4 s, booked at their middle) are rare before
    t = ds.t.values[moved]
    exact = theory.half_fill_rmsd(t, **PAPER, mixing="none", sigma=mc.SIGMA_PAPER, **kw)
    assert_within(ds.rmsd.values[moved], ds.rmsd_se.values[moved], exact)
    assert_within(ds.mean_dz.values[moved], ds.mean_dz_se.values[moved], theory.half_fill_mean(t, **PAPER, **kw))
    # and it is not the constant-time answer at the mean t_s (the test can tell them apart)
    mean_ts = 0.4 + 25.0 * 2 * (2 * 0.05 / 3)
    wrong = theory.half_fill_rmsd(t, **PAPER, mixing="none", sigma=mc.SIGMA_PAPER, transit_t0=mean_ts)
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(ds.rmsd.values[moved], ds.rmsd_se.values[moved], wrong)


def test_layer_time_falling_with_the_span_without_mixing_half_fill():
    """A negative slope, as the DEM measures (long passages run near the fast surface): t_s = 1 s -
    5 s/m (w1 + w2) stays > 0 over w1 + w2 <= 2 R at fill 0.5; the exact quadrature again."""
    kw = dict(transit_t0=1.0, transit_slope=-5.0)
    ds = run(mixing="none", sigma=mc.SIGMA_PAPER, seed=79, **kw)
    moved = ds.t.values >= 1.5
    t = ds.t.values[moved]
    exact = theory.half_fill_rmsd(t, **PAPER, mixing="none", sigma=mc.SIGMA_PAPER, **kw)
    assert_within(ds.rmsd.values[moved], ds.rmsd_se.values[moved], exact)
    assert_within(ds.mean_dz.values[moved], ds.mean_dz_se.values[moved], theory.half_fill_mean(t, **PAPER, **kw))


def test_the_closed_forms_reduce_to_perfect_and_none_and_grow_at_their_rate():
    """p = 1 and p = 0 of the partial closed form are the perfect and no-mixing ones; at long
    times it grows at D = [4 a^2 v (1 + q) / p + sigma^2 (...)] / (tau + t_s)."""
    t = np.linspace(0.0, 20 * TAU, 801)
    for mixing, p in (("perfect", 1.0), ("none", 0.0)):
        want = theory.half_fill_rmsd(t, **PAPER, mixing=mixing, sigma=0.055)
        got = theory.half_fill_rmsd(t, **PAPER, mixing="partial", mixing_p=p, sigma=0.055)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-22)
    t1, t2 = 4000 * TAU, 8000 * TAU  # integer numbers of cycles of tau + 0 (no layer time)
    r1, r2 = theory.half_fill_rmsd(np.array([t1, t2]), **PAPER, mixing="partial", mixing_p=0.3, sigma=0.055)
    D = theory.half_fill_partial_slope(**PAPER, mixing_p=0.3, sigma=0.055)
    assert (r2 - r1) / (t2 - t1) == pytest.approx(D, rel=1e-9)


def test_partial_mixing_with_a_layer_time_agrees_with_the_numpy_reference_at_fill_026():
    """No closed form at fill 0.26 with partial mixing and t_s growing with the span: the kernel
    and the independent numpy event loop (other RNG) agree within Z sqrt(se1^2 + se2^2)."""
    p = mc.MonteCarloParams(
        0.26,
        7.5,
        28.0,
        "partial",
        mc.SIGMA_PAPER,
        50_000,
        76,
        60.0,
        1.0,
        mixing_p=0.3,
        transit_t0=0.5,
        transit_slope=20.0,
    )
    a = mc.summarise(kernel.moments(p), p.particles)
    b = mc.summarise(reference.power_sums_numpy(p), p.particles)
    for name in ("rmsd", "mean_dz"):
        se = np.hypot(a[f"{name}_se"], b[f"{name}_se"])[1:]
        assert_within(a[name][1:] - b[name][1:], se, 0.0)
    # the layer time changes the answer well beyond that tolerance
    c = mc.summarise(kernel.moments(dataclasses.replace(p, transit_t0=0.0, transit_slope=0.0)), p.particles)
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(a["rmsd"][1:] - c["rmsd"][1:], np.hypot(a["rmsd_se"], c["rmsd_se"])[1:], 0.0)


# ------------------------------------------------------------------ tabulated


def test_a_table_of_eq9_reproduces_perfect_mixing(tmp_path):
    """Fill 0.5, a 200 x 200 table of Eq. 9 (2 x at the bin centres): the perfect-mixing closed
    form. Binning bias: E[x] of the binned density is 2/3 - 1/(6 n^2), E[x^2] 1/2 - 1/(4 n^2)
    (n = 200: 6e-6 relative), below 1e-4 of the 5-se tolerance."""
    table = write_table(tmp_path / "eq9.nc", perfect_table(200))
    ds = run(mixing="tabulated", landing_table=table, sigma=mc.SIGMA_PAPER, seed=74)
    t = ds.t.values[1:]
    exact = theory.half_fill_rmsd(t, **PAPER, mixing="perfect", sigma=mc.SIGMA_PAPER)
    assert_within(ds.rmsd.values[1:], ds.rmsd_se.values[1:], exact)
    assert "landing_table_sha256" in ds.attrs and ds.attrs["landing_table"] == table


def test_a_diagonal_table_reproduces_no_mixing(tmp_path):
    """Fill 0.5, a 200 x 200 diagonal table (w2 redrawn uniformly within w1's bin): the no-mixing
    closed form. Bias: the within-bin variance (W / n)^2 / 12 against Var w = W^2 / 18, 4e-5
    relative at n = 200, far below the 5-se tolerance (~1e-2 here)."""
    table = write_table(tmp_path / "diag.nc", diagonal_table(200))
    ds = run(mixing="tabulated", landing_table=table, seed=75)
    t = ds.t.values[1:]
    assert_within(ds.rmsd.values[1:], ds.rmsd_se.values[1:], theory.half_fill_rmsd(t, **PAPER, mixing="none"))


@numba.njit
def _draws(seed, w1, W, cdf, n):
    s = stream(seed, 0)
    out = np.empty(n)
    for i in range(n):
        s, out[i] = kernel.tabulated_landing(s, w1, W, cdf)
    return out


def test_the_inverse_cdf_draws_the_table_exactly():
    """20 x 20 tables (the DEM's): a diagonal row lands in w1's own bin only; a row's bin
    frequencies are its probabilities within 5 binomial standard errors sqrt(P (1 - P) / n); a
    zero-probability bin is never drawn; within a bin the draws are uniform (mean at the centre)."""
    W = 0.04
    diag = landing.landing_cdf(diagonal_table(20))
    for k in (0, 7, 19):
        w1 = W * (k + 0.3) / 20
        x = _draws(5, w1, W, diag, 20_000) / W
        assert np.all(np.floor(x * 20) == k)
        assert abs(x.mean() - (k + 0.5) / 20) <= Z * (1 / 20) / math.sqrt(12 * 20_000)
    f = perfect_table(20)
    f[3, :5] = 0.0
    f[3] /= f[3].sum() / 20
    cdf = landing.landing_cdf(f)
    n = 200_000
    x = _draws(6, W * 3.5 / 20, W, cdf, n) / W
    counts = np.bincount(np.minimum((x * 20).astype(int), 19), minlength=20)
    P = f[3] / 20
    assert np.all(counts[:5] == 0)
    assert np.all(np.abs(counts / n - P) <= Z * np.sqrt(P * (1 - P) / n) + 1e-12)


def test_rows_without_data_take_the_nearest_row_and_bad_tables_are_refused(tmp_path):
    f = perfect_table(20)
    f[:3] = np.nan
    f[10] = np.nan
    cdf = landing.landing_cdf(f)
    np.testing.assert_array_equal(cdf[0], cdf[3])
    np.testing.assert_array_equal(cdf[10], cdf[9])  # equally near 9 and 11: the lower
    assert np.all(cdf[:, 0] == 0.0) and np.all(cdf[:, -1] == 1.0) and np.all(np.diff(cdf, axis=1) >= 0)
    bad = perfect_table(20)
    bad[2, 4] = -1.0
    with pytest.raises(ValueError, match=r"landing_density\[2, 4\] = -1.0 is out of range"):
        landing.landing_cdf(bad)
    with pytest.raises(ValueError, match="no row with data"):
        landing.landing_cdf(np.full((20, 20), np.nan))
    with pytest.raises(ValueError, match="row 0 integrates to 2"):
        landing.landing_cdf(2 * perfect_table(20))
    with pytest.raises(ValueError, match="w2_frac is not the centres"):
        landing.read_landing_cdf(write_table(tmp_path / "edges.nc", perfect_table(20), x2=np.linspace(0, 1, 20)))
    other = tmp_path / "other.nc"
    xr.Dataset({"rmsd": ("t", np.zeros(3))}).to_netcdf(other)
    with pytest.raises(ValueError, match=r"variable 'landing_density' missing"):
        mc.simulate(0.5, 7.5, 28.0, "tabulated", 0.0, 10, 1, 1.0, 0.5, landing_table=str(other))


def test_new_models_are_bitwise_independent_of_the_thread_count(tmp_path):
    table = write_table(tmp_path / "t.nc", perfect_table(20) * 0.5 + diagonal_table(20) * 0.5)
    p = mc.MonteCarloParams(
        0.3, 7.5, 28.0, "tabulated", 0.055, 3000, 3, 30.0, 0.5, landing_table=table, transit_t0=0.3, transit_slope=5.0
    )
    q = dataclasses.replace(p, mixing="partial", mixing_p=0.35, landing_table=None)
    for params in (p, q):
        ref = kernel.moments(params)
        with serial_numba():
            np.testing.assert_array_equal(kernel.moments(params), ref)


GOOD = {**MC_GOOD, "mixing": "partial", "mixing_p": 0.5}


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(mixing_p=1.5), r"^mixing_p = 1.5 is out of range: allowed None .* or \[0, 1\]"),
        (dict(mixing_p=-0.1), r"^mixing_p = -0.1 is out of range"),
        (dict(mixing_p=None), r"^mixing_p = None is out of range: mixing partial needs it"),
        (dict(mixing="perfect"), r"^mixing_p = 0.5 is out of range: allowed only with mixing partial"),
        (dict(mixing="tabulated", mixing_p=None), r"^landing_table = None is out of range: mixing tabulated needs it"),
        (
            dict(mixing="tabulated", mixing_p=None, landing_table="/no/such.nc"),
            r"^landing_table = '/no/such.nc' is not a file",
        ),
        (dict(transit_t0=-2e6), r"^transit_t0 = -2000000.0 is out of range: allowed \[-1e\+06, 1e\+06\] \[s\]"),
        (dict(transit_slope=float("nan")), r"^transit_slope = nan is not finite"),
        (dict(transit_noise=-0.1), r"^transit_noise = -0.1 is out of range: allowed \[0, 1e\+06\] \[s\]"),
        (dict(step_width=float("inf")), r"^step_width = inf is not finite"),
        (dict(step_width=-1.0), r"^step_width = -1.0 is out of range"),
        (dict(transit_kappa=2e6), r"^transit_kappa = 2000000.0 is out of range"),
        (dict(step_offset=-2e6), r"^step_offset = -2000000.0 is out of range: allowed \[-1e\+06, 1e\+06\] \[m\]"),
        (dict(step_slope=float("nan")), r"^step_slope = nan is not finite"),
        (dict(start="renewal"), r"^start = 'renewal' is out of range: allowed only with mixing tabulated"),
        (dict(start="warm"), r"^start = 'warm' is not a choice: allowed one of bed, stationary, renewal"),
    ],
)
def test_bad_mixing_and_layer_inputs_are_refused_with_their_name(change, message):
    with pytest.raises(ValueError, match=message):
        mc.MonteCarloParams(**{**GOOD, **change})
