"""The ripple period of RMSD(t) (rotdisp.cube.oscillation) on curves whose period is known exactly.

At fill 0.5 every particle of the Monte Carlo cycles in tau + t_s with tau = 1 / (2 n) = 6 s, so
the exact curves of theory.half_fill_rmsd ripple with that period; the estimator's bias on them
over a 20 s window was measured at <= 2.0 % (module docstring), so the tolerance is 2.5 %; a cycle
3 % longer must still read longer (issue 18's goal is a 3 % agreement)."""

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from rotdisp.cube.oscillation import PERIOD_RANGE, oscillation_period, rmsd_periods, trend
from rotdisp.montecarlo import theory

RPS = 1.0 / 12.0
T = np.arange(0.0, 20.17, 0.12)  # the default DEM window and frame interval
TAU = 0.5 / RPS


def curve(mixing, t0, t=T):
    return theory.half_fill_rmsd(t, 7.5, 28.0, mixing, 0.055, transit_t0=t0)


@pytest.mark.parametrize("mixing", ["perfect", "none"])
@pytest.mark.parametrize("t0", [0.0, 0.7, 1.5])
def test_the_cycle_of_the_exact_half_fill_curves_is_found(mixing, t0):
    assert oscillation_period(T, curve(mixing, t0), RPS) == pytest.approx(TAU + t0, rel=0.025)


def test_a_three_percent_longer_cycle_is_told_apart():
    """The goal's measure: a cycle 3 % longer (t_s = 0.18 s) reads 1.5-4.5 % longer."""
    p0 = oscillation_period(T, curve("perfect", 0.0), RPS)
    p1 = oscillation_period(T, curve("perfect", 0.03 * TAU), RPS)
    assert 0.015 < p1 / p0 - 1.0 < 0.045


def test_the_default_runs_dem_curve_reads_its_ripple_not_twice_it():
    """The default run's fill-0.26 DEM curve (tests/data, its source inside): maxima at t n = 0.22,
    0.65, 1.09 and 1.52 by eye, 0.43 revolutions = 5.2 s apart. A fit with harmonics read 10.5 s."""
    data = json.loads((Path(__file__).parent / "data" / "dem_rmsd_fill026_2026-12-17.json").read_text())
    assert oscillation_period(data["t"], data["rmsd"], data["rps"]) == pytest.approx(5.2, rel=0.04)


def test_a_sine_on_a_quadratic_trend():
    y = 3.0 * T + 0.05 * T**2 + 0.4 * np.sin(2 * np.pi * T / 5.5 + 0.3)
    assert oscillation_period(T, y, RPS) == pytest.approx(5.5, rel=1e-3)


def test_the_trend_under_the_ripple_is_recovered_and_its_curvature_has_its_sign():
    """A quadratic plus a sine of the given period is in the model: its trend comes back to rounding
    (a NaN point is skipped). On the exact fill-0.5 curves over the default's 20 s window, no mixing
    grows far faster than linearly about its ripple (the paper's Fig. 5b: c2 T / c1 = 10.2 here),
    perfect mixing nearly linearly (Fig. 3b: 0.39, the ballistic start and the cusps of its
    ripple)."""
    y = 1.0 + 3.0 * T - 0.05 * T**2 + 0.4 * np.sin(2 * np.pi * T / 5.5 + 0.3)
    y[7] = np.nan
    assert trend(T, y, 5.5) == pytest.approx((1.0, 3.0, -0.05), rel=1e-9)
    _, slope, c2 = trend(T, curve("none", 0.0), TAU)
    assert c2 * T[-1] > 5.0 * slope
    _, slope, c2 = trend(T, curve("perfect", 0.0), TAU)
    assert 0.0 < c2 * T[-1] < 1.0 * slope


def test_too_short_a_window_or_too_few_points_is_nan():
    shortest = PERIOD_RANGE[0] / RPS
    t = np.linspace(0.0, 1.2 * shortest, 50)
    assert np.isnan(oscillation_period(t, np.sin(t), RPS))
    assert np.isnan(oscillation_period(T[:9], curve("perfect", 0.0, T[:9]), RPS))


def test_rmsd_periods_on_the_dem_axes():
    """A cube whose 'DEM' is the exact curve with t_s = 0.7 s and whose matched Monte Carlo has
    none: the ratio reads tau / (tau + 0.7) within the estimator's 2 %; the Monte Carlo's curve is
    cut to the DEM's window (beyond it the DEM is NaN)."""
    t = np.arange(0.0, 40.0, 0.12)
    dem = np.where(t <= 20.2, curve("perfect", 0.7, t), np.nan)
    matched = np.stack([curve("none", 0.0, t), curve("perfect", 0.0, t)])
    cube = xr.Dataset(
        {
            "rmsd_dem": (("fill", "beta", "length", "t"), dem[None, None, None]),
            "rmsd_mc_matched": (("fill", "beta", "mixing", "length", "t"), matched[None, None, :, None]),
        },
        coords={"fill": [0.5], "beta": [7.5], "length": [0.012], "mixing": ["none", "perfect"], "t": t},
        attrs={"rps_dem": RPS},
    )
    out = rmsd_periods(cube)
    sel = dict(fill=0.5, beta=7.5, length=0.012)
    assert float(out["period_dem"].sel(sel)) == pytest.approx(TAU + 0.7, rel=0.02)
    assert float(out["period_ratio_mc_perfect"].sel(sel)) == pytest.approx(TAU / (TAU + 0.7), rel=0.03)
    assert "period_mc_measured" not in out
    assert out["period_dem"].attrs["units"] == "s" and out["period_ratio_mc_none"].attrs["units"] == "1"
    with pytest.raises(ValueError, match="no rmsd_dem"):
        rmsd_periods(cube.drop_vars("rmsd_dem"))
