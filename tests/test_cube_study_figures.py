"""The study's figures (rotdisp.cube.study_figures) and the kiln's (rotdisp.cube.kiln_figures) on small cubes."""

import math

import numpy as np
import pytest
import xarray as xr
from synthetic import synthetic_cube

from rotdisp import cube
from rotdisp.cube import kiln_figures, study_figures
from rotdisp.montecarlo import kiln, rtd, simulate


def test_oscillation_amplitude_of_a_line_is_zero_and_of_a_sine_its_rms():
    t = np.linspace(0.0, 120.0, 1001)
    assert study_figures.oscillation_amplitude(3e-6 * t + 1e-6, t) == pytest.approx(0.0, abs=1e-12)
    # 20 whole periods: the fitted line is the trend (to O(1 / periods)); the residual's RMS is A / sqrt(2)
    amp, slope = 1e-5, 1e-6
    y = slope * t + amp * np.sin(2.0 * math.pi * t / 6.0)
    expected = amp / math.sqrt(2.0) / (slope * 120.0)
    assert study_figures.oscillation_amplitude(y, t) == pytest.approx(expected, rel=0.02)
    assert math.isnan(study_figures.oscillation_amplitude([np.nan] * 5, np.arange(5.0)))


def test_fill_dependence_draws_three_panels_and_needs_the_dem():
    c = synthetic_cube()
    fig = study_figures.fill_dependence(c, beta=7.5)
    assert len(fig.axes) == 3
    assert len(fig.axes[0].containers) == 1  # sigma_cal with its error bars, one length
    with pytest.raises(ValueError, match="'sigma_cal' is not in the cube"):
        study_figures.fill_dependence(c.drop_vars("sigma_cal"), beta=7.5)


@pytest.fixture(scope="module")
def kiln_cube():
    grid = dict(fill=[0.26, 0.5], beta=[7.5], gamma=[28.0], mixing=["perfect", "none"], sigma=[0.0, 0.055])
    points = cube.grid_points(grid)
    mc = [(p, simulate(**p, particles=200, seed=cube.point_seed(5, p), t_end=6.0, dt_out=0.5)) for p in points]
    res = [
        (
            p,
            rtd.residence(
                kiln.ResidenceParams(
                    **p, particles=300, seed=cube.point_seed(5, p), lengths=(0.3, 1.0), theta_max=3.0, theta_bins=300
                )
            ),
        )
        for p in points
    ]
    return cube.combine({"mc": cube.gather(mc, "mc"), "rtd": cube.gather(res, "rtd")})


def test_kiln_figures_draw_a_curve_per_mixing_and_sigma(kiln_cube):
    fig = kiln_figures.rtd(kiln_cube, beta=7.5, gamma=28.0)
    assert len(fig.axes) == 4  # two fills x two kilns
    # 4 histograms, each with its ADM, where the fit exists
    assert len(fig.axes[0].lines) == 8
    fig = kiln_figures.peclet(kiln_cube, gamma=28.0)
    assert len(fig.axes) == 4
    perfect = fig.axes[0]  # mixing order: perfect first
    assert "perfect" in perfect.get_title()
    assert len(perfect.lines) >= 2  # the long-kiln limit of perfect mixing is drawn
    fig = kiln_figures.dispersion_share(kiln_cube, beta=7.5, gamma=28.0, sigma=0.055)
    share = fig.axes[1].lines[0].get_ydata()
    assert np.all((share > 0) & (share < 1.05))
    with pytest.raises(ValueError, match="no residence times"):
        kiln_figures.rtd(kiln_cube.drop_vars("rtd_mc"), beta=7.5, gamma=28.0)


def with_walls(c, walls=(0.0, 52.0)):
    """``c`` with the DEM's variables (those on length) on the wall axis too, the smooth wall's
    correlation and sigma shifted, so that a line drawn from the wrong wall would show."""
    out = c.copy()
    for name in [v for v in c.data_vars if "length" in c[v].dims]:
        stacked = xr.concat([c[name]] * len(walls), dim="rougheners").assign_coords(rougheners=list(walls))
        out[name] = stacked
    out["passage_corr_dem"].loc[dict(rougheners=0.0)] = 0.5 * out["passage_corr_dem"].sel(rougheners=0.0)
    return out


def test_fill_dependence_and_the_landing_correlation_draw_each_wall():
    c = synthetic_cube()
    fig = study_figures.landing_correlation(c, beta=7.5)
    ax = fig.axes[0]
    assert sorted(float(line.get_ydata()[0]) for line in ax.lines[:2]) == [0.0, 1.0]  # the hypotheses
    drawn = ax.lines[2:]
    corr = c["passage_corr_dem"].sel(beta=7.5, length=0.021).values
    np.testing.assert_array_equal(drawn[0].get_ydata(), corr)
    walls = with_walls(c)
    assert [w for _, w in study_figures.walls(walls)] == ["smooth wall", "52 rougheners"]
    fig = study_figures.landing_correlation(walls, beta=7.5)
    labels = [line.get_label() for line in fig.axes[0].lines]
    smooth = [line for line in fig.axes[0].lines if "beta = 7.5 deg, L = 0.021 m, smooth wall" in line.get_label()]
    assert len(smooth) == 1 and any("52 rougheners" in lab for lab in labels)
    np.testing.assert_array_equal(smooth[0].get_ydata(), 0.5 * corr)
    fig = study_figures.fill_dependence(walls, beta=7.5)
    assert len(fig.axes[0].containers) == 2  # sigma_cal of each wall with its error bars
    assert "smooth against roughened" in fig.get_suptitle()
    with pytest.raises(ValueError, match="'passage_corr_dem' is not in the cube"):
        study_figures.landing_correlation(c.drop_vars("passage_corr_dem"), beta=7.5)


def test_rtd_and_peclet_draw_the_measured_monte_carlo_of_the_dem_points_beside_the_hypotheses(kiln_cube):
    """A measured Monte Carlo part on the DEM's axes (here the perfect-mixing runs at sigma 0.055 filed
    as one DEM cell length): one black curve per panel of its fill, its Pe beside the hypotheses'."""
    profiles = [v for v in kiln_cube.data_vars if v.endswith("_mc") and "kiln_length" in kiln_cube[v].dims]
    at = kiln_cube[profiles].sel(gamma=28.0, mixing="perfect", sigma=0.055, drop=True)
    measured = at.rename({v: v.replace("_mc", "_mc_measured") for v in profiles}).expand_dims(length=[0.012])
    c = kiln_cube.merge(measured.sel(fill=[0.26]), join="outer")  # the DEM ran at one fill only
    fig = kiln_figures.rtd(c, beta=7.5, gamma=28.0)
    black = [[line for line in ax.lines if "measured" in line.get_label()] for ax in fig.axes]
    assert [len(b) for b in black] == [1, 1, 0, 0]  # fill 0.26: both kilns; fill 0.5: none
    fig = kiln_figures.peclet(c, gamma=28.0)
    drawn = [k for k in fig.axes[0].containers if "measured" in k.get_label()]
    assert len(drawn) == 1 and not [k for k in fig.axes[2].containers if "measured" in k.get_label()]
    np.testing.assert_array_equal(
        drawn[0].lines[0].get_ydata(),
        kiln_cube["peclet_mc"].sel(fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.055),
    )
