"""The event-driven Monte Carlo model against exact results (rotdisp.montecarlo.theory) and its invariants.

Statistical tolerance: every comparison of a Monte Carlo estimate with an exact value uses the
run's own sampling standard error (rmsd_se = sqrt((mu4 - rmsd^2) / N), mean_dz_se =
sqrt(rmsd / N), estimated from the N particles) and a bound of Z = 5 standard errors per
compared value. For a Gaussian estimator one value fails by chance with probability 5.7e-7, so
a test comparing M values fails by chance with probability below M * 5.7e-7 (< 2e-4 here).
"""

import math

import numba
import numpy as np
import pytest
from helpers import MC_GOOD, MC_PARTICLES as N, PAPER, TAU, Z, assert_within, run_mc as run, serial_numba

from rotdisp import geometry, montecarlo as mc
from rotdisp.montecarlo import kernel, reference, theory


@pytest.mark.parametrize("mixing", ["perfect", "none"])
@pytest.mark.parametrize("sigma", [0.0, mc.SIGMA_PAPER])
def test_half_fill_closed_form(mixing, sigma):
    """Fill 0.5: RMSD(t) at 240 times over 10 half-periods equals the exact expectation."""
    ds = run(mixing=mixing, sigma=sigma, seed=11)
    t = ds.t.values[1:]
    exact = theory.half_fill_rmsd(t, **PAPER, mixing=mixing, sigma=sigma)
    assert_within(ds.rmsd.values[1:], ds.rmsd_se.values[1:], exact)
    # the avalanche count m is K or K + 1 (Bernoulli with p = f), mean t / tau
    f = np.mod(t / TAU, 1.0)
    inside = (f > 0.01) & (f < 0.99)
    assert_within(
        ds.avalanches.values[1:][inside], np.sqrt(f * (1 - f) / N)[inside], t[inside] * theory.avalanche_rate(0.5)
    )


@pytest.mark.parametrize("fill", [0.26, 0.5])
@pytest.mark.parametrize("mixing", ["perfect", "none"])
def test_mean_displacement_is_bulk_velocity_times_t(fill, mixing):
    """The initial state is stationary in the cross-section, so <z(t)> = v t at every t (theory)."""
    ds = run(fill=fill, mixing=mixing, sigma=mc.SIGMA_PAPER, seed=12, t_end=120.0, dt_out=0.5)
    v = theory.bulk_velocity(fill, **PAPER)
    assert_within(ds.mean_dz.values[1:], ds.mean_dz_se.values[1:], v * ds.t.values[1:])


def test_collisional_and_geometric_parts_add():
    """Fill 0.26: RMSD(beta, sigma) = RMSD(beta, 0) + RMSD(beta = 0, sigma), the last purely collisional.

    The collisional step sigma (w1 + w2) xi has zero mean and is independent of the geometry, so the
    cross term vanishes; three independent runs, tolerance Z sqrt(se1^2 + se2^2 + se3^2).
    """
    kw = dict(fill=0.26, t_end=60.0, dt_out=1.0)
    both = run(sigma=mc.SIGMA_PAPER, seed=21, **kw)
    geo = run(sigma=0.0, seed=22, **kw)
    col = run(sigma=mc.SIGMA_PAPER, seed=23, beta=0.0, **kw)
    assert float(abs(col.mean_dz).max()) < Z * float(col.mean_dz_se.max())  # horizontal: no drift
    se = np.sqrt(both.rmsd_se**2 + geo.rmsd_se**2 + col.rmsd_se**2)[1:]
    assert_within(both.rmsd[1:], se, (geo.rmsd + col.rmsd)[1:])


@pytest.mark.parametrize("fill", [0.26, 0.5])
def test_perfect_mixing_grows_linearly_at_long_times(fill):
    """Perfect mixing: the RMSD slope between 600 s and 1200 s equals the renewal-reward rate D.

    Tolerance Z (se(600) + se(1200)) / 600 s, a bound on the standard error of the difference
    whatever the correlation of the two estimates.
    """
    ds = run(fill=fill, sigma=mc.SIGMA_PAPER, seed=31, t_end=1200.0, dt_out=600.0)
    r, se = ds.rmsd.values, ds.rmsd_se.values
    slope = (r[2] - r[1]) / 600.0
    D = theory.perfect_mixing_slope(fill, **PAPER, sigma=mc.SIGMA_PAPER)
    assert abs(slope - D) <= Z * (se[1] + se[2]) / 600.0


def test_perfect_mixing_half_fill_oscillates_about_a_line():
    """Fill 0.5, perfect mixing: the minima at t = k tau lie on a line of slope 2 a^2 R^2 / 9 per tau,
    and half-way between two minima RMSD exceeds their mean by (4 a R / 3)^2 / 4 (undamped).

    Standard errors of linear combinations sum(c_k y_k) are bounded by sum(|c_k| se_k) whatever the
    correlations, so the tolerances are Z times those sums.
    """
    ds = run(seed=32, t_end=20 * TAU, dt_out=TAU / 2)
    a, R = geometry.tan_alpha(**PAPER), 0.05
    r, se = ds.rmsd.values, ds.rmsd_se.values
    k = np.arange(1, 21)
    minima, se_min = r[2::2], se[2::2]
    weights = (k - k.mean()) / np.sum((k - k.mean()) ** 2)  # least-squares slope = sum(weights * y)
    slope = np.sum(weights * minima)
    assert abs(slope - 2 * a * a * R * R / 9) <= Z * np.sum(np.abs(weights) * se_min)
    halfway, se_half = r[3::2], se[3::2]  # t = (k + 1/2) tau, k = 1..19
    excess = halfway - 0.5 * (minima[:-1] + minima[1:])
    assert_within(excess, se_half + 0.5 * (se_min[:-1] + se_min[1:]), (4 * a * R / 3) ** 2 / 4)


@pytest.mark.parametrize("fill", [0.26, 0.5])
def test_no_mixing_grows_quadratically(fill):
    """No mixing: RMSD(t) = c2 t^2 + E[(2 a w)^2 f (1 - f)], f = frac(t / T(w)) (theory), so
    |RMSD - c2 t^2| <= (a W)^2 + Z se at every t; checked at 10 times up to 1200 s."""
    ds = run(fill=fill, mixing="none", seed=41, t_end=1200.0, dt_out=120.0)
    c2 = theory.no_mixing_curvature(fill, **PAPER)
    a = geometry.tan_alpha(**PAPER)
    W = geometry.half_chord(geometry.depth_from_fill(fill, 0.05), 0.05)
    t, r, se = ds.t.values[1:], ds.rmsd.values[1:], ds.rmsd_se.values[1:]
    assert np.all(np.abs(r - c2 * t * t) <= (a * W) ** 2 + Z * se)
    assert r[-1] / r[4] == pytest.approx(4.0, rel=0.02)  # doubling t from 600 s quadruples RMSD


def test_scaling_eq12_same_seed_is_exact():
    """Eq. 12: RMSD / (tan^2 alpha R^2) is a function of t n only. With the same seed the random
    numbers are the same, so the scaled curves agree to round-off (rtol 1e-8)."""
    curves = []
    for beta, gamma, R, n in [(7.5, 28.0, 0.05, 1 / 12), (2.5, 32.0, 0.1, 1 / 8), (10.0, 24.0, 0.02, 1 / 24)]:
        ds = run(
            fill=0.26, seed=51, beta=beta, gamma=gamma, radius=R, rps=n, t_end=10 / n, dt_out=0.05 / n, particles=20_000
        )
        np.testing.assert_allclose(ds.tn.values, np.arange(201) * 0.05, rtol=1e-12)
        curves.append(ds.rmsd.values / (geometry.tan_alpha(beta, gamma) * R) ** 2)
    np.testing.assert_allclose(curves[1], curves[0], rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(curves[2], curves[0], rtol=1e-8, atol=1e-14)


def test_scaling_eq12_independent_seeds():
    """Eq. 12 with independent seeds: scaled curves agree within Z sqrt(se1^2 + se2^2)."""
    out = []
    for beta, gamma, R, n, seed in [(7.5, 28.0, 0.05, 1 / 12, 52), (5.0, 32.0, 0.08, 1 / 8, 53)]:
        ds = run(fill=0.26, seed=seed, beta=beta, gamma=gamma, radius=R, rps=n, t_end=10 / n, dt_out=0.1 / n)
        k = (geometry.tan_alpha(beta, gamma) * R) ** 2
        out.append((ds.rmsd.values[1:] / k, ds.rmsd_se.values[1:] / k))
    (r1, s1), (r2, s2) = out
    assert_within(r1 - r2, np.hypot(s1, s2), 0.0)


def test_numpy_reference_agrees():
    """The plain numpy event loop (independent RNG) gives the same statistics as the numba kernel."""
    p = mc.MonteCarloParams(0.26, 7.5, 28.0, "perfect", mc.SIGMA_PAPER, N, 61, 60.0, 1.0)
    a = mc.summarise(kernel.moments(p), N)
    b = mc.summarise(reference.power_sums_numpy(p), N)
    assert_within(a["rmsd"][1:] - b["rmsd"][1:], np.hypot(a["rmsd_se"], b["rmsd_se"])[1:], 0.0)
    assert_within(a["mean_dz"][1:] - b["mean_dz"][1:], np.hypot(a["mean_dz_se"], b["mean_dz_se"])[1:], 0.0)


def test_reproducible_for_any_thread_count():
    p = mc.MonteCarloParams(0.26, 7.5, 28.0, "perfect", mc.SIGMA_PAPER, 5000, 3, 30.0, 0.5)
    ref = kernel.moments(p)
    with serial_numba():
        np.testing.assert_array_equal(kernel.moments(p), ref)
    np.testing.assert_array_equal(kernel.moments(p), ref)
    other = kernel.moments(mc.MonteCarloParams(0.26, 7.5, 28.0, "perfect", mc.SIGMA_PAPER, 5000, 4, 30.0, 0.5))
    assert not np.array_equal(other, ref)


def test_dataset_layout_units_and_provenance():
    args = {**MC_GOOD, "particles": 1000, "t_end": 120.0, "dt_out": 0.12}
    ds = mc.simulate(**args)
    assert ds.sizes["t"] == 1001 and ds.t.values[-1] == pytest.approx(120.0)
    np.testing.assert_allclose(ds.tn.values, ds.t.values / 12.0)
    for name in ["t", "tn", "rmsd", "mean_dz", "rmsd_se", "mean_dz_se"]:
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert ds.rmsd.attrs["units"] == "m2" and ds.mean_dz.attrs["units"] == "m" and ds.t.attrs["units"] == "s"
    assert ds.rmsd.values[0] == 0.0 and ds.mean_dz.values[0] == 0.0
    assert np.all(np.isfinite(ds.rmsd.values)) and np.all(ds.rmsd.values[1:] > 0)
    for key, value in {**args, "radius": 0.05}.items():
        assert ds.attrs[key] == value, key
    assert ds.attrs["tan_alpha"] == pytest.approx(geometry.tan_alpha(7.5, 28.0))
    assert ds.attrs["rotdisp_version"] and ds.attrs["Conventions"].startswith("CF")


@pytest.mark.parametrize(
    "key, value",
    [
        ("fill", 0.0),
        ("fill", 0.6),
        ("fill", -0.2),
        ("gamma", 7.5),
        ("gamma", 5.0),
        ("beta", -1.0),
        ("mixing", "some"),
        ("sigma", -0.01),
        ("sigma", float("inf")),
        ("particles", 0),
        ("particles", 2.5),
        ("seed", -1),
        ("t_end", 0.0),
        ("dt_out", 0.0),
        ("dt_out", 2.0),
        ("radius", 0.0),
        ("rps", -1 / 12),
    ],
)
def test_bad_input_is_refused_with_its_name(key, value):
    with pytest.raises(ValueError, match=rf"^{key}\b"):
        mc.MonteCarloParams(**{**MC_GOOD, key: value})
    with pytest.raises(ValueError, match=rf"^{key}\b"):
        mc.simulate(**{**MC_GOOD, key: value})


def test_the_tolerance_can_fail():
    """The Z-bound comparison rejects a wrong model: the fill-0.5 closed form for gamma = 27 degree
    instead of 28 (tan alpha 4 % larger) is rejected by the same run and tolerance."""
    ds = run(seed=11)
    wrong = theory.half_fill_rmsd(ds.t.values[1:], beta=7.5, gamma=27.0, mixing="perfect")
    with pytest.raises(AssertionError, match="z-score"):
        assert_within(ds.rmsd.values[1:], ds.rmsd_se.values[1:], wrong)


def test_arc_half_angle_is_atan2():
    """The kernel's atan2 replacement agrees with numpy's arctan2 to 3e-16 over 1e6 points spanning
    many decades of w / d, and gives pi/2 at w = d = 0."""
    rng = np.random.default_rng(3)
    w = rng.random(1_000_000) * np.exp(rng.normal(0.0, 4.0, 1_000_000))
    d = rng.random(1_000_000)
    w[:4], d[:4] = [0.0, 0.0, 1.0, 2.0], [0.0, 1.0, 0.0, 2.0]
    got = _arc_half_angles(w, d)
    want = np.arctan2(w, d)
    want[0] = math.pi / 2
    assert np.max(np.abs(got - want)) <= 3e-16


@numba.njit
def _arc_half_angles(w, d):
    out = np.empty(w.size)
    for i in range(w.size):
        out[i] = kernel.arc_half_angle(w[i], d[i])
    return out
