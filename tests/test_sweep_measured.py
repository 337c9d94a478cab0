"""The Monte Carlo with a DEM point's measured avalanche and the fit of partial mixing's p
(rotdisp.sweep.calibrate), on synthetic DEM analysis files with the variables the DEM's cycle
analysis writes (cycle_landing_density, the t_x line, the step line and its spread, the timing regression and the
step's width); the horizontal drum's sigma_cycle_dem at the same fill and L is recorded beside it."""

import numpy as np
import pytest
import xarray as xr
from helpers import CAL_MC as MC, POINT_DT as DT, POINT_N_T as N_T, dem_point, diagonal_table, perfect_table, unit_curve

from rotdisp import cube
from rotdisp.montecarlo import landing, simulate
from rotdisp.montecarlo.model import run
from rotdisp.sweep import calibrate

#: small runs: serially (thread start-up would dominate, tests/conftest.py)
pytestmark = pytest.mark.usefixtures("one_thread")

MEASURED = dict(
    cycle_excess_t0_dem=0.4,
    cycle_excess_slope_dem=12.0,
    sigma_cycle_dem=0.03,
    cycle_step_intercept_dem=0.005,
    cycle_step_slope_dem=0.25,
    cycle_step_spread_dem=0.07,
    cycle_timing_kappa_dem=30.0,
    cycle_timing_noise_dem=0.3,
    cycle_step_width_dem=1.2,
)
UNITS = dict(
    cycle_excess_t0_dem="s",
    cycle_excess_slope_dem="s m-1",
    sigma_cycle_dem="1",
    cycle_step_intercept_dem="m",
    cycle_step_slope_dem="1",
    cycle_step_spread_dem="1",
    cycle_timing_kappa_dem="s m-1",
    cycle_timing_noise_dem="s",
    cycle_step_width_dem="s",
)


def with_avalanche(ds, table=None, **values):
    """``ds`` with the measured avalanche of the DEM analysis (issue 18's interface)."""
    table = 0.5 * perfect_table(20) + 0.5 * diagonal_table(20) if table is None else table
    x = landing.uniform_centres(20)
    out = ds.assign_coords(
        w1_frac=("w1_frac", x, {"units": "1", "long_name": "w1 / W"}),
        w2_frac=("w2_frac", x, {"units": "1", "long_name": "w2 / W"}),
    )
    out["cycle_landing_density"] = (landing.DIMS, table, {"units": "1", "long_name": "density of w2/W given w1/W"})
    for name, v in {**MEASURED, **values}.items():
        out[name] = ((), v, {"units": UNITS[name], "long_name": name})
    return out


def write(ds, path):
    ds.to_netcdf(path)
    return path


def horizontal_file(tmp_path, sigma=0.02, **axes):
    """The horizontal drum's DEM point at the same fill and L, with its own sigma from passages."""
    ds = with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, beta=0.0, **axes), sigma_cycle_dem=sigma)
    return write(ds, tmp_path / "horizontal.nc")


def test_the_measured_monte_carlo_is_the_dem_points_avalanche_and_nothing_fitted(tmp_path):
    dem = with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, beta=7.5, gamma=29.0, fill_measured=0.23))
    path = write(dem, tmp_path / "dem.nc")
    out = calibrate.write_measured(
        path, tmp_path / "measured.nc", horizontal_point=horizontal_file(tmp_path), t_end=6.0, **MC
    )
    ds = cube.open_run(out)
    point = dict(fill=0.26, beta=7.5, length=0.012)
    assert cube.CONTRACTS["mc_measured"].check(ds) == point
    # the DEM point's measured gamma, fill and avalanche, nothing fitted: in the attributes and the run;
    # sigma is the inclined drum's own spread about its step line (0.07); the horizontal drum's (0.02) is recorded
    measured = dict(
        fill=0.23, gamma=29.0, mixing="tabulated", sigma=0.07, transit_t0=0.4, transit_slope=12.0, step_offset=0.005,
        step_slope=0.25, transit_kappa=30.0, transit_noise=0.3, step_width=1.2,
    )  # fmt: skip
    assert {k: ds.attrs[k if k == "mixing" else f"mc_{k}"] for k in measured} == measured
    assert ds.attrs["horizontal_sigma"] == 0.02
    assert ds.attrs["start"] == "renewal"  # the cycles' equilibrium renewal state, as the DEM's record is
    direct = simulate(
        beta=7.5,
        particles=MC["particles"],
        seed=cube.point_seed(9, point),
        t_end=6.0,
        dt_out=DT,
        landing_table=str(path),
        landing_variable="cycle_landing_density",
        start="renewal",
        **measured,
    )
    np.testing.assert_array_equal(ds["rmsd"].values, direct["rmsd"].values)
    assert np.all(np.isfinite(ds["rmsd"].values)) and ds["rmsd"].values[-1] > 0


@pytest.mark.parametrize(
    "missing", ["cycle_landing_density", "cycle_excess_t0_dem", "cycle_step_spread_dem", "cycle_step_width_dem"]
)
def test_a_dem_point_without_its_measured_avalanche_is_a_one_line_error(tmp_path, missing):
    dem = with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, beta=7.5)).drop_vars(missing)
    path = write(dem, tmp_path / "dem.nc")
    for write_fn in (calibrate.write_measured, calibrate.write_p_fit):
        # the DEM point contract itself requires them now: 'dem.nc: not a DEM point file: variable ... missing'
        with pytest.raises(ValueError, match=rf"dem.nc: (not a DEM point file: )?variable '{missing}' missing") as err:
            write_fn(path, tmp_path / "out.nc", t_end=6.0, **MC) if write_fn is calibrate.write_measured else write_fn(
                path, tmp_path / "out.nc", **MC
            )
        assert "\n" not in str(err.value)
    assert not (tmp_path / "out.nc").exists()


@pytest.mark.parametrize(
    "horizontal, message",
    [
        (dict(beta=7.5), r"h.nc: beta = 7.5 degree: the measured Monte Carlo records the sigma of the horizontal"),
        (dict(fill=0.5), r"h.nc: fill = 0.5, but the DEM point .*dem.nc has fill = 0.26: the horizontal drum must be"),
        (dict(length=0.024), r"h.nc: length = 0.024, but .* has length = 0.012"),
        (None, r"dem.nc: beta = 7.5 degree: the measured Monte Carlo records the sigma of the horizontal drum"),
    ],
)
def test_the_horizontal_drum_must_be_the_one_of_the_same_fill_and_length(tmp_path, horizontal, message):
    path = write(with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, beta=7.5)), tmp_path / "dem.nc")
    h = None
    if horizontal is not None:
        axes = dict(dict(beta=0.0), **horizontal)
        h = write(with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, **axes)), tmp_path / "h.nc")
    for write_fn, kw in ((calibrate.write_measured, dict(t_end=6.0)), (calibrate.write_p_fit, {})):
        with pytest.raises(ValueError, match=message) as err:
            write_fn(path, tmp_path / "out.nc", horizontal_point=h, **kw, **MC)
        assert "\n" not in str(err.value)
    assert not (tmp_path / "out.nc").exists()


def test_fit_p_is_the_exact_minimum_of_the_piecewise_quadratic():
    grid = np.linspace(0.0, 1.0, 11)
    rng = np.random.default_rng(2)
    curves = np.cumsum(rng.random((11, 30)), axis=0)  # monotone in p
    for p in (0.0, 0.37, 0.5, 1.0):
        k = min(int(p * 10), 9)
        s = p * 10 - k
        g = (1 - s) * curves[k] + s * curves[k + 1]
        assert calibrate.fit_p(g, curves, grid) == pytest.approx(p, abs=1e-12)
    assert calibrate.fit_p(curves[0] - 5.0, curves, grid) == 0.0  # below every node: the end
    g = (curves[3] + curves[4]) / 2
    g[::3] = np.nan  # NaN lags are skipped
    assert calibrate.fit_p(g, curves, grid) == pytest.approx(0.35, abs=1e-12)


def test_p_fit_recovers_a_known_p_and_its_segment_error(tmp_path):
    """The DEM's RMSD made of the Monte Carlo itself at p = 0.37 (between the fit's nodes, as it
    interpolates) and its two segments at 0.30 and 0.44: p_fit = 0.37, se = std / sqrt(2) = 0.07."""
    base = with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, beta=7.5, gamma=29.0))
    path = write(base, tmp_path / "base.nc")
    h_path = horizontal_file(tmp_path)
    h = cube.open_run(h_path)
    curves = np.array(
        [
            run(calibrate.measured_params(base, path, t_end=6.0, mixing_p=q, horizontal=h, **MC))["rmsd"].values
            for q in np.linspace(0, 1, 11)
        ]
    )

    def at(p):
        k = min(int(p * 10 + 1e-9), 9)
        s = p * 10 - k
        return (1 - s) * curves[k] + s * curves[k + 1]

    dem = with_avalanche(dem_point(at(0.37), [at(0.30), at(0.44)], beta=7.5, gamma=29.0))
    out = calibrate.write_p_fit(write(dem, tmp_path / "dem.nc"), tmp_path / "fit.nc", horizontal_point=h_path, **MC)
    ds = cube.open_run(out)
    assert cube.CONTRACTS["p_fit"].check(ds) == dict(fill=0.26, beta=7.5, length=0.012)
    assert float(ds["p_fit"]) == pytest.approx(0.37, abs=1e-9)
    assert float(ds["p_fit_err"]) == pytest.approx(0.07, abs=1e-9)
    np.testing.assert_allclose(ds["rmsd"].values, at(0.37), rtol=1e-9)
    assert ds.attrs["mixing"] == "partial" and ds.attrs["segments"] == 2


def test_the_cube_gathers_rmsd_mc_measured_and_p_fit_on_the_dem_axes(tmp_path):
    files = []
    small = dict(MC, particles=200)
    for beta in (0.0, 7.5):
        dem = with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, beta=beta))
        path = write(dem, tmp_path / f"dem_{beta}.nc")
        h = tmp_path / "dem_0.0.nc"
        files.append(calibrate.write_measured(path, tmp_path / f"m_{beta}.nc", horizontal_point=h, t_end=6.0, **small))
        files.append(calibrate.write_p_fit(path, tmp_path / f"p_{beta}.nc", horizontal_point=h, **small))
    c = cube.build_cube(files)
    assert c["rmsd_mc_measured"].dims == ("fill", "beta", "length", "t")
    assert c["p_fit"].dims == ("fill", "beta", "length") and c["p_fit_err"].dims == c["p_fit"].dims
    assert c["rmsd_mc_p_fit"].dims == ("fill", "beta", "length", "t")
    for name in ("rmsd_mc_measured", "p_fit", "p_fit_err", "rmsd_mc_p_fit"):
        assert c[name].attrs["units"] and c[name].attrs["long_name"], name
    assert np.all(np.isfinite(c["p_fit"].values)) and np.all((c["p_fit"] >= 0) & (c["p_fit"] <= 1))
    xr.testing.assert_equal(c["t"], cube.open_run(files[0])["t"])


def test_the_files_derived_from_a_dem_point_carry_its_wall_and_its_seed(tmp_path):
    """A DEM point that states its wall (rougheners) passes it to its calibration, matched and measured
    Monte Carlo, so that the cube puts them on the wall's axis; the seeds do not depend on the wall."""
    _, unit = unit_curve()
    u = unit["rmsd"].values
    cal = {
        n: calibrate.calibration(dem_point(0.04**2 * u, [0.04**2 * u] * 2).assign_attrs(rougheners=n), **MC)
        for n in (0, 52)
    }
    assert [cube.CONTRACTS["cal"].check(c)["rougheners"] for c in cal.values()] == [0.0, 52.0]
    dem = {n: with_avalanche(dem_point(u, [u, u], beta=7.5, gamma=29.0)).assign_attrs(rougheners=n) for n in (0, 52)}
    flat = {  # each wall's horizontal drum, whose passages give the measured Monte Carlo's sigma
        n: with_avalanche(dem_point(u, [u, u], beta=0.0), sigma_cycle_dem=0.02).assign_attrs(rougheners=n)
        for n in (0, 52)
    }
    for n in (0, 52):
        matched = calibrate.matched(dem[n], cal[n], "none", t_end=6.0, **MC)
        path = write(dem[n], tmp_path / f"dem{n}.nc")
        measured = calibrate.measured(dem[n], path, t_end=6.0, horizontal=flat[n], **MC)
        point = dict(fill=0.26, beta=7.5, length=0.012, rougheners=float(n))
        assert cube.CONTRACTS["mc_matched"].check(matched) == {**point, "mixing": "none"}
        assert cube.CONTRACTS["mc_measured"].check(measured) == point
        assert matched.attrs["seed"] == cube.point_seed(9, dict(fill=0.26, beta=7.5, length=0.012, mixing="none"))
    with pytest.raises(ValueError, match="rougheners"):
        calibrate.matched(dem[0], cal[52], "none", t_end=6.0, **MC)
    with pytest.raises(
        ValueError, match=r"rougheners = 52, but the DEM point .* has rougheners = 0: .* same fill, length and wall"
    ):
        calibrate.measured(dem[0], tmp_path / "dem0.nc", t_end=6.0, horizontal=flat[52], **MC)
    with pytest.raises(ValueError, match="rougheners"):
        calibrate.matched(
            dem[0], calibrate.calibration(dem_point(0.04**2 * u, [0.04**2 * u] * 2), **MC), "none", t_end=6.0, **MC
        )


def test_the_residence_times_of_the_measured_monte_carlo_gather_beside_the_monte_carlos(tmp_path):
    """The kilns' RTD, mean residence time, D_ax and Pe of a DEM point's measured Monte Carlo: the
    same inputs and seed as its RMSD run (the same particles' histories), on the DEM's axes and the
    kiln's, under the cube names <v>_mc_measured."""
    settings = dict(lengths=(0.2, 0.5), particles=300, theta_max=3.0, theta_bins=60, base_seed=9, radius=0.05)
    settings["rps"] = 1 / 12
    runs = []
    for fill in (0.26, 0.5):
        dem = with_avalanche(dem_point(np.zeros(N_T), [np.zeros(N_T)] * 2, beta=7.5, gamma=29.0, fill=fill))
        path = write(dem, tmp_path / f"dem{fill}.nc")
        h_path = horizontal_file(tmp_path, fill=fill)
        out = calibrate.write_measured_residence(path, tmp_path / f"rtd{fill}.nc", horizontal_point=h_path, **settings)
        out = cube.open_run(out)
        assert cube.CONTRACTS["rtd_measured"].check(out) == dict(fill=fill, beta=7.5, length=0.012)
        h = cube.open_run(h_path)
        p = calibrate.measured_residence_params(dem, path, horizontal=h, **settings)
        rmsd_run = calibrate.measured_params(dem, path, t_end=6.0, horizontal=h, **MC)
        assert (p.seed, p.mixing, p.landing_table, p.fill, p.gamma) == (
            rmsd_run.seed, "tabulated", str(path), 0.24, 29.0
        )  # fmt: skip
        # the measured avalanche of the RMSD run: the point's own step line, spread and timing, the step's width
        fields = ("sigma", "transit_t0", "transit_slope", "step_offset", "transit_kappa", "step_width", "start")
        want = (0.07, 0.4, 12.0, 0.005, 30.0, 1.2, "renewal")
        assert tuple(getattr(p, f) for f in fields) == tuple(getattr(rmsd_run, f) for f in fields) == want
        assert out.attrs["mc_transit_t0"] == 0.4 and out.attrs["mixing"] == "tabulated"
        assert 0.0 < float(out["exited"].sel(kiln_length=0.2)) <= 1.0
        runs.append((None, out))
    part = cube.gather(runs, "rtd_measured")
    assert part["rtd_mc_measured"].dims == ("fill", "beta", "length", "kiln_length", "theta")
    for name in ("mean_residence_mc_measured", "d_ax_mc_measured", "peclet_mc_measured"):
        assert part[name].dims == ("fill", "beta", "length", "kiln_length"), name
        assert part[name].attrs["units"] and "measured avalanche" in part[name].attrs["long_name"]
    assert np.isfinite(part["peclet_mc_measured"].sel(fill=0.26, kiln_length=0.5)).all()


@pytest.mark.parametrize(
    "blank",
    [
        dict(cycle_excess_t0_dem=np.nan),
        dict(cycle_excess_slope_dem=np.nan),
        dict(landing=True),
        dict(landing="diagonal"),
        dict(horizontal_sigma=np.nan),
    ],
)
def test_a_dem_point_with_too_few_passages_gives_nan_files_not_a_failed_dag(tmp_path, blank):
    """A drum whose record held too few passages (a sliding smooth wall: NaN t_s law, an empty
    landing table, or a NaN sigma in its horizontal drum) gets files of the usual shape, every value
    NaN and the reason in their attributes, so the cube is still built; a measured point is marked 1.
    A table of few cycles whose bins land only in themselves (diagonal) has no unique stationary law,
    so no stationary start: the same."""
    table = {True: np.full((20, 20), np.nan), "diagonal": diagonal_table(20)}.get(blank.get("landing"))
    values = {k: v for k, v in blank.items() if k.endswith("_dem")}
    dem = with_avalanche(dem_point(np.full(N_T, 1e-6), [np.full(N_T, 1e-6)] * 2, beta=7.5), table, **values)
    path = write(dem, tmp_path / "dem.nc")
    h = horizontal_file(tmp_path, sigma=blank.get("horizontal_sigma", 0.02))
    rtd = dict(lengths=(0.2,), particles=50, theta_max=3.0, theta_bins=10, base_seed=9, radius=0.05, rps=1 / 12)
    files = [
        calibrate.write_measured(path, tmp_path / "m.nc", horizontal_point=h, t_end=6.0, **MC),
        calibrate.write_p_fit(path, tmp_path / "p.nc", horizontal_point=h, **MC),
        calibrate.write_measured_residence(path, tmp_path / "r.nc", horizontal_point=h, **rtd),
    ]
    for f in files:
        ds = cube.open_run(f)
        assert ds.attrs["measured_avalanche"] == 0 and "no measured avalanche" in ds.attrs["comment"]
        floats = [v for v in ds.data_vars.values() if np.issubdtype(v.dtype, np.floating)]
        assert floats and all(np.isnan(v.values).all() for v in floats)
    c = cube.build_cube(files[:2])
    assert np.isnan(c["rmsd_mc_measured"]).all() and np.isnan(c["p_fit"]).all()
    good = with_avalanche(dem_point(np.full(N_T, 1e-6), [np.full(N_T, 1e-6)] * 2, beta=7.5))
    good_path = write(good, tmp_path / "good.nc")
    out = calibrate.write_measured(good_path, tmp_path / "g.nc", horizontal_point=h, t_end=6.0, **MC)
    assert cube.open_run(out).attrs["measured_avalanche"] == (0 if "horizontal_sigma" in blank else 1)
