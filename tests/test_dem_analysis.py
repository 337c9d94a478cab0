"""Tests of the DEM trajectory analysis (rotdisp.dem.analysis, .plots, .analysis_cli).

Every test builds a synthetic trajectory in the DEM contract's format whose
answer is known in closed form (or by an independent numpy computation), so the
analysis is tested without running the engine.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import brentq

from rotdisp import geometry
from rotdisp.dem import analysis as A, plots, rmsd

R = 0.05  # cylinder radius [m] (Table 1)
BETA = 7.5  # inclination [degree] (Table 1)
RPS = 1.0 / 12.0  # rotation speed [1/s] (Table 1)
D = 0.003  # nominal diameter [m] (Table 1)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def contract_attrs(**over) -> dict:
    attrs = dict(
        radius=R,
        length=0.021,
        beta=BETA,
        rps=RPS,
        fill=0.26,
        n_rougheners=52,
        roughener_diameter=D,
        roughener_phase0=0.1,
        d=D,
        fill_measured=0.26,
    )
    attrs.update(over)
    return attrs


def make_traj(x, y, z, dt=0.1, t0=40.0, diameter=None, dtype=np.float64, **attrs) -> xr.Dataset:
    """A trajectory Dataset in the contract's layout (first frame at the warm-up time t0)."""
    n_t, n_p = np.shape(z)
    if diameter is None:
        diameter = np.full(n_p, D)
    v = {"units": "m"}
    return xr.Dataset(
        {
            "x": (("time", "particle"), np.asarray(x, dtype), {**v, "long_name": "x"}),
            "y": (("time", "particle"), np.asarray(y, dtype), {**v, "long_name": "y"}),
            "z": (("time", "particle"), np.asarray(z, dtype), {**v, "long_name": "z unwrapped"}),
            "diameter": ("particle", np.asarray(diameter, np.float64), {**v, "long_name": "diameter"}),
        },
        coords={
            "time": ("time", t0 + dt * np.arange(n_t), {"units": "s"}),
            "particle": ("particle", np.arange(n_p), {"units": "1"}),
        },
        attrs=contract_attrs(**attrs),
    )


def random_walk(n_p, n_t, sigma, drift, dt, seed):
    """z with independent Gaussian increments N(drift dt, sigma^2) per frame; x, y uniform in the disc."""
    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.normal(drift * dt, sigma, (n_t, n_p)), axis=0)
    r = R * np.sqrt(rng.uniform(0, 0.9, (n_t, n_p)))
    th = rng.uniform(0, 2 * np.pi, (n_t, n_p))
    return r * np.cos(th), r * np.sin(th), z


def write(ds: xr.Dataset, path) -> str:
    ds.to_netcdf(path)
    return str(path)


# ---------------------------------------------------------------------------- RMSD


def test_segment_rmsd_equals_direct_computation(tmp_path):
    """Independent numpy evaluation of Eq. 2 per segment, on the whole array at once, from a float32 file."""
    x, y, z = random_walk(37, 40, 1e-3, 5e-3, 0.1, seed=1)
    ds = make_traj(x, y, z, dtype=np.float32)
    path = write(ds, tmp_path / "traj.nc")
    zz = ds["z"].values.astype(np.float64)
    n, k = 12, 3  # segment 1.2 s at dt 0.1 s
    ref = np.array([np.var(zz[s * n : s * n + n + 1] - zz[s * n], axis=1) for s in range(k)])
    ref_dz = np.array([np.mean(zz[s * n : s * n + n + 1] - zz[s * n], axis=1) for s in range(k)])
    for max_bytes in (A.DEFAULT_MAX_BYTES, 1):  # one slab, and one frame per slab
        res = A.segment_rmsd(path, segment=1.2, segments=k, max_bytes=max_bytes)
        np.testing.assert_allclose(res["rmsd_segment"].values, ref, rtol=1e-12, atol=1e-20)
        np.testing.assert_allclose(res["rmsd"].values, ref.mean(0), rtol=1e-12, atol=1e-20)
        np.testing.assert_allclose(res["rmsd_se"].values, ref.std(0, ddof=1) / math.sqrt(k), rtol=1e-10, atol=1e-20)
        np.testing.assert_allclose(res["mean_dz"].values, ref_dz.mean(0), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(res["t"].values, 0.1 * np.arange(n + 1), rtol=1e-12)
    np.testing.assert_allclose(res["tn"].values, 0.1 * np.arange(n + 1) * RPS, rtol=1e-12)
    np.testing.assert_allclose(res["segment_start"].values, 40.0 + 1.2 * np.arange(k), rtol=1e-12)
    assert res["rmsd"].values[0] == 0.0
    for name in list(res.data_vars) + list(res.coords):
        assert {"units", "long_name"} <= set(res[name].attrs), name


def test_overlapping_origins_and_output_lags_equal_direct_computation(tmp_path):
    """Windows every 0.4 s within the 3 x 1.2 s span (7 origins), lags every 0.3 s: the mean is over
    all 7 windows, the standard error still that of the 3 non-overlapping segments."""
    x, y, z = random_walk(29, 40, 1e-3, 5e-3, 0.1, seed=4)
    ds = make_traj(x, y, z)
    zz = ds["z"].values
    n, k, step, stride = 12, 3, 4, 3
    origins = range(0, (k - 1) * n + 1, step)
    lags = np.arange(0, n + 1, stride)
    ref = np.array([np.var(zz[o + lags] - zz[o], axis=1) for o in origins])
    seg = np.array([np.var(zz[s * n + lags] - zz[s * n], axis=1) for s in range(k)])
    for max_bytes in (A.DEFAULT_MAX_BYTES, 1):
        res = A.segment_rmsd(ds, segment=1.2, segments=k, origin_step=0.4, dt_out=0.3, max_bytes=max_bytes)
        assert res.attrs["windows"] == 7 and res.sizes["segment"] == k
        np.testing.assert_allclose(res["rmsd"].values, ref.mean(0), rtol=1e-12, atol=1e-20)
        np.testing.assert_allclose(res["rmsd_segment"].values, seg, rtol=1e-12, atol=1e-20)
        np.testing.assert_allclose(res["rmsd_se"].values, seg.std(0, ddof=1) / math.sqrt(k), rtol=1e-10, atol=1e-20)
    np.testing.assert_array_equal(res["t"].values, np.arange(5) * 0.3)  # the cube's grid j dt_out, exactly


def test_point_dataset_satisfies_the_dem_point_contract(tmp_path):
    """The analysis of a trajectory written as a point file gathers into the cube on (fill, beta, length)."""
    from rotdisp import cube
    from rotdisp.io import write_netcdf

    bed, _ = plane_bed(800, 41, 27.0, 0.26, seed=10)
    traj = write(bed.assign_attrs(n_particles=800, seed=5, warmup=40.0, duration=4.0, dt=1e-5), tmp_path / "traj.nc")
    params = A.AnalysisParams(segment=2.0, segments=2, observation=2.0, dt_out=0.2, surface_frames=5)
    point = A.point_dataset(traj, params)
    assert cube.CONTRACTS["dem"].problems(point) == []
    path = write_netcdf(point, tmp_path / "point.nc")
    c = cube.build_cube([path])
    assert c["rmsd_dem"].dims == ("fill", "beta", "length", "t") and c.sizes["t"] == 11
    assert float(c["fill_dem"].squeeze()) == float(point["fill_surface"])
    assert (
        c.attrs["segment_dem"] == 2.0
        and int(c["n_particles_dem"].squeeze()) == 800
        and int(c["seed_dem"].squeeze()) == 5
    )
    assert abs(float(c["gamma_dem"].squeeze()) - geometry.gamma_from_psi(BETA, 27.0)) < 1.5
    # the wall of the trajectory (rotdisp dem writes n_rougheners): one for every point, a scalar of the cube
    assert c["rougheners"].dims == () and int(c["rougheners"]) == int(bed.attrs["n_rougheners"]) > 0
    walled = write(bed.assign_attrs(n_particles=800, seed=5, n_rougheners=0), tmp_path / "smooth.nc")
    smooth = A.point_dataset(walled, params)
    assert smooth.attrs["rougheners"] == 0 and cube.CONTRACTS["dem"].check(smooth)["rougheners"] == 0.0


def test_segment_rmsd_gaussian_increments_is_linear():
    """Independent Gaussian increments (sd sigma per frame): RMSD(t) = sigma^2 t / dt exactly in expectation.

    Each segment's RMSD at lag k frames is the sample variance (population form) of N
    independent N(0, k sigma^2) values: relative sd sqrt(2/N); the mean of K independent
    segments has relative sd sqrt(2/(N K)) = 0.79 % for N = 4000, K = 8. Tolerance: 5 sd
    at every lag. mean_dz = v t with sd sigma sqrt(k / (N K)): 5 sd. The standard error
    of the mean estimates sigma^2 k sqrt(2/N) / sqrt(K) up to a factor sqrt(chi2_7 / 7),
    which lies in [0.29, 1.86] with probability 0.998.
    """
    n_p, k, n, dt, sigma, v = 4000, 8, 10, 0.1, 1e-3, 2e-3
    x, y, z = random_walk(n_p, k * n + 1, sigma, v, dt, seed=2)
    res = A.segment_rmsd(make_traj(x, y, z, dt=dt), segment=n * dt, segments=k)
    lag = np.arange(n + 1)
    expect = sigma**2 * lag
    rel_sd = math.sqrt(2.0 / (n_p * k))
    np.testing.assert_array_less(np.abs(res["rmsd"].values[1:] / expect[1:] - 1.0), 5 * rel_sd)
    slope = np.polyfit(res["t"].values, res["rmsd"].values, 1)[0]
    assert abs(slope / (sigma**2 / dt) - 1.0) < 5 * rel_sd
    sd_dz = sigma * np.sqrt(lag / (n_p * k))
    np.testing.assert_array_less(np.abs(res["mean_dz"].values - v * dt * lag)[1:], 5 * sd_dz[1:])
    ratio = res["rmsd_se"].values[-1] / (expect[-1] * math.sqrt(2.0 / n_p) / math.sqrt(k))
    assert 0.29 < ratio < 1.86


def test_band_coverage_closed_forms_and_sampled_segments():
    """P(|T_{K-1}| <= z), the pointwise coverage of the +-z s.e. band of K segments, against the
    closed forms of Student's t for 1 and 2 degrees of freedom ((2/pi) atan z; z / sqrt(2 + z^2)),
    the normal limit, and 40000 sampled sets of K = 4 Gaussian segments: the fraction whose band
    +-2 s_K / sqrt(K) (ddof 1) covers the exact mean has sd sqrt(p (1 - p) / 40000) = 0.0017;
    tolerance 5 sd."""
    for z in (1.0, 2.0, 3.0):
        assert rmsd.band_coverage(2, z) == pytest.approx(2.0 / math.pi * math.atan(z), rel=1e-12)
        assert rmsd.band_coverage(3, z) == pytest.approx(z / math.sqrt(2.0 + z * z), rel=1e-12)
    assert rmsd.band_coverage(10**7) == pytest.approx(math.erf(2.0 / math.sqrt(2.0)), abs=1e-6)
    assert math.isnan(rmsd.band_coverage(1))
    draws, k = 40000, 4
    x = np.random.default_rng(7).normal(size=(draws, k))
    covered = np.abs(x.mean(axis=1)) <= 2.0 * x.std(axis=1, ddof=1) / math.sqrt(k)
    p = rmsd.band_coverage(k)
    assert abs(covered.mean() - p) < 5 * math.sqrt(p * (1 - p) / draws)
    bad_inputs = (((0,), "segments"), ((2.5,), "segments"), ((2, 0.0), "half_width"), ((2, math.inf), "half_width"))
    for bad, name in bad_inputs:
        with pytest.raises(ValueError, match=name):
            rmsd.band_coverage(*bad)


def test_segment_rmsd_reads_in_bounded_slabs(tmp_path, monkeypatch):
    """Memory: no read returns more than max_bytes / 3 of float64 (three slab-sized arrays live at once)."""
    x, y, z = random_walk(500, 61, 1e-3, 0.0, 0.1, seed=3)
    path = write(make_traj(x, y, z, dtype=np.float32), tmp_path / "traj.nc")
    sizes = []
    real = rmsd.read_frames
    monkeypatch.setattr(
        rmsd, "read_frames", lambda ds, name, index: sizes.append(real(ds, name, index).nbytes) or real(ds, name, index)
    )
    budget = 8 * 500 * 3 * 7  # room for 7 frames of 500 particles, three times
    A.segment_rmsd(path, segment=3.0, segments=2, max_bytes=budget)
    assert max(sizes) <= budget // 3
    assert sum(sizes) >= 8 * 500 * 61  # every frame was read


# ---------------------------------------------------------------------------- surface, gamma, fill


def plane_bed(n_p, n_t, psi_deg, fill, seed, wall_climbers=0.0, length=0.021):
    """Particles uniform in the part of the disc below the line y = a + tan(psi) x that holds ``fill``.

    ``wall_climbers``: fraction of particles moved into a band one diameter wide
    along the wall above the chord's upper (+x) end, as a bed dragged up the wall.
    Returns the trajectory and the solid fraction it has (particle volume / bed volume).
    """
    rng = np.random.default_rng(seed)
    s = math.tan(math.radians(psi_deg))
    h = brentq(lambda h: float(geometry.fill_from_chord((h - R) * math.sqrt(1 + s * s), s, R)) - fill, 1e-9, 2 * R)
    a = (h - R) * math.sqrt(1 + s * s)
    x = np.empty((n_t, n_p))
    y = np.empty((n_t, n_p))
    for f in range(n_t):
        pts = rng.uniform(-R, R, (6 * n_p, 2))
        pts = pts[(np.hypot(pts[:, 0], pts[:, 1]) < R) & (pts[:, 1] < a + s * pts[:, 0])][:n_p]
        assert len(pts) == n_p
        x[f], y[f] = pts[:, 0], pts[:, 1]
    m = int(wall_climbers * n_p)
    if m:
        th_end = math.atan2(a + s * R * 0.9, R * 0.9)  # roughly the chord's upper end
        th = rng.uniform(th_end - 0.05, th_end + 0.5, (n_t, m))
        r = rng.uniform(R - D, R, (n_t, m))
        x[:, :m], y[:, :m] = r * np.cos(th), r * np.sin(th)
    dia = D * rng.uniform(0.95, 1.05, n_p)
    z = rng.uniform(0, length, (n_t, n_p))
    c = (math.pi / 6 * dia**3).sum() / (fill * math.pi * R**2 * length)
    return make_traj(x, y, z, diameter=dia, length=length), c


@pytest.mark.parametrize("fill, wall_climbers", [(0.26, 0.0), (0.26, 0.03), (0.5, 0.0)])
def test_bed_surface_recovers_plane_angle(fill, wall_climbers):
    """A bed whose surface is a plane at psi (from gamma = 28 deg, beta = 7.5 deg by Eq. 3) gives gamma back.

    Tolerance on psi: 4 standard errors of the fitted slope, from the fit's own rms
    residual sigma_s and the fitted columns' x: sd(s) = sigma_s / sqrt(sum (x - xbar)^2),
    sd(psi) = cos^2(psi) sd(s); gamma moves by dgamma/dpsi = sin psi cos beta / sin gamma < 1.
    Fill from the surface: the half-density crossing is interpolated between cell centres,
    which can misplace the chord by up to a quarter cell (0.75 mm); dfill/dh = 2W/(pi R^2)
    = 11.7 /m at fill 0.26 and 12.7 /m at 0.5, so 0.0095. Packing fraction: median of >= 100 interior cells, each with
    >= 300 particle-frames (relative sd of one cell <= 6.1 % including the +-5 % size
    spread), so sd(median) <= 1.2533 * 6.1 % / 10 = 0.77 %; tolerance 3 % (about 4 sd),
    also for fill_packing, which is inversely proportional to it.
    The residuals include the in-cell interpolation error, which is not white, so this is
    conservative: seeds 4-6 of the three cases miss psi by at most 0.21 degree.
    The wall climbers lie outside the fitted central 60 % of the chord and must not matter
    (they are taken from the interior, so the packing fraction is not checked then).
    """
    gamma = 28.0
    psi = math.degrees(math.acos(math.cos(math.radians(gamma)) / math.cos(math.radians(BETA))))  # Eq. 3
    ds, c_true = plane_bed(round(1800 * fill / 0.26), 40, psi, fill, seed=4, wall_climbers=wall_climbers)
    res = A.bed_surface(ds, frames=40)
    used = res["surface_used"].values.astype(bool)
    xs = res["x_cell"].values[used]
    sd_s = float(res["surface_rms_residual"]) / math.sqrt(np.sum((xs - xs.mean()) ** 2))
    tol_psi = 4 * math.degrees(sd_s) * math.cos(math.radians(psi)) ** 2
    assert 0.05 < tol_psi < 1.5  # the tolerance itself is meaningful (seeds 4-6 give 0.46-0.98 degree)
    assert abs(float(res["psi"]) - psi) < tol_psi
    assert abs(float(res["gamma"]) - gamma) < tol_psi
    assert float(res["surface_slope"]) > 0  # rises towards +x
    assert abs(float(res["fill_surface"]) - fill) < 0.0095
    c_meas = float(res["packing_fraction"])
    if wall_climbers == 0.0:
        assert abs(c_meas / c_true - 1) < 0.03
        assert abs(float(res["fill_packing"]) / fill - 1) < 0.03
    for name in ("psi", "gamma", "fill_surface", "fill_packing", "packing_fraction", "solid_fraction"):
        assert {"units", "long_name"} <= set(res[name].attrs)


def test_gamma_from_psi_inverts_eq3():
    """Eq. 3 forward (cos psi = cos gamma / cos beta) and the inverse used by the analysis."""
    for gamma, beta in [(28.0, 7.5), (35.0, 0.0), (40.0, 20.0)]:
        psi = math.degrees(math.acos(math.cos(math.radians(gamma)) / math.cos(math.radians(beta))))
        assert geometry.gamma_from_psi(beta, psi) == pytest.approx(gamma, abs=1e-10)
    assert geometry.gamma_from_psi(0.0, 30.0) == pytest.approx(30.0, abs=1e-12)  # horizontal axis: psi = gamma


def test_fill_from_chord_limits():
    """Eqs. 4-5: chord through the axis -> 1/2; chord at y = -R/2 (h = R/2) -> (pi/3 - sin cos)/pi."""
    assert float(geometry.fill_from_chord(0.0, 0.7, R)) == pytest.approx(0.5, abs=1e-14)
    phi = math.acos(0.5)
    assert float(geometry.fill_from_chord(-R / 2, 0.0, R)) == pytest.approx(
        (phi - math.sin(phi) * math.cos(phi)) / math.pi
    )
    assert float(geometry.fill_from_chord(R, 0.0, R)) == pytest.approx(1.0)


# ---------------------------------------------------------------------------- axial velocity


def test_axial_velocity_of_uniform_drift_is_exact(tmp_path):
    """z = z0 + v t for every particle: the least-squares slope of mean z is v to rounding."""
    rng = np.random.default_rng(5)
    n_t, n_p, v = 50, 300, 3.7e-3
    t = 40.0 + 0.1 * np.arange(n_t)
    z = rng.uniform(0, 0.021, n_p)[None, :] + v * t[:, None]
    xy = rng.uniform(-0.03, 0.03, (n_t, n_p))
    path = write(make_traj(xy, xy, z), tmp_path / "traj.nc")
    res = A.axial_velocity(path, max_bytes=8 * n_p * 7)
    assert float(res["axial_velocity"]) == pytest.approx(v, rel=1e-9)
    np.testing.assert_allclose(res["mean_z"].values, z.mean(axis=1), rtol=1e-14)
    assert res["axial_velocity"].attrs["units"] == "m s-1"


# ---------------------------------------------------------------------------- Fig. 7 map


def rotating_bed(n_p, n_t, dt, c, seed):
    """Rigid rotation at 2 pi n about +z with z(t) = z0 + c r^2 t: the displacement after T is c r^2 T."""
    rng = np.random.default_rng(seed)
    r = R * np.sqrt(rng.uniform(0, 0.95, n_p))
    th0 = rng.uniform(0, 2 * np.pi, n_p)
    t = dt * np.arange(n_t)
    th = th0[None, :] + 2 * np.pi * RPS * t[:, None]
    z = rng.uniform(0, 0.021, n_p)[None, :] + c * r[None, :] ** 2 * t[:, None]
    return r * np.cos(th), r * np.sin(th), z, r


def test_displacement_map_reproduces_radial_field(tmp_path):
    """Binned mean of c r^2 T equals an independent per-bin average, and c r_bin^2 T within the bin width."""
    n_p, n_t, dt, c, obs, b = 3000, 15, 0.5, 0.8, 2.0, 0.004
    x, y, z, _r = rotating_bed(n_p, n_t, dt, c, seed=6)
    path = write(make_traj(x, y, z, dt=dt), tmp_path / "traj.nc")
    dmap = A.displacement_map(path, observation=obs, bin=b)
    n_obs = 4
    starts = [0, 4, 8]  # windows [0,4], [4,8], [8,12]; [12,16] does not fit in 15 frames
    assert dmap.attrs["windows"] == len(starts)
    assert int(dmap["count"].sum()) == len(starts) * n_p
    edges = b * np.arange(-13, 14)  # ceil(R / b) = 13 bins each side of the axis
    np.testing.assert_allclose(dmap["x_bin"].values, 0.5 * (edges[1:] + edges[:-1]), rtol=0, atol=1e-15)
    tot = np.zeros((26, 26))
    cnt = np.zeros((26, 26))
    for s in starts:  # independent binning with histogram2d
        dz = z[s + n_obs] - z[s]
        tot += np.histogram2d(y[s], x[s], bins=[edges, edges], weights=dz)[0]
        cnt += np.histogram2d(y[s], x[s], bins=[edges, edges])[0]
    ok = cnt > 0
    np.testing.assert_array_equal(dmap["count"].values, cnt)
    np.testing.assert_allclose(dmap.values[ok], tot[ok] / cnt[ok], rtol=1e-12)
    assert np.all(np.isnan(dmap.values[~ok]))
    xb, yb = np.meshgrid(dmap["x_bin"].values, dmap["y_bin"].values)
    rb = np.hypot(xb, yb)
    # |r^2 - r_b^2| <= 2 r_b (b / sqrt 2) + b^2 / 2 for any point of the bin
    bound = c * obs * (math.sqrt(2) * b * rb + 0.5 * b * b)
    assert np.all(np.abs(dmap.values[ok] - c * obs * rb[ok] ** 2) <= bound[ok] + 1e-15)
    assert dmap.attrs["units"] == "m"
    more = A.displacement_map(path, observation=obs, bin=b, window_step=1.0)
    assert more.attrs["windows"] == 6  # starts 0, 2, ..., 10 frames


# ---------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(segments=5), "segments"),  # 5 x 1 s > 4 s record
        (dict(segments=0), "segments"),
        (dict(segment=0.0), "segment"),
        (dict(segment=-1.0), "segment"),
        (dict(segment=0.15), "segment"),  # not a multiple of dt = 0.1 s
        (dict(bin=0.0), "bin"),
        (dict(bin=-0.004), "bin"),
        (dict(observation=5.0), "observation"),
        (dict(observation=0.0), "observation"),
        (dict(surface_fraction=0.0), "surface_fraction"),
        (dict(surface_frames=0), "surface_frames"),
        (dict(origin_step=0.3), "segment"),  # 1 s is not a multiple of 0.3 s
        (dict(origin_step=0.15), "origin_step"),  # not a multiple of the frame interval
        (dict(dt_out=0.0), "dt_out"),
        (dict(dt_out=0.3), "segment"),
    ],
)
def test_bad_parameters_raise_naming_the_parameter(kwargs, name):
    """Either when the parameters are made (their own ranges) or against the record, before any work."""
    x, y, z = random_walk(20, 41, 1e-3, 0.0, 0.1, seed=7)
    ds = make_traj(x, y, z)
    for check in (A.check_params, A.analyse):
        with pytest.raises(ValueError, match=rf"^{name} = "):
            check(ds, A.AnalysisParams(**{**dict(segment=1.0, segments=4, observation=2.0, bin=0.004), **kwargs}))


def test_bad_trajectory_layout_raises():
    x, y, z = random_walk(5, 4, 1e-3, 0.0, 0.1, seed=8)
    with pytest.raises(ValueError, match="lacks variable"):
        A.open_trajectory(make_traj(x, y, z).drop_vars("diameter"))
    uneven = make_traj(x, y, z).assign_coords(time=[0.0, 0.1, 0.3, 0.4])
    with pytest.raises(ValueError, match="evenly spaced"):
        A.open_trajectory(uneven)
    with pytest.raises(ValueError, match="not an existing file"):
        A.open_trajectory("/nonexistent/traj.nc")


# ---------------------------------------------------------------------------- figures


def test_roughener_positions_rotate_rigidly():
    """After 1/(n_r n) s the lines have advanced by one spacing: line k sits where line k+1 was."""
    attrs = contract_attrs()
    x0, y0 = plots.roughener_positions(attrs, 0.0)
    assert (x0[0], y0[0]) == pytest.approx((R * math.cos(0.1), R * math.sin(0.1)))
    x1, y1 = plots.roughener_positions(attrs, 1.0 / (52 * RPS))
    np.testing.assert_allclose(np.c_[x1[:-1], y1[:-1]], np.c_[x0[1:], y0[1:]], atol=1e-15)
    np.testing.assert_allclose(np.hypot(x0, y0), R, rtol=1e-14)
    with pytest.raises(ValueError, match="roughener_phase0"):
        plots.roughener_positions({k: v for k, v in attrs.items() if k != "roughener_phase0"}, 0.0)


def test_figures_are_written(tmp_path):
    ds, _ = plane_bed(600, 6, 27.0, 0.26, seed=9)
    p = plots.plot_snapshot(ds, tmp_path / "snap.png", frame=-1)
    dmap = A.displacement_map(ds, observation=0.2, bin=0.004)
    q = plots.plot_displacement_map(dmap, tmp_path / "map.png")
    for f in (p, q):
        assert f.read_bytes()[:8] == PNG_MAGIC and f.stat().st_size > 10_000
    assert sorted(f.name for f in tmp_path.iterdir()) == ["map.png", "snap.png"]  # no temporary left


# ---------------------------------------------------------------------------- CLI


def cli_traj(tmp_path) -> str:
    """Small file with a plane surface, drift and diffusion, 4.1 s at dt = 0.1 s."""
    ds, _ = plane_bed(800, 41, 27.0, 0.26, seed=10)
    rng = np.random.default_rng(11)
    z = ds["z"].values[0] + np.cumsum(rng.normal(1e-4, 1e-3, ds["z"].shape), axis=0)
    ds["z"] = (("time", "particle"), z, ds["z"].attrs)
    # velocities (rotdisp dem --record velocities): rigid rotation and, at 30 % of the particle-frames,
    # a random departure of order Omega R, so that the flowing-layer analysis finds passages at its
    # default threshold and rest time
    omega_r = 2 * np.pi * ds.attrs["rps"] * ds.attrs["radius"]
    kick = rng.normal(0.0, omega_r, (3,) + ds["x"].shape) * (rng.uniform(size=ds["x"].shape) < 0.3)
    rigid = (-2 * np.pi * ds.attrs["rps"] * ds["y"].values, 2 * np.pi * ds.attrs["rps"] * ds["x"].values, 0.0)
    for k, v in enumerate(("vx", "vy", "vz")):
        ds[v] = (("time", "particle"), rigid[k] + kick[k], {"units": "m s-1"})
    for v in ("x", "y", "z", "vx", "vy", "vz"):
        ds[v] = ds[v].astype(np.float32)
    return write(ds, tmp_path / "traj.nc")


def test_cli_end_to_end(tmp_path, capsys):
    from rotdisp.cli import COMMAND_MODULES, main

    assert "rotdisp.dem.analysis_cli" in COMMAND_MODULES
    traj = cli_traj(tmp_path)
    out, figs = tmp_path / "analysis.nc", tmp_path / "figs"
    rc = main(
        [
            "dem-analyse",
            traj,
            "-o",
            str(out),
            "--segment",
            "1",
            "--segments",
            "4",
            "--observation",
            "2",
            "--bin",
            "0.004",
            "--figures",
            str(figs),
        ]
    )
    assert rc == 0
    assert "angle of repose gamma" in capsys.readouterr().out
    with xr.open_dataset(out) as res:
        assert res.sizes["t"] == 11 and res.sizes["segment"] == 4
        for name in list(res.data_vars) + list(res.coords):
            assert {"units", "long_name"} <= set(res[name].attrs), name
        assert res.attrs["Conventions"] and "parameters" in res.attrs and res.attrs["segments"] == 4
        assert res.attrs["source"].endswith("traj.nc")
        assert abs(float(res["gamma"]) - geometry.gamma_from_psi(BETA, 27.0)) < 1.5
        assert res["displacement_map"].attrs["windows"] == 2
    for name in ("rmsd.png", "surface.png", "snapshot.png", "displacement_map.png"):
        assert (figs / name).read_bytes()[:8] == PNG_MAGIC


def test_cli_defaults_are_the_analysis_defaults():
    from rotdisp.dem import analysis_cli

    p0 = A.AnalysisParams()
    for name, value in vars(analysis_cli._Defaults).items():
        if not name.startswith("_"):
            assert getattr(p0, name) == value, name


def test_cli_bad_input_writes_nothing(tmp_path, capsys):
    from rotdisp.cli import main

    traj = cli_traj(tmp_path)
    out, figs = tmp_path / "analysis.nc", tmp_path / "figs"
    rc = main(["dem-analyse", traj, "-o", str(out), "--segment", "1", "--segments", "5", "--figures", str(figs)])
    assert rc == 2
    assert "segments = 5" in capsys.readouterr().err
    assert not out.exists() and not figs.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.nc"]


@pytest.mark.parametrize("max_bytes", [1, 8 * 800 * 7, 10**6])
def test_every_output_variable_is_independent_of_the_memory_budget(tmp_path, capsys, max_bytes):
    """--max-bytes only sets how many frames are read at a time: every variable, coordinate and
    attribute of the analysis file is bit for bit the same for one frame per slab, a few frames
    and the default budget (one slab). It was not: solid_fraction summed its histograms per slab."""
    from rotdisp.cli import main

    traj = cli_traj(tmp_path)
    opts = ["--segment", "1", "--segments", "4", "--origin-step", "0.5", "--observation", "2", "--surface-frames", "30"]
    files = {}
    for budget in (None, max_bytes):
        out = tmp_path / f"analysis_{budget}.nc"
        assert (
            main(
                ["dem-analyse", traj, "-o", str(out), *opts] + ([] if budget is None else ["--max-bytes", str(budget)])
            )
            == 0
        )
        files[budget] = xr.load_dataset(out)
    capsys.readouterr()
    ref, other = files[None], files[max_bytes]
    assert set(ref.variables) == set(other.variables) and len(ref.data_vars) >= 20
    assert float(ref["passages_dem"]) > 100 and np.isfinite(ref["landing_density"]).any()  # the layer too
    for name in ref.variables:
        np.testing.assert_array_equal(other[name].values, ref[name].values, err_msg=name)
        assert other[name].attrs == ref[name].attrs, name
    ignore = {"max_bytes", "parameters", "source"}
    assert {k: v for k, v in other.attrs.items() if k not in ignore} == {
        k: v for k, v in ref.attrs.items() if k not in ignore
    }
