"""DEM figures (rotdisp.cube.dem_figures, rotdisp.dem.plots.snapshot_figure): what is drawn is the
cube's (or the point file's, the trajectory's) numbers, with labelled axes, legends and the DEM's scale.

The synthetic cube (tests/synthetic.py) has the layout of the sweep's results/rmsd.nc.
"""

import math
import os
import re

import numpy as np
import pytest
import xarray as xr
from synthetic import DEM_BETAS, FILLS, RPS, R, T, synthetic_cube

from rotdisp import geometry
from rotdisp.cube import dem_figures as F, dem_layer, dem_maps, registry
from rotdisp.dem import plots, walls
from rotdisp.montecarlo.theory import bulk_velocity

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
D = 3e-3  # particle diameter [m]


@pytest.fixture(scope="module")
def c():
    return synthetic_cube()


# ---------------------------------------------------------------------------- the flowing layer


def test_passages_draws_the_points_numbers_and_both_hypotheses(c):
    fig = dem_layer.passages(c, beta=7.5)
    axes = np.reshape(fig.axes, (-1,))
    panels = [ax for ax in axes if ax.get_xlabel()]  # the colour bars have none
    density = [ax for ax in panels if ax.get_xlabel() == "entry w1 / W"]
    assert len(density) == 1  # fill 0.26; fill 0.5 has no layer data
    sel = dict(fill=0.26, beta=7.5, length=0.021)
    ax = density[0]
    np.testing.assert_array_equal(line(ax, "E[w2 | w1]").get_ydata(), c["landing_mean_dem"].sel(sel).values)
    assert list(line(ax, "no mixing").get_ydata()) == [0, 1]
    assert list(line(ax, "perfect mixing").get_ydata()) == [2 / 3, 2 / 3]
    assert f"corr(w1, w2) = {float(c['passage_corr_dem'].sel(sel)):.2f}" in ax.get_title()
    ts = next(ax for ax in panels if ax.get_ylabel() == "time in the layer t_s (s)")
    np.testing.assert_array_equal(line(ts, "binned").get_ydata(), c["transit_time_binned_dem"].sel(sel).values)
    t0, slope = float(c["transit_t0_dem"].sel(sel)), float(c["transit_slope_dem"].sel(sel))
    fit = line(ts, "t_s = ")
    np.testing.assert_allclose(fit.get_ydata(), t0 + slope * fit.get_xdata() / 1e3)
    dz = next(ax for ax in panels if ax.get_ylabel() == "axial step dz (mm)")
    model = line(dz, "geometric model")
    np.testing.assert_array_equal(model.get_xdata(), model.get_ydata())
    np.testing.assert_array_equal(line(dz, "binned").get_ydata(), c["passage_dz_binned_dem"].sel(sel).values * 1e3)
    assert any("no flowing-layer data" in t.get_text() for ax in axes for t in ax.texts)
    check_scale(fig.get_suptitle())


def test_layer_profile_draws_the_profile_with_u_s_and_delta_0(c):
    fig = dem_layer.layer_profile(c, beta=7.5)
    sel = dict(fill=0.26, beta=7.5, length=0.021)
    ax = fig.axes[0]
    dem = line(ax, "DEM")
    np.testing.assert_array_equal(dem.get_xdata(), c["velocity_profile_dem"].sel(sel).values * 1e3)
    np.testing.assert_array_equal(dem.get_ydata(), c["layer_depth"].values * 1e3)
    assert f"u_s = {float(c['surface_velocity_dem'].sel(sel)) * 1e3:.1f} mm/s" in line(ax, "free surface").get_label()
    assert line(ax, "delta_0").get_ydata()[0] == float(c["layer_thickness_dem"].sel(sel)) * 1e3
    assert any("no flowing-layer data" in t.get_text() for t in fig.axes[1].texts)


def test_the_bulk_velocity_budget_multiplies_out_to_the_passages_flux_ratio(c):
    """passage_ratio = rate_ratio x chord_ratio x slope_ratio, and velocity_ratio is the DEM's over the
    closed form (rotdisp.montecarlo.theory.bulk_velocity at gamma_dem, fill_dem)."""
    b = dem_layer.bulk_velocity_budget(c)
    sel = dict(fill=0.26, beta=7.5, length=0.021)
    at = b.sel(sel)
    prod = float(at["rate_ratio"] * at["chord_ratio"] * at["slope_ratio"])
    assert float(at["passage_ratio"]) == pytest.approx(prod, rel=1e-12)
    pt = c.sel(sel)
    v = bulk_velocity(float(pt["fill_dem"]), 7.5, float(pt["gamma_dem"]), R, RPS)
    assert float(at["velocity_ratio"]) == pytest.approx(float(pt["axial_velocity_dem"]) / v, rel=1e-12)
    assert all(b[k].attrs["units"] == "1" and b[k].attrs["long_name"] for k in b.data_vars)


def line(ax, text):
    """The one line of ``ax`` whose label contains ``text``."""
    found = [ln for ln in ax.get_lines() if text in ln.get_label()]
    assert len(found) == 1, [ln.get_label() for ln in ax.get_lines()]
    return found[0]


def dem_values(cube, var, **sel):
    return cube[var].sel(sel).dropna("t")


def assert_curve(ln, cube, var, factor=1e6, **sel):
    """The line draws ``var`` at ``sel`` where it has data, in mm^2, against t n."""
    want = dem_values(cube, var, **sel)
    np.testing.assert_array_equal(ln.get_ydata(), want.values * factor)
    np.testing.assert_array_equal(ln.get_xdata(), want["tn"].values)


def check_rmsd_panel(ax, title):
    assert ax.get_title() == title
    assert ax.get_xlabel() == "t n (revolutions)" and ax.get_ylabel() == "RMSD (mm$^2$)"
    assert ax.get_legend() is not None
    (top,) = ax.child_axes  # the secondary axis in seconds
    assert top.get_xlabel() == "t (s)"


def panels(fig):
    return [ax for ax in fig.axes if ax.get_ylabel() == "RMSD (mm$^2$)"]


def check_scale(text, n="N = 1000", lengths="L = 0.021 m"):
    assert n in text and lengths in text and "record 2 x 4 s segments = 8 s" in text, text


# ---------------------------------------------------------------------------- Fig. 4


def test_rmsd_dem_vs_mc_draws_dem_paper_and_matched_per_fill(c):
    fig = F.rmsd_dem_vs_mc(c, beta=7.5)
    axes = panels(fig)
    assert len(axes) == 2
    for ax, fill in zip(axes, FILLS):
        check_rmsd_panel(ax, f"fill = {fill:g}")
        dem = line(ax, "DEM")
        assert_curve(dem, c, "rmsd_dem", fill=fill, beta=7.5, length=0.021)
        assert dem.get_xdata()[-1] == pytest.approx(4.0 * RPS)  # NaN after the window end: dropped
        assert_curve(
            line(ax, "paper's values (gamma 28 deg, sigma 0.055)"),
            c,
            "rmsd_mc",
            fill=fill,
            beta=7.5,
            gamma=28.0,
            sigma=0.055,
            mixing="perfect",
        )
        matched = line(ax, "MC matched, perfect mixing")
        assert_curve(matched, c, "rmsd_mc_matched", fill=fill, beta=7.5, length=0.021, mixing="perfect")
        g = float(c["gamma_dem"].sel(fill=fill, beta=7.5, length=0.021))
        s = float(c["sigma_cal"].sel(fill=fill, length=0.021))
        assert f"gamma {g:.1f} deg" in matched.get_label() and f"sigma {s:.3g})" in matched.get_label()
        band = [p for p in ax.collections if p.get_facecolor()[0][:3] == pytest.approx((0, 0, 0))]
        assert len(band) == 1  # the DEM's +-2 standard error band
    assert "Fig. 4" in fig.get_suptitle() and "beta = 7.5 deg" in fig.get_suptitle()
    check_scale(fig.get_suptitle())


@pytest.mark.parametrize("figure", ["rmsd_dem_vs_mc", "rmsd_dem_vs_nomix"])
def test_a_short_dem_record_is_shown_with_the_monte_carlo_up_to_twice_its_window(c, figure):
    """The default run's DEM covers 20 s of the Monte Carlo's 120 s: the panels show t up to twice the
    DEM's window, and RMSD over what is drawn there (every point inside, nothing beyond the view)."""
    short = c.assign(rmsd_dem=c["rmsd_dem"].where(c["t"] <= 1.5), rmsd_dem_err=c["rmsd_dem_err"].where(c["t"] <= 1.5))
    for ax in panels(getattr(F, figure)(short, beta=7.5)):
        assert ax.get_xlim() == pytest.approx((0.0, 3.0 * RPS))
        ys = np.concatenate([ln.get_ydata()[ln.get_xdata() <= 3.0 * RPS] for ln in ax.get_lines()])
        ys = np.concatenate(
            [ys] + [p.vertices[p.vertices[:, 0] <= 3.0 * RPS, 1] for b in ax.collections for p in b.get_paths()]
        )
        lo, hi = ax.get_ylim()
        assert lo <= ys.min() and hi >= ys.max() and hi - lo <= 1.2 * (ys.max() - min(0.0, ys.min()))
    full = panels(getattr(F, figure)(c, beta=7.5))[0]  # the window (4 s) is more than half of t (6 s): all t
    assert full.get_xlim() == pytest.approx((0.0, T[-1] * RPS))


def with_measured(cube, seed=5):
    """``cube`` with the Monte Carlo of the DEM's measured avalanche and the fit of p (issue 18)."""
    rng = np.random.default_rng(seed)
    like = cube["rmsd_dem"]
    values = dict(
        rmsd_mc_measured=like.copy(data=rng.uniform(1e-6, 1e-4, like.shape)),
        rmsd_se_mc_measured=like.copy(data=rng.uniform(1e-9, 1e-8, like.shape)),
        rmsd_mc_p_fit=like.copy(data=rng.uniform(1e-6, 1e-4, like.shape)),
        p_fit=cube["gamma_dem"].copy(data=rng.uniform(0.2, 0.8, cube["gamma_dem"].shape)),
        p_fit_err=cube["gamma_dem"].copy(data=rng.uniform(0.01, 0.05, cube["gamma_dem"].shape)),
    )
    return cube.assign(values)


def test_rmsd_dem_vs_mc_gains_the_measured_avalanche_and_the_fitted_p():
    m = with_measured(synthetic_cube())
    for ax, fill in zip(panels(F.rmsd_dem_vs_mc(m, beta=7.5)), FILLS):
        sel = dict(fill=fill, beta=7.5, length=0.021)
        assert_curve(line(ax, "MC, the DEM's measured avalanche (nothing fitted)"), m, "rmsd_mc_measured", **sel)
        p, e = float(m["p_fit"].sel(sel)), float(m["p_fit_err"].sel(sel))
        fitted = line(ax, f"MC, partial mixing fitted: p = {p:.2f} +- {e:.2f}")
        assert_curve(fitted, m, "rmsd_mc_p_fit", **sel)
        assert fitted.get_linestyle() == ":"
    for ax in panels(F.rmsd_dem_vs_mc(synthetic_cube(), beta=7.5)):  # a cube without them: not drawn
        assert not [ln for ln in ax.get_lines() if "measured avalanche" in ln.get_label()]


def test_rmsd_dem_vs_mc_notes_paper_values_off_the_grid(c):
    fig = F.rmsd_dem_vs_mc(c, beta=7.5, gamma_paper=30.0)
    note = line(fig.axes[0], "not on the grid")
    assert len(note.get_xdata()) == 0 and "gamma 30 deg" in note.get_label()
    assert note.get_label() in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_dem_figures_refuse_betas_without_dem_data(c):
    with pytest.raises(ValueError, match=r"rmsd_dem has no data at beta = 5.0; the DEM ran at beta = \[0.0, 7.5\]"):
        F.rmsd_dem_vs_mc(c, beta=5.0)
    with pytest.raises(ValueError, match=r"beta = 10.0 is not in the cube; it has beta = \[0.0, 5.0, 7.5\]"):
        F.rmsd_dem_vs_nomix(c, beta=10.0)


def test_rmsd_dem_vs_nomix_draws_both_matched_hypotheses(c):
    fig = F.rmsd_dem_vs_nomix(c, beta=7.5)
    (ax,) = panels(fig)
    check_rmsd_panel(ax, "fill = 0.5")
    sel = dict(fill=0.5, beta=7.5, length=0.021)
    assert_curve(line(ax, "DEM"), c, "rmsd_dem", **sel)
    assert_curve(line(ax, "perfect mixing"), c, "rmsd_mc_matched", mixing="perfect", **sel)
    assert_curve(line(ax, "no mixing"), c, "rmsd_mc_matched", mixing="none", **sel)
    check_scale(fig.get_suptitle())


def test_rmsd_dem_vs_nomix_falls_back_to_the_largest_fill(c):
    no_half = c.where(c["fill"] < 0.4)  # the DEM has no data at fill 0.5
    fig = F.rmsd_dem_vs_nomix(no_half, beta=7.5)
    assert fig.axes[0].get_title() == "fill = 0.26 (no DEM at fill 0.5: the largest fill)"
    assert_curve(line(fig.axes[0], "DEM"), c, "rmsd_dem", fill=0.26, beta=7.5, length=0.021)


# ---------------------------------------------------------------------------- calibration


def test_sigma_calibration_draws_dem_and_fit_per_fill_and_length(c):
    fig = F.sigma_calibration(c)
    axes = panels(fig)
    assert len(axes) == 2
    for ax, fill in zip(axes, FILLS):
        check_rmsd_panel(ax, f"fill = {fill:g}, L = 0.021 m")
        assert_curve(line(ax, "horizontal drum"), c, "rmsd_dem", fill=fill, beta=0.0, length=0.021)
        s = float(c["sigma_cal"].sel(fill=fill, length=0.021))
        e = float(c["sigma_cal_err"].sel(fill=fill, length=0.021))
        fit = line(ax, f"sigma_cal = {s:.4f} +- {e:.4f}")
        unit = dem_values(c, "rmsd_cal_unit", fill=fill, length=0.021)
        np.testing.assert_allclose(fit.get_ydata(), s**2 * unit.values * 1e6, rtol=1e-15)
        paper = line(ax, "paper's sigma = 0.055")
        np.testing.assert_allclose(paper.get_ydata(), 0.055**2 * unit.values * 1e6, rtol=1e-15)
    assert "paper: sigma = 0.055" in fig.get_suptitle()
    check_scale(fig.get_suptitle())


def test_sigma_calibration_needs_the_horizontal_drum(c):
    with pytest.raises(ValueError, match=r"beta = 0.0 is not in the cube"):
        F.sigma_calibration(c.sel(beta=[5.0, 7.5]))


# ---------------------------------------------------------------------------- collapse


def test_collapse_adds_the_dem_geometric_part_scaled_at_its_measured_gamma(c):
    """The DEM's RMSD at beta minus the horizontal drum's at the same fill and L (the collisional
    part), / tan^2 alpha(beta, gamma_dem) R^2, with a band of +-2 sqrt(err_beta^2 + err_0^2)."""
    fig = F.collapse_with_dem(c)
    assert len(fig.axes) == 4  # 2 mixing x 2 fill, as rotdisp.cube.figures.collapse
    mc_labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert not any(lab.startswith("beta 0,") for lab in mc_labels)  # beta = 0: no Monte Carlo, no curve
    for ax in fig.axes:
        fill = 0.26 if ax.get_title().startswith("fill = 0.26,") else 0.5
        assert ax.get_xlabel() == "t n (revolutions)" and "(1)" in ax.get_ylabel()
        dem = line(ax, "DEM beta 7.5 deg minus beta 0, L = 0.021 m")
        sel = dict(fill=fill, beta=7.5, length=0.021)
        g = float(c["gamma_dem"].sel(sel))
        assert f"gamma_dem = {g:.1f} deg" in dem.get_label() and dem.get_marker() == "o"
        scale = geometry.tan_alpha(7.5, g) ** 2 * R**2
        horizontal = dem_values(c, "rmsd_dem", **dict(sel, beta=0.0))
        want = (dem_values(c, "rmsd_dem", **sel) - horizontal) / scale
        np.testing.assert_allclose(dem.get_ydata(), want.values, rtol=1e-12)
        err = np.hypot(dem_values(c, "rmsd_dem_err", **sel), dem_values(c, "rmsd_dem_err", **dict(sel, beta=0.0)))
        (band,) = [b for b in ax.collections if b.get_facecolor()[0][:3] == pytest.approx(dem_colour(dem))]
        top = band.get_paths()[0].vertices[:, 1].max()
        assert top == pytest.approx(float(np.max(want.values + 2 * err.values / scale)), rel=1e-12)
        assert not [ln for ln in ax.get_lines() if "DEM beta 0" in ln.get_label()]  # tan alpha = 0: not scaled
    check_scale(fig.get_suptitle())
    assert "Eq. 12" in fig.get_suptitle() and "RMSD(beta) - RMSD(beta = 0)" in fig.get_suptitle()


def dem_colour(ln):
    from matplotlib.colors import to_rgb

    return to_rgb(ln.get_color())


def test_collapse_needs_the_horizontal_drum_to_form_the_geometric_part(c):
    no_horizontal = c.assign(rmsd_dem=c["rmsd_dem"].where(c["beta"] != 0.0))
    with pytest.raises(ValueError, match=r"no horizontal-drum DEM \(beta = 0\) at fill 0.26, L 0.021 m"):
        F.collapse_with_dem(no_horizontal)


# ---------------------------------------------------------------------------- length, velocity


def test_length_independence_draws_every_length_per_fill():
    two = synthetic_cube(lengths=(0.021, 0.042), n_as_variable=True, seed=3)
    fig = F.length_independence(two, beta=7.5)
    axes = panels(fig)
    assert len(axes) == 2
    for ax, fill in zip(axes, FILLS):
        check_rmsd_panel(ax, f"fill = {fill:g}")
        for L in (0.021, 0.042):
            sel = dict(fill=fill, beta=7.5, length=L)
            n = int(two["n_particles_dem"].sel(sel))
            ln = line(ax, f"L = {L:g} m, N = {n}, gamma_dem = {float(two['gamma_dem'].sel(sel)):.2f} deg")
            assert_curve(ln, two, "rmsd_dem", **sel)
    title = fig.get_suptitle()
    assert "L = 0.021, 0.042 m" in title and "record 2 x 4 s segments = 8 s" in title
    assert "N = 800 (L 0.021 m), 1600 (L 0.042 m) at fill 0.26; 1600 (L 0.021 m), 3200 (L 0.042 m) at fill 0.5" in title


def test_length_independence_needs_two_lengths(c):
    with pytest.raises(ValueError, match=r"two or more lengths at beta = 7.5; it has length = \[0.021\]"):
        F.length_independence(c, beta=7.5)


def test_axial_velocity_against_the_closed_form_at_measured_gamma_and_fill(c):
    fig = F.axial_velocity(c)
    by_beta, identity = fig.axes[:2]
    assert by_beta.get_xlabel() == "beta (degree)" and "(mm s$^{-1}$)" in by_beta.get_ylabel()
    assert "(mm s$^{-1}$)" in identity.get_xlabel() and "(mm s$^{-1}$)" in identity.get_ylabel()
    for fill in FILLS:
        pt = c.sel(fill=fill, length=0.021, beta=DEM_BETAS)
        measured = line(by_beta, f"DEM, fill {fill:g}, L = 0.021 m")
        np.testing.assert_array_equal(measured.get_xdata(), DEM_BETAS)
        np.testing.assert_array_equal(measured.get_ydata(), pt["axial_velocity_dem"].values * 1e3)
        want = [
            bulk_velocity(float(f), b, float(g), R, RPS) * 1e3
            for f, b, g in zip(pt["fill_dem"].values, DEM_BETAS, pt["gamma_dem"].values)
        ]
        predicted = line(by_beta, f"closed form, fill {fill:g}, L = 0.021 m")
        np.testing.assert_allclose(predicted.get_ydata(), want, rtol=1e-14)
        assert want[0] == 0.0  # the horizontal drum has no bulk flow
        pair = line(identity, f"fill {fill:g}, L = 0.021 m")
        np.testing.assert_allclose(pair.get_xdata(), want, rtol=1e-14)
        np.testing.assert_array_equal(pair.get_ydata(), measured.get_ydata())
    one = line(identity, "1:1")
    np.testing.assert_array_equal(one.get_xdata(), one.get_ydata())
    check_scale(fig.get_suptitle())


# ---------------------------------------------------------------------------- inputs refused


@pytest.mark.parametrize(
    "name, kwargs, drop",
    [
        ("rmsd_dem_vs_mc", dict(beta=7.5), "rmsd_mc_matched"),
        ("rmsd_dem_vs_mc", dict(beta=7.5), "rmsd_dem_err"),
        ("rmsd_dem_vs_nomix", dict(beta=7.5), "gamma_dem"),
        ("sigma_calibration", {}, "sigma_cal_err"),
        ("sigma_calibration", {}, "rmsd_cal_unit"),
        ("collapse", {}, "gamma_dem"),
        ("length_independence", dict(beta=7.5), "rmsd_dem"),
        ("axial_velocity", {}, "fill_dem"),
        ("axial_velocity", {}, "rps_dem"),
        ("rmsd_dem_vs_mc", dict(beta=7.5), "segments_dem"),
        ("sigma_calibration", {}, "n_particles_dem"),
        ("passages", dict(beta=7.5), "landing_joint_density"),
        ("layer_profile", dict(beta=7.5), "velocity_profile_dem"),
    ],
)
def test_missing_inputs_are_errors_naming_them(c, name, kwargs, drop):
    broken = c.drop_vars(drop) if drop in c.variables else c.copy()
    broken.attrs.pop(drop, None)
    with pytest.raises(ValueError, match=drop):
        registry.FIGURES[name].load(with_dem=True)(broken, **kwargs)


def test_particle_numbers_per_fill_from_the_variable():
    fig = F.rmsd_dem_vs_mc(synthetic_cube(n_as_variable=True), beta=7.5)
    assert "N = 800 at fill 0.26; 1600 at fill 0.5" in fig.get_suptitle()


# ---------------------------------------------------------------------------- Fig. 7 from point files


def bed(n_p, fill, seed, n_t=21, dt=0.1, length=0.021, psi=27.0):
    """A trajectory of ``n_p`` particles uniform below a plane surface holding ``fill``, with drift."""
    rng = np.random.default_rng(seed)
    s = math.tan(math.radians(psi))
    a = (geometry.depth_from_fill(fill, R) - R) * math.sqrt(1 + s * s)
    pts = rng.uniform(-R, R, (8 * n_p, 2))
    pts = pts[(np.hypot(pts[:, 0], pts[:, 1]) < R) & (pts[:, 1] < a + s * pts[:, 0])][:n_p]
    x, y = np.tile(pts[:, 0], (n_t, 1)), np.tile(pts[:, 1], (n_t, 1))
    z = rng.uniform(0, length, n_p) + np.cumsum(rng.normal(1e-4, 1e-3, (n_t, n_p)), axis=0)
    m = {"units": "m"}
    return xr.Dataset(
        {
            "x": (("time", "particle"), x, m),
            "y": (("time", "particle"), y, m),
            "z": (("time", "particle"), z, m),
            "diameter": ("particle", D * rng.uniform(0.95, 1.05, n_p), m),
        },
        coords={"time": ("time", 40.0 + dt * np.arange(n_t), {"units": "s"})},
        attrs=dict(
            radius=R,
            length=length,
            beta=7.5,
            rps=RPS,
            fill=fill,
            n_rougheners=52,
            roughener_diameter=D,
            roughener_phase0=0.1,
            d=D,
            duration=dt * (n_t - 1),
        ),
    )


@pytest.fixture(scope="module")
def point_files(tmp_path_factory):
    from rotdisp.dem.analysis import AnalysisParams, point_dataset

    root = tmp_path_factory.mktemp("points")
    params = AnalysisParams(segment=1.0, segments=2, observation=1.0, bin=0.004, surface_frames=5)
    paths = []
    for i, fill in enumerate(FILLS):
        path = root / f"dem_fill~{fill:g}.nc"
        point_dataset(bed(600 * (i + 1), fill, seed=i), params).to_netcdf(path)
        paths.append(path)
    horizontal = bed(500, 0.26, seed=9)
    horizontal.attrs["beta"] = 0.0
    return paths, point_dataset(horizontal, params)


def test_displacement_map_draws_each_fill_from_the_point_files(point_files):
    paths, horizontal = point_files
    fig = dem_maps.displacement_map([*paths, horizontal])  # default: the largest beta, 7.5
    maps = [ax for ax in fig.axes if ax.get_xlabel() == "x (m)"]
    assert len(maps) == 2
    for ax, path, n in zip(maps, paths, (600, 1200)):
        with xr.open_dataset(path) as ds:
            want = ds["displacement_map"].values * 1e3
            assert ax.get_title().startswith(f"fill = {ds.attrs['fill']:g} (bed {float(ds['fill']):.3f}), N = {n}")
        assert ax.get_ylabel() == "y (m)" and "L = 0.021 m" in ax.get_title()
        (mesh,) = ax.collections
        np.testing.assert_array_equal(mesh.get_array().filled(np.nan).ravel(), want.ravel())
        (outline,) = ax.patches
        assert outline.get_radius() == R
    bars = [ax for ax in fig.axes if ax.get_ylabel() == "mean axial displacement (mm)"]
    assert len(bars) == 2
    title = fig.get_suptitle()
    assert "after 1 s" in title and "beta = 7.5 deg" in title and "4 mm bins" in title
    assert "record 2 s" in title and "windows" in title and "Fig. 7" in title


def test_displacement_map_selects_beta_and_refuses_what_is_missing(point_files, tmp_path):
    paths, horizontal = point_files
    fig = dem_maps.displacement_map([*paths, horizontal], beta=0.0)
    assert len([ax for ax in fig.axes if ax.get_xlabel() == "x (m)"]) == 1
    with pytest.raises(ValueError, match=r"no DEM point file at beta = 5.0; they have beta = \[0.0, 7.5\]"):
        dem_maps.displacement_map(paths + [horizontal], beta=5.0)
    with pytest.raises(ValueError, match="'displacement_map'"):
        dem_maps.displacement_map([horizontal.drop_vars("displacement_map")])
    with pytest.raises(ValueError, match="'length'"):
        bad = horizontal.copy()
        bad.attrs = {k: v for k, v in horizontal.attrs.items() if k != "length"}
        dem_maps.displacement_map(bad)
    with pytest.raises(ValueError, match="does not exist"):
        dem_maps.displacement_map([tmp_path / "missing.nc"])


# ---------------------------------------------------------------------------- Fig. 6 snapshot


def test_rougheners_follow_the_engine_convention():
    """Sphere m of line k: walls.roughener_centre (the engine's own function, pure Python here)."""
    attrs = bed(10, 0.26, 0).attrs
    t = 41.3
    centres = plots.roughener_centres(attrs, t)
    m_line = 7  # L / d_r
    assert centres.shape == (52 * m_line, 3)
    phase = attrs["roughener_phase0"] + 2 * math.pi * RPS * t
    for k, m in [(0, 0), (3, 6), (51, 2)]:
        want = walls.roughener_centre.py_func(k, m, 52, D, R, phase)
        np.testing.assert_allclose(centres[k * m_line + m], want, rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match=re.escape("length = 0.02 m is not a whole multiple of roughener_diameter")):
        plots.roughener_centres({**attrs, "length": 0.02}, 0.0)
    with pytest.raises(ValueError, match=r"\['length'\]"):
        plots.roughener_centres({k: v for k, v in attrs.items() if k != "length"}, 0.0)


def test_snapshot_draws_every_particle_and_roughener_once():
    traj = bed(700, 0.5, seed=5, n_t=3)
    fig = dem_maps.snapshot(traj, frame=1)
    ax = fig.axes[0]
    spheres, near_wall = ax.collections
    t = float(traj["time"][1])
    rough = plots.roughener_centres(traj.attrs, t)
    assert len(spheres.get_offsets()) + len(near_wall.get_offsets()) == 700 + len(rough)
    cam = plots.camera(R, 0.021)
    pos = np.c_[traj["x"][1], traj["y"][1], np.mod(traj["z"][1], 0.021)]
    facing = rough[:, 0] * cam.eye[0] + rough[:, 1] * cam.eye[1] > R**2
    assert 0 < facing.sum() < len(rough)
    focal = np.linalg.norm(cam.eye - [0, 0, 0.0105])  # screen units: metres at the cell centre
    for col, pts in ((spheres, np.vstack([pos, rough[~facing]])), (near_wall, rough[facing])):
        u, v, dist = cam.project(pts)
        got, want = np.asarray(col.get_offsets()), np.c_[focal * u, focal * v]
        np.testing.assert_allclose(got[np.lexsort(got.T)], want[np.lexsort(want.T)], rtol=0, atol=1e-12)  # once each
    u, v, dist = cam.project(np.vstack([pos, rough[~facing]]))
    assert np.all(np.diff(dist[np.argsort(-dist)]) <= 0)
    np.testing.assert_array_equal(spheres.get_offsets(), np.c_[focal * u, focal * v][np.argsort(-dist, kind="stable")])
    title = ax.get_title()
    assert "N = 700 particles, L = 0.021 m" in title and "t = 40.10 s" in title and "record 40 to 40.2 s" in title
    assert "52 roughener lines x 7 spheres" in title
    assert fig.axes[1].get_ylabel() == "particle distance from the eye (m)"


def test_snapshot_refuses_bad_frames_and_attributes():
    traj = bed(50, 0.26, seed=6, n_t=2)
    with pytest.raises(ValueError, match="snapshot_frame = 2 is outside"):
        dem_maps.snapshot(traj, frame=2)
    traj.attrs.pop("roughener_phase0")
    with pytest.raises(ValueError, match="roughener_phase0"):
        dem_maps.snapshot(traj)


def test_snapshot_of_30000_particles_draws_them_all_and_draw_writes_it(tmp_path):
    """A paper-scale bed (fill 0.5, L = 0.21 m); its time is measured by benchmarks/snapshot_timing.py."""
    traj = bed(30000, 0.5, seed=7, n_t=2, length=0.21)
    fig = dem_maps.snapshot(traj)
    assert len(fig.axes[0].collections[0].get_offsets()) > 30000
    old = os.umask(0o027)
    try:
        path = registry.draw("snapshot", tmp_path / "figs" / "snapshot.png", trajectory=traj)
    finally:
        os.umask(old)
    assert path.read_bytes()[:8] == PNG_SIGNATURE and path.stat().st_size > 50_000
    assert path.stat().st_mode & 0o777 == 0o640


# ---------------------------------------------------------------------------- draw


def test_draw_writes_a_png_of_a_cube_file_with_the_umask_mode(c, tmp_path):
    cube_path = tmp_path / "rmsd.nc"
    c.to_netcdf(cube_path)
    old = os.umask(0o022)
    try:
        path = registry.draw("rmsd_dem_vs_mc", tmp_path / "out" / "rmsd_dem_vs_mc.png", cube=cube_path, beta=7.5)
    finally:
        os.umask(old)
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    assert path.stat().st_mode & 0o777 == 0o644
    assert [p.name for p in path.parent.iterdir()] == ["rmsd_dem_vs_mc.png"]
    with pytest.raises(ValueError, match=r"figure = 'nope' is not one of \["):
        registry.draw("nope", tmp_path / "x.png", cube=c)


def test_plot_snapshot_writes_the_perspective_view(tmp_path):
    """rotdisp dem-analyse --figures calls check_snapshot, then plot_snapshot(traj, path, frame)."""
    traj = bed(300, 0.26, seed=8, n_t=2)
    assert plots.check_snapshot(traj, -1) == 1
    path = plots.plot_snapshot(traj, tmp_path / "snapshot.png", frame=0)
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    assert [p.name for p in tmp_path.iterdir()] == ["snapshot.png"]
