"""First-passage times, the RTD and the ADM fit (rotdisp.montecarlo.rtd) against known answers."""

import math

import numpy as np
import pytest
from helpers import serial_numba

from rotdisp import geometry, paper
from rotdisp.montecarlo import kernel, kiln, rtd, theory
from rotdisp.montecarlo.params import MonteCarloParams

#: the Kolmogorov distribution's 0.999 quantile: sup |F_N - F| < KS_999 / sqrt(N) fails 1 run in 1000
KS_999 = 1.95


def params(fill=0.26, mixing="perfect", sigma=0.0, particles=2000, seed=5, lengths=(1.0, 5.0, 20.0), **kw):
    return kiln.ResidenceParams(fill, 7.5, 28.0, mixing, sigma, particles, seed, lengths, 3.0, 300, **kw)


def half_fill_nomix_cdf(t, length, beta=7.5, gamma=28.0, radius=paper.RADIUS, rps=paper.RPS):
    """Exact CDF of the exit time at fill 0.5 without mixing and sigma = 0.

    A particle on the circle r = w (density 2 w / R^2) first avalanches at u tau, u ~ U(0, 1)
    independent of w, then every tau = 1 / (2 n) moves by 2 a w; it passes L at its m-th avalanche,
    m = ceil(L / (2 a w)), at (u + m - 1) tau. With t = (K + f) tau it is out by t iff m <= K, or
    m = K + 1 and u <= f.
    """
    a = geometry.tan_alpha(beta, gamma)
    tau = 1.0 / (2.0 * rps)
    x = np.asarray(t) / tau
    K = np.floor(x)
    f = x - K

    def above(k):  # P(w >= L / (2 a k)) = P(m <= k)
        with np.errstate(divide="ignore"):
            w = np.where(k > 0, length / (2.0 * a * np.maximum(k, 1e-300)), np.inf)
        return 1.0 - np.minimum(w / radius, 1.0) ** 2

    return above(K) + f * (above(K + 1.0) - above(K))


def test_exit_times_at_half_fill_without_mixing_follow_the_exact_distribution():
    n = 4000
    p = params(fill=0.5, mixing="none", particles=n, lengths=(0.3, 1.0))
    times = rtd.first_passage(p)
    for k, length in enumerate(p.lengths):
        # every particle with w > L / (2 a K_max) is out by t_max; the CDF counts those that are not
        t = np.sort(times[:, k])
        finite = t[np.isfinite(t)]
        empirical = np.arange(1, finite.size + 1) / n
        exact = half_fill_nomix_cdf(finite, length)
        gap = max(np.max(np.abs(empirical - exact)), np.max(np.abs(empirical - 1.0 / n - exact)))
        assert gap < KS_999 / math.sqrt(n), (length, gap)
        # and the particles not out by t_max are as many as the exact CDF says (binomial, 4 sd)
        out = half_fill_nomix_cdf(p.t_max, length)
        assert abs(finite.size / n - out) < 4.0 * math.sqrt(out * (1.0 - out) / n) + 1.0 / n


def test_the_same_seed_gives_the_same_histories_as_the_rmsd_kernel():
    """One particle: z(t_j) of the RMSD kernel is below L before the exit time and at or beyond L
    at the first output time after it (sigma > 0: steps may be negative, so this checks the draws)."""
    length, dt = 0.4, 0.01
    for seed in range(12):
        p = params(sigma=paper.SIGMA, particles=1, seed=seed, lengths=(length,))
        t_exit = rtd.first_passage(p)[0, 0]
        assert np.isfinite(t_exit)
        z = kernel.moments(MonteCarloParams(0.26, 7.5, 28.0, "perfect", paper.SIGMA, 1, seed, t_exit + 1.0, dt))[:, 0]
        t = np.arange(z.size) * dt
        assert np.all(z[t < t_exit - 1e-9] < length)
        assert z[np.searchsorted(t, t_exit - 1e-9)] >= length


def test_exit_times_are_bitwise_independent_of_the_thread_count():
    p = params(mixing="perfect", sigma=paper.SIGMA, particles=3000, lengths=(0.5, 2.0))
    ref = rtd.first_passage(p)
    with serial_numba():
        np.testing.assert_array_equal(rtd.first_passage(p), ref)
    assert not np.array_equal(
        rtd.first_passage(params(sigma=paper.SIGMA, particles=3000, seed=6, lengths=(0.5, 2.0))), ref
    )


def test_adm_fit_recovers_the_peclet_number_of_a_synthetic_rtd():
    """Inverse Gaussian exit times (the ADM's exact RTD) of known v and D_ax: the moment fit gives
    them back within 4 of its own standard errors, and adm_rtd is that density."""
    length, v = 5.0, 0.004
    rng = np.random.default_rng(7)
    for pe in (20.0, 2000.0):
        d_ax = v * length / pe
        mean, shape = length / v, length**2 / (2.0 * d_ax)  # inverse Gaussian mean and shape lambda
        times = rng.wald(mean, shape, size=20000)
        fit = rtd.adm_moments(times, length)
        assert fit["exited"] == 1.0
        assert abs(fit["peclet"] - pe) < 4.0 * fit["peclet_se"], (pe, fit["peclet"], fit["peclet_se"])
        assert abs(fit["d_ax"] - d_ax) < 4.0 * fit["d_ax_se"]
        assert abs(fit["mean"] - mean) < 4.0 * fit["mean_se"]
        assert fit["peclet_se"] < 0.05 * pe  # the errors are informative
        # adm_rtd is a density with mean L / v and variance 2 D L / v^3 (trapezoid on a fine grid)
        t = np.linspace(1e-6, 6.0 * mean, 400001)
        e = rtd.adm_rtd(t, length, v, d_ax)
        assert np.trapezoid(e, t) == pytest.approx(1.0, abs=1e-6)
        assert np.trapezoid(t * e, t) == pytest.approx(mean, rel=1e-6)
        assert np.trapezoid((t - mean) ** 2 * e, t) == pytest.approx(2.0 * d_ax * length / v**3, rel=1e-4)


def test_long_kilns_reach_the_renewal_reward_dispersion_and_the_bulk_velocity():
    """Perfect mixing: D_ax(L_k) -> D / 2 of theory and t_bar -> L_k / v as L_k grows. At 20 m the
    fit agrees within 4 standard errors; at 1 m and sigma = 0 the finite-kiln excess (about +12 %,
    7 standard errors at N = 8000) is beyond them (with sigma = 0.055 it is about +5 %)."""
    for sigma in (0.0, paper.SIGMA):
        ds = rtd.residence(params(sigma=sigma, particles=8000, lengths=(1.0, 20.0)))
        d_inf = theory.long_kiln_dispersion(0.26, 7.5, 28.0, sigma)
        assert float(ds.d_ax_renewal) == d_inf
        d, se = ds.d_ax.values, ds.d_ax_se.values
        assert abs(d[1] - d_inf) < 4.0 * se[1], (sigma, d, se, d_inf)
        if sigma == 0.0:
            assert abs(d[0] - d_inf) > 4.0 * se[0] and abs(d[0] - d_inf) > abs(d[1] - d_inf)
        # the mean: L / v plus an O(1) offset (the first avalanche comes within one period)
        period = 1.0 / theory.avalanche_rate(0.26)
        offset = ds.mean_residence.values - ds.plug_time.values
        assert np.all(np.abs(offset) < period + 4.0 * ds.mean_residence_se.values)
        np.testing.assert_allclose(ds.peclet.values, 2.0 * ds.mean_residence.values**2 / ds.residence_var.values)


def test_residence_dataset_layout_units_and_normalisation():
    ds = rtd.residence(params(mixing="none", fill=0.5, particles=1500))
    assert ds.attrs["model"] == "montecarlo_rtd" and ds.attrs["mixing"] == "none"
    for name in list(ds.variables):
        assert ds[name].attrs.get("units") and ds[name].attrs.get("long_name"), name
    assert ds.rtd.dims == ("kiln_length", "theta") and ds.sizes["theta"] == 300
    # the histogram's integral is the fraction out by theta_max; the run (and `exited`) goes on to
    # t_max = theta_max t_p of the longest kiln
    integral = ds.rtd.sum("theta").values * (3.0 / 300)
    assert integral[-1] == pytest.approx(ds.exited.values[-1], rel=1e-12)
    assert np.all(integral[:-1] <= ds.exited.values[:-1])
    assert np.all(ds.exited.values < 1.0)  # at fill 0.5 without mixing the particles near the axis stay
    assert math.isnan(float(ds.d_ax_renewal))


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(lengths=()), "lengths"),
        (dict(lengths=(5.0, 1.0)), "ascending"),
        (dict(lengths=(0.0,)), "lengths = 0.0 m is outside"),
        (dict(theta_max=1.0), "theta_max = 1.0"),
        (dict(theta_bins=0), "theta_bins = 0"),
        (dict(fill=0.7), "fill = 0.7"),
        (dict(beta=0.0), "beta = 0.0 degree is outside"),  # the horizontal drum: no transport, no exit
    ],
)
def test_bad_input_is_refused_naming_the_parameter(change, message):
    kw = dict(fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.0, particles=10, seed=1)
    kw.update(lengths=(1.0,), theta_max=3.0, theta_bins=10)
    kw.update(change)
    with pytest.raises(ValueError, match=message):
        kiln.ResidenceParams(**kw)


def test_residence_point_files_stack_into_the_cube_on_the_kiln_axes():
    from rotdisp import cube

    runs = []
    for fill in (0.26, 0.5):
        for mixing in ("perfect", "none"):
            p = kiln.ResidenceParams(fill, 7.5, 28.0, mixing, 0.0, 200, 3, (1.0, 5.0), 3.0, 30)
            runs.append((None, rtd.residence(p)))
    part = cube.gather(runs, "rtd")
    assert part.rtd_mc.dims == ("fill", "beta", "gamma", "mixing", "sigma", "kiln_length", "theta")
    assert part.peclet_mc.dims == part.d_ax_mc.dims == part.mean_residence_mc.dims
    assert part.peclet_mc.dims == ("fill", "beta", "gamma", "mixing", "sigma", "kiln_length")
    assert part.d_ax_renewal_mc.dims == ("fill", "beta", "gamma", "mixing", "sigma")
    for name in ("rtd_mc", "mean_residence_mc", "d_ax_mc", "peclet_mc", "kiln_length", "theta"):
        assert part[name].attrs["units"] and part[name].attrs["long_name"], name
    np.testing.assert_array_equal(part.peclet_mc.sel(fill=0.5, mixing="none").values.ravel(), runs[3][1].peclet.values)
    assert "dt_out_rtd" not in part.attrs and part.attrs["particles_rtd"] == 200
    # a file with other kilns is refused, naming the coordinate
    other = kiln.ResidenceParams(0.5, 7.5, 28.0, "none", 0.0, 200, 3, (1.0, 6.0), 3.0, 30)
    with pytest.raises(ValueError, match="different coordinate 'kiln_length'"):
        cube.gather([*runs[:3], (None, rtd.residence(other))], "rtd")
    # and one without its profiles breaks the contract
    with pytest.raises(ValueError, match="variable 'peclet' missing"):
        cube.gather([(None, runs[0][1].drop_vars("peclet"))], "rtd")


def test_a_time_in_the_layer_moves_the_exit_to_the_crossing_on_the_way_through_it():
    """Fill 0.5 without mixing, sigma 0: every particle keeps its w, avalanches first at t1 (its start,
    kernel.initial_position), then every tau + t0 (tau = 1 / (2 n), t0 the time in the layer) by
    dz = 2 a w, and crosses L on the m-th avalanche, m = ceil(L / dz), a fraction (L - (m - 1) dz) / dz
    of the way through the layer: t_exit = t1 + (m - 1)(tau + t0) + t0 (L - (m - 1) dz) / dz."""
    from rotdisp.montecarlo.rng import stream

    t0, length, n = 0.7, 0.3, 300
    p = params(fill=0.5, mixing="none", particles=n, lengths=(length,), transit_t0=t0)
    times = rtd.first_passage(p)[:, 0]
    R, omega, a = p.radius, 2.0 * math.pi * p.rps, geometry.tan_alpha(7.5, 28.0)
    tau = 1.0 / (2.0 * p.rps)
    W = geometry.half_chord(geometry.depth_from_fill(0.5, R), R)
    expected = np.full(n, np.inf)
    for i in range(n):
        _, w, t1, _ = kernel.initial_position(np.uint64(stream(p.seed, i)), R, 0.0, W, omega)
        dz = 2.0 * a * w
        m = math.ceil(length / dz)
        t = t1 + (m - 1) * (tau + t0) + t0 * (length - (m - 1) * dz) / dz
        expected[i] = t if t1 + (m - 1) * (tau + t0) <= p.t_max else np.inf
    assert np.isfinite(times).sum() > n // 2
    np.testing.assert_allclose(times, expected, rtol=1e-12)
    # without the layer time the same histories exit at their avalanche's start (t0 = 0 exactly)
    plain = rtd.first_passage(params(fill=0.5, mixing="none", particles=n, lengths=(length,)))[:, 0]
    assert np.all(times[np.isfinite(times)] > plain[np.isfinite(times)])


def test_a_step_width_moves_the_exit_to_the_crossing_within_the_step():
    """A step made at a uniform rate over ``step_width`` w about the middle of a constant t_s = t0 crosses L
    a share f = (L - z_before) / dz of the way: t_exit(w) = t_m + t0 / 2 + w (f - 1/2), linear in w with a
    slope f - 1/2 in [-1/2, 1/2] per particle; at w = t0 it is the passage through the layer of the test
    above (the same motion, to rounding)."""
    t0, length, n = 0.7, 0.3, 300
    base = dict(fill=0.5, mixing="none", particles=n, lengths=(length,), transit_t0=t0)
    layer = rtd.first_passage(params(**base))[:, 0]
    by_width = [rtd.first_passage(params(**base, step_width=w))[:, 0] for w in (0.2, 0.45, t0)]
    np.testing.assert_allclose(by_width[2], layer, rtol=1e-12)
    out = np.isfinite(layer)
    assert out.sum() > n // 2 and np.all(np.isfinite(by_width[0]) == out)
    t02, t045, t07 = (x[out] for x in by_width)
    slope_a, slope_b = (t045 - t02) / 0.25, (t07 - t045) / 0.25
    np.testing.assert_allclose(slope_a, slope_b, atol=1e-9)
    assert np.all(np.abs(slope_a) <= 0.5 + 1e-9) and np.ptp(slope_a) > 0.5


def test_partial_mixing_at_p_1_and_0_are_perfect_and_none_and_bad_mixing_options_are_refused():
    for p_mix, same in ((1.0, "perfect"), (0.0, "none")):
        partial = rtd.first_passage(params(mixing="partial", mixing_p=p_mix, sigma=paper.SIGMA, particles=500))
        np.testing.assert_array_equal(partial, rtd.first_passage(params(mixing=same, sigma=paper.SIGMA, particles=500)))
    # the Monte Carlo's own validation of the mixing options (one home for the ranges)
    for kw, message in (
        (dict(mixing="perfect", mixing_p=0.5), "mixing_p = 0.5 is out of range: allowed only with mixing partial"),
        (dict(mixing="partial"), "mixing_p = None is out of range: mixing partial needs it"),
        (dict(mixing="partial", mixing_p=1.5), "mixing_p"),
        (dict(mixing="tabulated"), "landing_table = None"),
        (dict(transit_t0=-2e6), "transit_t0"),
    ):
        with pytest.raises(ValueError, match=message):
            params(**kw)
