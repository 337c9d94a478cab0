"""The study's figures (rotdisp.cube.study_figures) and the kiln's (rotdisp.cube.kiln_figures) on small cubes."""

import math

import numpy as np
import pytest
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
