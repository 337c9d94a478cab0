"""Calibration of sigma on the horizontal drum and the matched Monte Carlo (rotdisp.sweep.calibrate)."""

import math

import numpy as np
import pytest
from helpers import CAL_MC as MC, POINT_DT as DT, dem_point, unit_curve

from rotdisp import cube
from rotdisp.montecarlo import simulate
from rotdisp.sweep import calibrate


def test_the_monte_carlo_rmsd_on_a_horizontal_drum_is_exactly_proportional_to_sigma_squared():
    """tan alpha = 0: Delta z = (w1 + w2) sigma xi, so with one seed RMSD(sigma) = sigma^2 RMSD(1) to rounding."""
    p, unit = unit_curve()
    other = simulate(**{**p.__dict__, "sigma": 0.055})
    np.testing.assert_allclose(other["rmsd"].values, 0.055**2 * unit["rmsd"].values, rtol=1e-12, atol=0)
    assert unit["rmsd"].values[-1] > 0


def test_sigma_is_recovered_exactly_from_a_synthetic_rmsd_with_known_sigma():
    """The DEM's curves are sigma_k^2 u(t) of the very unit curve the calibration runs: the fit returns
    sqrt of their mean-curve factor to rounding, and its error is the spread of the per-segment fits."""
    _, unit = unit_curve()
    u = unit["rmsd"].values
    s_k = np.array([0.050, 0.058, 0.057]) ** 2
    dem = dem_point(s_k.mean() * u, [s * u for s in s_k])
    cal = calibrate.calibration(dem, **MC)
    assert float(cal["sigma"]) == pytest.approx(math.sqrt(s_k.mean()), rel=1e-12)
    err = s_k.std(ddof=1) / math.sqrt(3) / (2 * math.sqrt(s_k.mean()))
    assert float(cal["sigma_err"]) == pytest.approx(err, rel=1e-10)
    np.testing.assert_array_equal(cal["rmsd_unit"].values, u)
    assert cal.attrs["mc_fill"] == 0.24 and cal.attrs["fill"] == 0.26
    assert cube.CONTRACTS["cal"].problems(cal) == []


def test_the_fit_window_and_bad_inputs():
    _, unit = unit_curve()
    u = unit["rmsd"].values
    g = 0.055**2 * u
    g[7:] = 1.0  # outside a 3 s window: must not matter
    fit = calibrate.fit_sigma(dem_point(g, [g, g]), unit, t_max=3.0)
    assert fit["sigma"] == pytest.approx(0.055, rel=1e-12) and fit["t_max"] == 3.0
    with pytest.raises(ValueError, match="beta"):
        calibrate.calibration(dem_point(g, [g, g], beta=7.5), **MC)
    with pytest.raises(ValueError, match="no collisional"):
        calibrate.fit_sigma(dem_point(-g, [g, g]), unit)


def test_the_matched_monte_carlo_runs_at_the_measured_gamma_and_fill_and_the_calibrated_sigma():
    _, unit = unit_curve()
    u = unit["rmsd"].values
    cal = calibrate.calibration(dem_point(0.04**2 * u, [0.04**2 * u] * 2), **MC)
    dem = dem_point(u, [u, u], beta=7.5, gamma=29.0, fill_measured=0.23)
    out = calibrate.matched(dem, cal, "none", t_end=6.0, **MC)
    assert cube.CONTRACTS["mc_matched"].check(out) == dict(fill=0.26, beta=7.5, mixing="none", length=0.012)
    assert (out.attrs["mc_fill"], out.attrs["mc_gamma"], out.attrs["mixing"]) == (0.23, 29.0, "none")
    assert out.attrs["mc_sigma"] == pytest.approx(0.04, rel=1e-12)
    seed = cube.point_seed(9, dict(fill=0.26, beta=7.5, length=0.012, mixing="none"))
    direct = simulate(
        fill=0.23,
        beta=7.5,
        gamma=29.0,
        mixing="none",
        sigma=float(cal["sigma"]),
        particles=2000,
        seed=seed,
        t_end=6.0,
        dt_out=DT,
    )
    np.testing.assert_array_equal(out["rmsd"].values, direct["rmsd"].values)
    with pytest.raises(ValueError, match="length"):
        calibrate.matched(dem_point(u, [u, u], beta=7.5, length=0.021), cal, "none", t_end=6.0, **MC)
