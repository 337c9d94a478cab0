"""The results cube (rotdisp.cube): grid points, per-point seeds, the point contract, gathering, merging, Eq. 12.

Runs come from rotdisp.montecarlo.simulate with few particles and a short time grid (the cube
code only moves numbers; the model's own accuracy is tested in test_mc_model.py). Comparisons
of gathered values with the runs they came from are exact: gathering copies numbers.
"""

import hashlib
import itertools
import math
import subprocess
import sys

import helpers
import numpy as np
import pytest
import xarray as xr
from helpers import assert_units_and_long_names, dem_point_attrs

from rotdisp import cube, geometry
from rotdisp.io import write_netcdf
from rotdisp.montecarlo import simulate

GRID = dict(fill=[0.5, 0.26], beta=[5, 7.5], gamma=[28], mixing=["perfect", "none"], sigma=[0, 0.055])
RUN = dict(particles=500, t_end=3.0, dt_out=0.5)


def run_at(point, seed=None, **kw):
    seed = cube.point_seed(1, point) if seed is None else seed
    return simulate(**cube.canonical_point(point), seed=seed, **{**RUN, **kw})


@pytest.fixture(scope="module")
def runs():
    return [(p, run_at(p)) for p in cube.grid_points(GRID)]


@pytest.fixture(scope="module")
def gathered(runs):
    return cube.gather(runs, "mc")


# ---------------------------------------------------------------- grid points
def test_grid_points_is_the_sorted_cross_product_with_canonical_values():
    points = cube.grid_points(GRID)
    assert len(points) == 2 * 2 * 1 * 2 * 2
    assert points[0] == dict(fill=0.26, beta=5.0, gamma=28.0, mixing="none", sigma=0.0)
    assert all(type(p["beta"]) is float and type(p["mixing"]) is str for p in points)
    expected = list(itertools.product([0.26, 0.5], [5.0, 7.5], [28.0], ["none", "perfect"], [0.0, 0.055]))
    assert [tuple(p[d] for d in cube.MC_DIMS) for p in points] == expected


@pytest.mark.parametrize(
    "grid, word",
    [
        ({**GRID, "beta": []}, "grid.beta"),
        ({**GRID, "beta": [5, 5.0]}, "repeats"),
        ({k: v for k, v in GRID.items() if k != "sigma"}, "grid.sigma"),
        ({**GRID, "omega": [1]}, "omega"),
        ({**GRID, "mixing": [1]}, "mixing"),
        ({**GRID, "fill": ["a"]}, "fill"),
    ],
)
def test_grid_points_rejects_bad_grids_naming_the_axis(grid, word):
    with pytest.raises(ValueError, match=word):
        cube.grid_points(grid)


def test_point_label_is_exact_and_ignores_int_float_spelling():
    a = dict(fill=0.26, beta=5, gamma=28, mixing="none", sigma=0)
    b = dict(fill=0.26, beta=5.0, gamma=28.0, mixing="none", sigma=0.0)
    assert cube.point_label(a) == cube.point_label(b) == "fill=0.26,beta=5.0,gamma=28.0,mixing=none,sigma=0.0"
    c = dict(b, fill=0.26 + 2**-52)  # the next float after 0.26 is another point
    assert cube.point_label(c) != cube.point_label(b)


# ---------------------------------------------------------------- seeds
def test_point_seed_follows_its_documented_recipe():
    """Independent recomputation: SeedSequence([base, 8 little-endian words of SHA-256(label)]), 2 x uint32."""
    point = dict(fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.055)
    label = "fill=0.26,beta=7.5,gamma=28.0,mixing=perfect,sigma=0.055"
    digest = hashlib.sha256(label.encode()).digest()
    words = [int.from_bytes(digest[k : k + 4], "little") for k in range(0, 32, 4)]
    hi, lo = np.random.SeedSequence([42, *words]).generate_state(2, dtype=np.uint32)
    assert cube.point_seed(42, point) == ((int(hi) << 31) ^ int(lo)) & (2**63 - 1)


def test_point_seeds_are_distinct_in_range_and_independent_of_the_rest_of_the_grid():
    big = {**GRID, "beta": [2.5, 5, 7.5, 10], "gamma": [24, 28, 32]}
    seeds = {cube.point_label(p): cube.point_seed(7, p) for p in cube.grid_points(big)}
    assert len(set(seeds.values())) == len(seeds)
    assert all(0 <= s < 2**63 for s in seeds.values())
    for p in cube.grid_points(GRID):  # same point, smaller grid: same seed
        assert cube.point_seed(7, p) == seeds[cube.point_label(p)]
    p = cube.grid_points(GRID)[0]
    assert cube.point_seed(8, p) != cube.point_seed(7, p)


@pytest.mark.parametrize("base", [-1, 2**63, 2.5, True])
def test_a_base_seed_the_cube_cannot_store_is_refused_naming_it(base):
    """The cube keeps the base seed as a 64-bit integer attribute: 2^63 passed every check and failed
    only in the cube job, after every run."""
    with pytest.raises(ValueError, match=r"^base_seed = .* must be an integer in \[0, 2\^63 - 1\]$"):
        cube.point_seed(base, dict(fill=0.26, beta=7.5, gamma=28.0, mixing="none", sigma=0.0))
    assert 0 <= cube.point_seed(2**63 - 1, dict(fill=0.26, beta=7.5, gamma=28.0, mixing="none", sigma=0.0)) < 2**63


def test_point_seed_is_the_same_in_a_fresh_interpreter_with_another_hash_seed():
    p = dict(fill=0.5, beta=10.0, gamma=32.0, mixing="none", sigma=0.0)
    code = (
        "from rotdisp.cube import point_seed; "
        "print(point_seed(3, dict(fill=0.5, beta=10.0, gamma=32.0, mixing='none', sigma=0.0)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONHASHSEED": "12345", "PATH": ""},
    )
    assert int(out.stdout) == cube.point_seed(3, p)


@pytest.mark.parametrize("base", [-1, 1.5, True])
def test_point_seed_rejects_bad_base_seed(base):
    with pytest.raises(ValueError, match="base_seed"):
        cube.point_seed(base, cube.grid_points(GRID)[0])


# ---------------------------------------------------------------- gather
def test_gather_layout_units_and_values(runs, gathered):
    c = gathered
    assert dict(c.sizes) == dict(fill=2, beta=2, gamma=1, mixing=2, sigma=2, t=7)
    for v in ("rmsd_mc", "mean_dz_mc", "rmsd_se_mc", "mean_dz_se_mc", "avalanches_mc"):
        assert c[v].dims == cube.MC_DIMS + ("t",)
    extra = [v for v in runs[0][1].data_vars if v not in cube.CONTRACTS["mc"].series]
    for v in extra:
        assert c[f"{v}_mc"].dims == cube.MC_DIMS + ("t",)
    assert c["tan_alpha"].dims == ("beta", "gamma")
    assert c["tn"].dims == ("t",)
    assert_units_and_long_names(c)
    for p, ds in runs:
        at = c.sel(p)
        np.testing.assert_array_equal(at["rmsd_mc"].values, ds["rmsd"].values)
        for v in list(cube.CONTRACTS["mc"].series) + extra:
            np.testing.assert_array_equal(at[f"{v}_mc"].values, ds[v].values)
        assert int(at["seed_mc"]) == ds.attrs["seed"] == cube.point_seed(1, p)
    for b, g in itertools.product([5.0, 7.5], [28.0]):
        assert float(c["tan_alpha"].sel(beta=b, gamma=g)) == geometry.tan_alpha(b, g)
    assert c.attrs["particles_mc"] == RUN["particles"] and c.attrs["radius_mc"] == 0.05
    np.testing.assert_allclose(c["tn"].values, c["t"].values / 12.0, rtol=1e-12)


def test_gather_does_not_depend_on_run_order(runs, gathered):
    shuffled = cube.gather(list(reversed(runs)), "mc")
    xr.testing.assert_identical(shuffled, gathered)


def test_gather_rejects_incomplete_duplicated_or_misfiled_runs(runs):
    with pytest.raises(ValueError, match="complete grid"):
        cube.gather(runs[1:], "mc")
    with pytest.raises(ValueError, match="complete grid"):
        cube.gather(runs + runs[:1], "mc")
    (p0, d0), (p1, d1) = runs[0], runs[1]
    with pytest.raises(ValueError, match="filed under"):
        cube.gather([(p0, d1), (p1, d0)] + runs[2:], "mc")
    with pytest.raises(ValueError, match="no Monte Carlo model point files"):
        cube.gather([], "mc")


def test_gather_rejects_runs_that_differ_in_time_grid_or_particles_or_variables(runs):
    p0 = runs[0][0]
    with pytest.raises(ValueError, match="lacks variable 'extra'"):
        cube.gather([(p0, runs[0][1].assign(extra=runs[0][1]["rmsd"]))] + runs[1:], "mc")
    with pytest.raises(ValueError, match="time grid"):
        cube.gather([(p0, run_at(p0, t_end=2.0))] + runs[1:], "mc")
    with pytest.raises(ValueError, match="particles"):
        cube.gather([(p0, run_at(p0, particles=400))] + runs[1:], "mc")


def test_cube_survives_a_netcdf_round_trip(gathered, tmp_path):
    path = write_netcdf(cube.combine({"mc": gathered}, {"base_seed_mc": 1}), tmp_path / "rmsd.nc")
    with xr.open_dataset(path) as back:
        back.load()
    assert list(back["mixing"].values) == ["none", "perfect"]
    xr.testing.assert_allclose(back["rmsd_mc"], gathered["rmsd_mc"], rtol=0, atol=0)
    assert back.attrs["models"] == "mc" and back.attrs["base_seed_mc"] == 1
    assert back["seed_mc"].dtype == np.int64


# ---------------------------------------------------------------- the point contract, a second model
def dem_point(fill, beta, length, n_t=4, dt_out=0.5, **attrs):
    """A synthetic point file in the DEM's contract (values derived from the point, so a misplaced
    value would show)."""
    t = cube.time_grid(dt_out, n_t)
    series = {"rmsd": "m2", "mean_dz": "m", "rmsd_se": "m2", "mean_dz_se": "m"}
    data = {
        v: ("t", (fill + beta + 10 * length + k) * (1.0 + t), {"units": u, "long_name": v})
        for k, (v, u) in enumerate(series.items())
    }
    data.update(
        gamma=((), 28.0 + fill + beta, {"units": "degree", "long_name": "angle of repose"}),
        fill=((), 0.9 * fill, {"units": "1", "long_name": "fill the bed has"}),
        axial_velocity=((), 1e-3 * beta, {"units": "m s-1", "long_name": "axial velocity"}),
    )
    layer, layer_coords = helpers.layer_variables(offset=fill + beta + 10 * length)
    data.update(layer)
    base = dem_point_attrs(
        dt_out=dt_out, fill=fill, beta=beta, length=length, n_particles=100, segment=1.5, segments=2, seed=3
    )
    coords = {"t": ("t", t, {"units": "s", "long_name": "lag"}), "tn": ("t", t / 12, {"units": "1", "long_name": "tn"})}
    return xr.Dataset(data, coords={**coords, **layer_coords}, attrs={**base, **attrs})


DEM_GRID = dict(fill=[0.26, 0.5], beta=[0.0, 7.5], length=[0.012, 0.021])


@pytest.fixture(scope="module")
def dem_runs():
    return [(p, dem_point(**p)) for p in cube.grid_points(DEM_GRID, cube.MODEL_DIMS["dem"])]


def test_a_dem_like_point_file_gathers_on_fill_beta_length_beside_the_monte_carlo(dem_runs, gathered, tmp_path):
    """The DEM's inputs (fill, beta, L) are its axes; its measured gamma and fill are variables on them;
    its shorter time record is NaN after its last lag on the shared t (same dt_out)."""
    paths = []
    for p, ds in dem_runs:
        paths.append(write_netcdf(ds, tmp_path / f"{cube.point_name(p)}.nc"))
    mc_files = [write_netcdf(ds, tmp_path / f"mc_{k}.nc") for k, (_, ds) in enumerate(gathered_runs())]
    both = cube.build_cube(
        paths + mc_files,
        config={"models": ["mc", "dem"], "cylinder": {"radius": 0.05, "rps": 1 / 12}, "mc": {"particles": 500}},
    )
    assert both["rmsd_dem"].dims == ("fill", "beta", "length", "t")
    assert (
        both["gamma_dem"].dims == both["fill_dem"].dims == both["axial_velocity_dem"].dims == ("fill", "beta", "length")
    )
    assert both["rmsd_mc"].dims == cube.MC_DIMS + ("t",)
    assert both.sizes["t"] == gathered.sizes["t"] == 7  # the longer (Monte Carlo) record
    for p, ds in dem_runs:
        at = both.sel(p)
        np.testing.assert_array_equal(at["rmsd_dem"].values[:4], ds["rmsd"].values)
        assert np.isnan(at["rmsd_dem"].values[4:]).all()
        assert float(at["gamma_dem"]) == float(ds["gamma"]) and float(at["fill_dem"]) == float(ds["fill"])
    assert both["gamma_dem"].attrs["units"] == "degree" and both["length"].attrs["units"] == "m"
    # the flowing layer: scalars and variables on their own coordinates, named as in the point files
    assert both["landing_density"].dims == ("fill", "beta", "length", "w1_frac", "w2_frac")
    assert both["velocity_profile_dem"].dims == ("fill", "beta", "length", "layer_depth")
    assert both["passage_corr_dem"].dims == ("fill", "beta", "length")
    for p, ds in dem_runs:
        at = both.sel(p)
        for v in ("landing_density", "velocity_profile_dem", "passage_corr_dem", "transit_slope_dem"):
            np.testing.assert_array_equal(at[v].values, ds[v].values)
    assert both["w1_frac"].attrs["units"] == "1" and both["transit_slope_dem"].attrs["units"] == "s m-1"

    assert both.attrs["models"] == "mc dem" and (both["n_particles_dem"].sel(beta=[0.0, 7.5]).values == 100).all()
    assert "rmsd_dem_err" in both and "rmsd_se_dem" not in both
    assert both.attrs["radius"] == 0.05 and both.attrs["particles_mc"] == 500 and "config" in both.attrs
    # the axes are joined: the DEM's horizontal drum adds beta = 0, where the Monte Carlo has no point
    assert list(both["beta"].values) == [0.0, 5.0, 7.5] and np.isnan(both["rmsd_mc"].sel(beta=0.0)).all()
    np.testing.assert_array_equal(both["rmsd_mc"].sel(beta=gathered["beta"]).values, gathered["rmsd_mc"].values)


def test_dem_points_with_different_layer_bins_are_refused(dem_runs):
    """Points whose flowing-layer coordinates differ (other analysis bins) cannot share a cube."""
    runs = [(p, ds.copy()) for p, ds in dem_runs]
    depth = runs[-1][1]["layer_depth"]
    runs[-1] = (runs[-1][0], runs[-1][1].assign_coords(layer_depth=(depth * 2).assign_attrs(depth.attrs)))
    with pytest.raises(ValueError, match="different coordinate 'layer_depth'"):
        cube.gather(runs, "dem")


def gathered_runs():
    return [(p, run_at(p)) for p in cube.grid_points(GRID)]


def test_the_contract_names_the_file_and_everything_wrong_with_it(dem_runs, tmp_path):
    bad = dem_runs[0][1].drop_vars(["gamma"]).drop_attrs()
    bad = bad.assign_attrs(model="dem", dt_out=0.5)
    bad["rmsd"].attrs["units"] = "m"
    path = write_netcdf(bad, tmp_path / "bad.nc")
    with pytest.raises(ValueError) as err:
        cube.build_cube([path])
    msg = str(err.value)
    assert str(path) in msg and "not a DEM point file" in msg
    for word in ("'gamma' missing", "units 'm', expected 'm2'", "'fill'", "'length'", "'rotdisp_version'"):
        assert word in msg, word


@pytest.mark.parametrize(
    "change, word",
    [
        (lambda ds: ds.assign_coords(t=ds["t"] * 1.01), "t is not the grid"),
        (lambda ds: ds.assign_attrs(model="lammps"), "not one of"),
        (lambda ds: ds.assign_attrs(beta="steep"), "beta"),
    ],
)
def test_the_contract_refuses_a_wrong_time_grid_model_or_axis_value(dem_runs, tmp_path, change, word):
    path = write_netcdf(change(dem_runs[0][1]), tmp_path / "x.nc")
    with pytest.raises(ValueError, match=word):
        cube.build_cube([path])


def test_gather_refuses_a_point_file_that_is_not_a_file(tmp_path):
    (tmp_path / "empty.nc").write_bytes(b"")
    for path in (tmp_path / "missing.nc", tmp_path / "empty.nc", tmp_path):
        with pytest.raises(ValueError, match="point file"):
            cube.build_cube([path])


def test_dem_points_filed_under_another_point_or_on_the_wrong_axes_are_refused(dem_runs):
    (p0, d0), (p1, d1) = dem_runs[:2]
    with pytest.raises(ValueError, match="filed under"):
        cube.gather([(p0, d1), (p1, d0)] + dem_runs[2:], "dem")
    with pytest.raises(ValueError, match="span exactly"):
        cube.gather(dem_runs, "dem", dims=("fill", "beta", "gamma"))


# ---------------------------------------------------------------- Eq. 12
def test_scaled_rmsd_divides_by_tan2_alpha_R2(gathered):
    s = cube.scaled_rmsd(gathered)
    p = dict(fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.0)
    want = gathered["rmsd_mc"].sel(p).values / (geometry.tan_alpha(7.5, 28.0) ** 2 * 0.05**2)
    np.testing.assert_allclose(s.sel(p).values, want, rtol=1e-14)
    assert s.attrs["units"] == "1"


def test_same_seed_runs_collapse_exactly_under_eq12_scaling():
    """With sigma = 0 a particle's path depends on (beta, gamma) only through the factor tan(alpha)
    of every step (Eq. 7), so runs with one seed at different (beta, gamma) scale onto one curve to
    rounding (1e-12 relative), and the raw RMSD differ by the ratio of tan^2 alpha."""
    grid = dict(fill=[0.26], beta=[2.5, 10.0], gamma=[24.0, 32.0], mixing=["perfect"], sigma=[0.0])
    c = cube.gather([(p, run_at(p, seed=99)) for p in cube.grid_points(grid)], "mc")
    s = cube.scaled_rmsd(c).isel(fill=0, mixing=0, sigma=0).values.reshape(4, -1)
    assert np.ptp(s[:, 1:], axis=0).max() <= 1e-12 * s[:, 1:].max()
    raw = c["rmsd_mc"].isel(fill=0, mixing=0, sigma=0).values.reshape(4, -1)
    assert raw[:, -1].max() > 4 * raw[:, -1].min()  # tan^2 alpha varies by more than 4x on this grid
    assert math.isclose(
        raw[1, -1] / raw[0, -1], (geometry.tan_alpha(2.5, 32.0) / geometry.tan_alpha(2.5, 24.0)) ** 2, rel_tol=1e-9
    )


def test_every_model_has_one_contract_with_its_names_and_axes_in_the_gathering_order():
    from rotdisp.points.contract import MODEL_NAMES
    from rotdisp.points.grid import MODEL_DIMS

    assert list(cube.CONTRACTS) == list(MODEL_NAMES)
    for model, c in cube.CONTRACTS.items():
        assert (c.model, c.model_attr, c.title) == (model, *MODEL_NAMES[model])
        assert c.dims == MODEL_DIMS.get(model, MODEL_DIMS["mc"])  # the residence times: the Monte Carlo's points


# ---------------------------------------------------------------- the DEM's wall, an optional axis
def walled(dem_runs, walls):
    """The DEM points of ``dem_runs`` once per wall in ``walls``, each file stating its wall (as the
    DEM analysis writes it, from the trajectory's n_rougheners), its values shifted by the wall."""
    out = []
    for n in walls:
        for p, ds in dem_runs:
            d = ds.copy(deep=True).assign_attrs(rougheners=n)
            d["rmsd"] = d["rmsd"] + n
            out.append(({**p, "rougheners": n}, d))
    return out


def test_the_wall_is_a_dimension_where_the_points_differ_in_it(dem_runs):
    runs = walled(dem_runs, (0, 52))
    both = cube.gather(runs, "dem")
    assert both["rmsd_dem"].dims == ("fill", "beta", "length", "rougheners", "t")
    assert both["gamma_dem"].dims == ("fill", "beta", "length", "rougheners")
    assert both["rougheners"].values.tolist() == [0.0, 52.0]
    assert both["rougheners"].attrs["units"] == "1" and "smooth" in both["rougheners"].attrs["long_name"]
    for p, ds in runs:
        np.testing.assert_array_equal(both["rmsd_dem"].sel(p).values, ds["rmsd"].values)
    # without the point it was filed under the file's own wall is read; a wrong one is refused
    assert cube.gather([(None, ds) for _, ds in runs], "dem").identical(both)
    (p0, d0), (p1, d1) = runs[0], runs[len(dem_runs)]
    with pytest.raises(ValueError, match="filed under"):
        cube.gather([(p0, d1), (p1, d0)] + runs[1 : len(dem_runs)] + runs[len(dem_runs) + 1 :], "dem")
    with pytest.raises(ValueError, match="complete grid"):
        cube.gather(runs[1:], "dem")


def test_one_wall_for_every_point_leaves_the_cube_as_before_with_the_wall_as_a_scalar(dem_runs):
    """A sweep that does not sweep the wall: the DEM's variables keep their axes and values, and the
    scalar ``rougheners`` says which wall they had; points that do not state it gather as before."""
    before = cube.gather(dem_runs, "dem")
    one = cube.gather(
        [({k: v for k, v in p.items() if k != "rougheners"}, ds) for p, ds in walled(dem_runs, (0,))], "dem"
    )
    assert "rougheners" not in before
    assert one["rougheners"].dims == () and int(one["rougheners"]) == 0
    assert one["rougheners"].attrs["units"] == "1" and one["rougheners"].attrs["long_name"]
    xr.testing.assert_identical(one.drop_vars("rougheners"), before)
    mixed = dem_runs[:1] + walled(dem_runs, (52,))[1:]
    with pytest.raises(ValueError, match="does not state 'rougheners'"):
        cube.gather([(None, ds) for _, ds in mixed], "dem")


def test_the_wall_does_not_enter_the_seed_and_names_the_point():
    rough = {"fill": 0.26, "beta": 7.5, "length": 0.012, "rougheners": 52}
    smooth = dict(rough, rougheners=0)
    plain = {k: v for k, v in rough.items() if k != "rougheners"}
    assert cube.point_seed(3, rough) == cube.point_seed(3, smooth) == cube.point_seed(3, plain)
    assert cube.point_name(smooth) == "fill~0.26_beta~7.5_length~0.012_rougheners~0.0"
    assert cube.point_from_name(cube.point_name(smooth)) == {**smooth, "rougheners": 0.0}
