"""Figures of the cube (rotdisp.cube.figures): what is drawn is the cube's data, with labelled axes and legends."""

import re

import numpy as np
import pytest
import xarray as xr

from rotdisp import cube
from rotdisp.cube import figures, registry
from rotdisp.montecarlo import simulate

GRID = dict(fill=[0.26, 0.5], beta=[5.0, 7.5], gamma=[24.0, 28.0], mixing=["perfect", "none"], sigma=[0.0, 0.055])
CONDITIONS = dict(beta=7.5, gamma=28.0)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def c():
    runs = [
        (p, simulate(**p, particles=300, seed=cube.point_seed(2, p), t_end=12.0, dt_out=0.5))
        for p in cube.grid_points(GRID)
    ]
    return cube.combine({"mc": cube.gather(runs, "mc")})


def lines_with_label(ax, text):
    return [ln for ln in ax.get_lines() if text in ln.get_label()]


def check_rmsd_axes(ax):
    assert ax.get_xlabel() == "t (s)"
    assert ax.get_ylabel() == "RMSD (mm$^2$)"
    assert ax.get_legend() is not None


@pytest.mark.parametrize(
    "name, mixing, sigma",
    [
        ("rmsd_mc_perfect", "perfect", 0.0),
        ("rmsd_mc_collisional", "perfect", 0.055),
        ("rmsd_mc_nomix", "none", 0.0),
    ],
)
def test_rmsd_figures_draw_the_cube_curve_in_mm2_one_panel_per_fill(c, name, mixing, sigma):
    kw = dict(CONDITIONS, sigma=sigma) if name == "rmsd_mc_collisional" else CONDITIONS
    fig = registry.FIGURES[name].load()(c, **kw)
    panels = [ax for ax in fig.axes if ax.get_xlabel() == "t (s)"]
    assert len(panels) == 2
    for ax, fill in zip(panels, [0.26, 0.5]):
        check_rmsd_axes(ax)
        assert ax.get_title() == f"fill = {fill:g}"
        (main,) = lines_with_label(ax, f"sigma = {sigma:g}")
        want = c["rmsd_mc"].sel(fill=fill, mixing=mixing, sigma=sigma, **CONDITIONS).values * 1e6
        np.testing.assert_array_equal(main.get_ydata(), want)
        np.testing.assert_array_equal(main.get_xdata(), c["t"].values)
    assert "beta = 7.5 deg, gamma = 28 deg, N = 300" in fig.get_suptitle()


def test_collisional_figure_shows_the_geometric_curve_dashed(c):
    fig = figures.rmsd_collisional(c, sigma=0.055, **CONDITIONS)
    ax = fig.axes[0]
    (ref,) = lines_with_label(ax, "geometric only")
    assert ref.get_linestyle() == "--"
    want = c["rmsd_mc"].sel(fill=0.26, mixing="perfect", sigma=0.0, **CONDITIONS).values * 1e6
    np.testing.assert_array_equal(ref.get_ydata(), want)


def test_monte_carlo_figures_are_unchanged_by_the_dem_axes_of_a_combined_cube(c):
    """The DEM joins on (fill, beta, length) and adds the horizontal drum (beta = 0) to the shared
    beta axis: the Monte Carlo figures draw the same curves, and no empty beta = 0 curve."""
    dem = xr.DataArray(
        np.ones((2, 2, 1, c.sizes["t"])),
        dims=("fill", "beta", "length", "t"),
        coords={"fill": c["fill"], "beta": [0.0, 7.5], "length": [0.012], "t": c["t"]},
    )
    both = cube.combine({"mc": c, "dem": xr.Dataset({"rmsd_dem": dem})})
    assert 0.0 in both["beta"].values
    alone, joined = (figures.rmsd_collisional(x, sigma=0.055, **CONDITIONS) for x in (c, both))
    for a, b in zip(alone.axes[0].get_lines(), joined.axes[0].get_lines()):
        np.testing.assert_array_equal(a.get_ydata(), b.get_ydata())
    (legend,) = figures.collapse(both).legends
    assert len(legend.get_texts()) == 4 and not any("beta 0," in t.get_text() for t in legend.get_texts())


def test_collapse_draws_every_beta_gamma_scaled_per_fill_and_mixing(c):
    fig = figures.collapse(c)
    assert len(fig.axes) == 4
    (legend,) = fig.legends  # one legend for the figure: the same (beta, gamma) in every panel
    assert len(legend.get_texts()) == 4
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "fill = 0.26, perfect mixing" and titles[3] == "fill = 0.5, no mixing (w2 = w1)"
    scaled = cube.scaled_rmsd(c)
    for ax, (mixing, fill) in zip(fig.axes, [("perfect", 0.26), ("perfect", 0.5), ("none", 0.26), ("none", 0.5)]):
        assert ax.get_xlabel() == "t n (revolutions)" and "(1)" in ax.get_ylabel()
        lines = ax.get_lines()
        assert len(lines) == 4  # 2 beta x 2 gamma
        (line,) = lines_with_label(ax, "beta 5, gamma 24 deg")
        want = scaled.sel(fill=fill, mixing=mixing, sigma=0.0, beta=5.0, gamma=24.0).values
        np.testing.assert_array_equal(line.get_ydata(), want)
        np.testing.assert_array_equal(line.get_xdata(), c["tn"].values)


def test_missing_conditions_are_errors_listing_the_cube_values(c):
    with pytest.raises(ValueError, match=r"beta = 10.0 is not in the cube; it has beta = \[5.0, 7.5\]"):
        figures.rmsd_perfect(c, beta=10.0, gamma=28.0)
    with pytest.raises(ValueError, match=re.escape("sigma = 0.1 is not in the cube")):
        figures.collapse(c, sigma=0.1)


def test_save_writes_a_png_atomically(c, tmp_path):
    path = figures.save(figures.rmsd_nomix(c, **CONDITIONS), tmp_path / "sub" / "fig.png")
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 10_000
    assert [p.name for p in path.parent.iterdir()] == ["fig.png"]  # no temporary file left
