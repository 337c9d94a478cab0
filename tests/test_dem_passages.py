"""The flowing layer measured from a trajectory (rotdisp.dem.passages): passages with known answers,
the velocity profile of a known field, independence of the slab size, the threshold's reach."""

import math

import numpy as np
import pytest
import xarray as xr

from rotdisp import geometry
from rotdisp.dem import analysis, passages

R = 0.05
RPS = 1.0 / 12.0
OMEGA = 2.0 * math.pi * RPS
THETA = 0.5  # the default threshold, a fraction of Omega R
THR = THETA * OMEGA * R  # [m/s]
DT = 0.1  # frame interval [s]
T0 = 40.0  # first frame [s]
A, S = -0.012, 0.55  # the free surface y = A + S x [m, 1]
S0 = A / math.sqrt(1.0 + S * S)


def surface(beta=7.5, gamma=30.0):
    """A bed_surface-like result with the line y = A + S x (what layer_statistics reads of it)."""
    out = xr.Dataset(
        {
            "surface_intercept": ((), A),
            "surface_slope": ((), S),
            "gamma": ((), gamma),
        }
    )
    out.attrs["beta"] = beta
    return out


def trajectory(pos, excess):
    """A trajectory of rigid rotation plus an excess velocity: ``pos`` (frames, N, 3) [m] and
    ``excess`` (frames, N) [m/s], the departure |v - Omega x r| added along +x."""
    frames, n, _ = pos.shape
    x, y, z = pos[..., 0], pos[..., 1], pos[..., 2]
    vx = -OMEGA * y + excess
    vy = OMEGA * x
    vz = np.zeros_like(x)
    dims = ("time", "particle")
    data = {
        k: (dims, v, {"units": "m" if k in "xyz" else "m s-1"})
        for k, v in zip(("x", "y", "z", "vx", "vy", "vz"), (x, y, z, vx, vy, vz))
    }
    data["diameter"] = ("particle", np.full(n, 0.003), {"units": "m"})
    return xr.Dataset(
        data,
        coords={"time": ("time", T0 + DT * np.arange(frames), {"units": "s"})},
        attrs={"radius": R, "rps": RPS, "length": 0.012, "beta": 7.5},
    )


def half_chord(p):
    return math.sqrt(max(p[0] ** 2 + p[1] ** 2 - S0**2, 0.0))


def chord_ends(p):
    """Where the circle about the axis through ``p`` meets the line y = A + S x, solved directly:
    (upstream end, the higher one, where rigid counter-clockwise rotation reaches the surface;
    downstream end)."""
    r2 = p[0] ** 2 + p[1] ** 2
    # x^2 + (A + S x)^2 = r^2: (1 + S^2) x^2 + 2 A S x + A^2 - r^2 = 0
    a, b, c = 1.0 + S * S, 2.0 * A * S, A * A - r2
    root = math.sqrt(b * b - 4.0 * a * c)
    xs = sorted(((-b - root) / (2.0 * a), (-b + root) / (2.0 * a)))
    return (xs[1], A + S * xs[1]), (xs[0], A + S * xs[0])


def excess_time(t_s, a, b):
    """t_x = t_s - (phi_A + phi_B) / Omega: phi_A the rotation from A up to its upstream end, phi_B
    from the downstream end down to B (module docstring of rotdisp.dem.passages)."""
    up, _ = chord_ends(a)
    _, down = chord_ends(b)
    phi_a = (math.atan2(up[1], up[0]) - math.atan2(a[1], a[0]) + math.pi) % (2 * math.pi) - math.pi
    phi_b = (math.atan2(b[1], b[0]) - math.atan2(down[1], down[0]) + math.pi) % (2 * math.pi) - math.pi
    return t_s - (phi_a + phi_b) / OMEGA


@pytest.fixture(scope="module")
def known():
    """Four particles over 12 frames.

    Particle 0: one passage, in the layer at frames 3-5 with an excess of 2 THR at frame 3 (entry
    midway between frames 2 and 3) and 4 THR at frame 5 (landing 3/4 of the way to frame 6).
    Particle 1: two passages, frame 2 alone (excess 4 THR: entry 1/4 of the way from frame 1,
    landing 3/4 of the way to frame 3) and frames 7-9 (1.5 THR: entry 2/3 of the way from frame 6,
    landing 1/3 of the way to frame 10). Particle 2: in the layer at frame 0 (entered before the
    record, not counted) and from frame 10 to the end (not counted). Particle 3: rigid throughout."""
    rng = np.random.default_rng(5)
    frames, n = 12, 4
    ang = rng.uniform(-1.0, 1.0, (frames, n))
    rad = rng.uniform(0.02, 0.045, (frames, n))
    pos = np.stack([rad * np.cos(ang - 1.6), rad * np.sin(ang - 1.6), rng.uniform(0.0, 0.01, (frames, n))], axis=-1)
    ex = np.zeros((frames, n))
    ex[3, 0], ex[4, 0], ex[5, 0] = 2 * THR, 3 * THR, 4 * THR
    ex[2, 1] = 4 * THR
    ex[7:10, 1] = 1.5 * THR
    ex[0, 2], ex[10:, 2] = 2 * THR, 2 * THR

    def mid(i, f, q):  # the point q of the way from frame f to f + 1
        return pos[f, i] + q * (pos[f + 1, i] - pos[f, i])

    expect = []  # (particle, t_entry, A, B) in the order the passages end
    expect.append((1, T0 + 1.25 * DT, mid(1, 1, 0.25), mid(1, 2, 0.75)))
    expect.append((0, T0 + 2.5 * DT, mid(0, 2, 0.5), mid(0, 5, 0.75)))
    expect.append((1, T0 + (6 + 2 / 3) * DT, mid(1, 6, 2 / 3), mid(1, 9, 1 / 3)))
    t_land = [T0 + 2.75 * DT, T0 + 5.75 * DT, T0 + (9 + 1 / 3) * DT]
    return trajectory(pos, ex), expect, t_land


def test_passages_of_a_synthetic_trajectory_are_recovered_exactly(known):
    """Entry and landing found by linear interpolation of the excess between frames; w from the
    interpolated position; passages open at the record's ends not counted."""
    traj, expect, t_land = known
    got = passages.passages(traj, surface(), threshold=THETA, rest=0.0)
    assert got.sizes["passage"] == 3
    np.testing.assert_array_equal(got["particle"].values, [e[0] for e in expect])
    tol = dict(rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got["t_entry"].values, [e[1] for e in expect], **tol)
    np.testing.assert_allclose(got["w1"].values, [half_chord(e[2]) for e in expect], **tol)
    np.testing.assert_allclose(got["w2"].values, [half_chord(e[3]) for e in expect], **tol)
    np.testing.assert_allclose(got["t_s"].values, np.array(t_land) - [e[1] for e in expect], rtol=1e-9)
    np.testing.assert_allclose(got["dz"].values, [e[3][2] - e[2][2] for e in expect], **tol)
    t_s = np.array(t_land) - [e[1] for e in expect]
    want = [excess_time(ts, e[2], e[3]) for ts, e in zip(t_s, expect)]
    np.testing.assert_allclose(got["t_x"].values, want, rtol=1e-9, atol=1e-12)


def test_the_statistics_are_those_of_the_passages(known):
    """Counts, correlation, the least-squares t_s law, sigma and the layer fraction from the passage
    table, computed independently with numpy."""
    traj, _, _ = known
    table = passages.passages(traj, surface(), threshold=THETA, rest=0.0)
    res = passages.layer_statistics(traj, surface(), threshold=THETA, rest=0.0)
    w1, w2, ts, dz = (table[v].values for v in ("w1", "w2", "t_s", "dz"))
    L = w1 + w2
    assert float(res["passages_dem"]) == 3
    assert float(res["passage_corr_dem"]) == pytest.approx(np.corrcoef(w1, w2)[0, 1], rel=1e-9)
    slope, t0 = np.polyfit(L, ts, 1)
    assert float(res["transit_slope_dem"]) == pytest.approx(slope, rel=1e-9)
    assert float(res["transit_t0_dem"]) == pytest.approx(t0, rel=1e-9)
    assert float(res["transit_time_dem"]) == pytest.approx(ts.mean(), rel=1e-12)
    tx = table["t_x"].values
    x_slope, x0 = np.polyfit(L, tx, 1)
    assert float(res["transit_excess_dem"]) == pytest.approx(tx.mean(), rel=1e-12)
    assert float(res["transit_excess_slope_dem"]) == pytest.approx(x_slope, rel=1e-9)
    assert float(res["transit_excess_t0_dem"]) == pytest.approx(x0, rel=1e-9)
    m = (L @ dz) / (L @ L)
    assert float(res["passage_slope_dem"]) == pytest.approx(m, rel=1e-12)
    sigma = math.sqrt(((dz - m * L) ** 2).sum() / (L @ L) * 3 / 2)
    assert float(res["sigma_passage_dem"]) == pytest.approx(sigma, rel=1e-9)
    # 3 + 4 frames in the layer of particles 0, 1; 1 + 2 of particle 2; 48 particle-frames
    assert float(res["layer_fraction_dem"]) == pytest.approx(10 / 48, rel=1e-12)
    assert float(res["avalanche_rate_dem"]) == pytest.approx(3 / (4 * 11 * DT), rel=1e-12)
    # entries: particle 0 once, 1 twice, 2 at frame 10 (not complete); 2's start is no entry
    assert float(res["entry_rate_dem"]) == pytest.approx(4 / (4 * 11 * DT), rel=1e-12)
    assert float(res["passage_velocity_dem"]) == pytest.approx(4 / (4 * 11 * DT) * dz.mean(), rel=1e-12)
    # the densities: each landing_density row with data integrates to 1, the joint density to 1
    cond = res["landing_density"].values
    rows = np.isfinite(cond).all(axis=1)
    assert rows.sum() >= 1 and np.isnan(cond[~rows]).all()
    np.testing.assert_allclose(cond[rows].sum(axis=1) / passages.W_BINS, 1.0, rtol=1e-12)
    assert res["landing_joint_density"].values.sum() / passages.W_BINS**2 == pytest.approx(1.0, rel=1e-12)
    assert float(res["tan_alpha_passage_dem"]) == geometry.tan_alpha(7.5, 30.0)
    for v in res.variables.values():
        assert v.attrs.get("units") and v.attrs.get("long_name")


def test_the_results_do_not_depend_on_the_slab_size(known):
    """One frame per slab and the whole record in one slab give the same numbers, bit for bit."""
    traj, _, _ = known
    whole = passages.layer_statistics(traj, surface())
    one = passages.layer_statistics(traj, surface(), max_bytes=1)
    xr.testing.assert_identical(whole, one)


def test_the_velocity_profile_of_a_linear_shear_field():
    """Particles on the normal through the axis moving along the surface at u = U0 - G zeta: the profile
    is that line at the bin centres, u_s = U0, delta_0 = U0 / G, the shear rate G; particles off the
    strip are ignored."""
    U0, G = 0.2, 20.0  # delta_0 = 10 mm
    pb, width = 1.5e-3, 0.01
    depth = passages.PROFILE_RANGE[0] * R + (np.arange(4, 27) + 0.5) * pb + 1e-4  # 0.1 mm below the bin centres
    norm = math.sqrt(1 + S * S)
    n_hat, t_hat = np.array([-S, 1.0]) / norm, -np.array([1.0, S]) / norm
    xy = (S0 - depth)[:, None] * n_hat
    off = xy + 0.2 * R * t_hat  # outside the strip |xi| < width / 2: must not count
    pts = np.concatenate([xy, off])
    u = np.concatenate([U0 - G * depth, np.full(depth.size, 5.0)])
    v = u[:, None] * t_hat
    frames = 3
    pos = np.zeros((frames, pts.shape[0], 3))
    pos[..., :2] = pts
    traj = trajectory(pos, np.zeros((frames, pts.shape[0])))
    traj["vx"][:] = np.broadcast_to(v[:, 0], (frames, pts.shape[0]))
    traj["vy"][:] = np.broadcast_to(v[:, 1], (frames, pts.shape[0]))
    res = passages.layer_statistics(traj, surface(), profile_bin=pb, profile_width=width)
    prof = res["velocity_profile_dem"]
    lo = passages.PROFILE_RANGE[0] * R
    k = np.floor((depth - lo) / pb).astype(int)
    np.testing.assert_allclose(prof.values[k], U0 - G * depth, rtol=1e-12)
    np.testing.assert_array_equal(res["velocity_profile_count_dem"].values[k], frames)
    # the profile at bin centres is linear in depth, so the interpolations are exact
    centres = res["layer_depth"].values[k]
    fitted = np.polyfit(centres, prof.values[k], 1)
    u_s = np.polyval(fitted, 0.0)
    assert float(res["surface_velocity_dem"]) == pytest.approx(u_s, rel=1e-9)
    assert float(res["layer_thickness_dem"]) == pytest.approx(-u_s / fitted[0], rel=1e-9)
    assert float(res["shear_rate_dem"]) == pytest.approx(-fitted[0], rel=1e-9)
    # 1e-4 m off the centres: u_s within G 1e-4 of U0
    assert abs(float(res["surface_velocity_dem"]) - U0) <= G * 1.01e-4


def test_a_trajectory_without_velocities_gives_nan(known):
    """Positions only (the default record, and every trajectory written before --record velocities):
    the same variables, NaN, and layer_measured 0."""
    traj, _, _ = known
    old = traj.drop_vars(["vx", "vy", "vz"])
    res = passages.layer_statistics(old, surface())
    assert res.attrs["layer_measured"] == 0
    new = passages.layer_statistics(traj, surface())
    assert set(res.data_vars) == set(new.data_vars)
    for v in res.data_vars:
        assert np.isnan(res[v].values).all(), v
    with pytest.raises(ValueError, match="--record velocities"):
        passages.passages(old, surface())


def test_the_threshold_sensitivity_is_reported(known):
    """The statistics at theta / 2, theta and 2 theta; the middle one is the headline value. At 2 theta
    the excess 1.5 THR of particle 1's second passage is below the threshold: fewer passages."""
    traj, _, _ = known
    res = passages.layer_statistics(traj, surface(), threshold=THETA, rest=0.0)
    np.testing.assert_allclose(res["layer_threshold"].values, np.array(passages.THRESHOLD_FACTORS) * THETA)
    by = res["passages_by_threshold_dem"].values
    assert by[1] == float(res["passages_dem"]) == 3
    assert by[2] < by[1]
    assert float(res["layer_fraction_by_threshold_dem"][1]) == float(res["layer_fraction_dem"])


def test_a_dip_shorter_than_the_rest_time_does_not_end_the_passage():
    """In the layer at frames 2-3 and 5-6, below the threshold at frame 4 (from 3.5 to 4.5 frames:
    0.1 s): with no rest time two passages of 0.2 s; with a rest of 0.15 s one of 0.5 s (entry at
    1.5, landing at 6.5 frames), whose landing counts only once the particle has stayed out for
    0.15 s; with 0.5 s it would need frames the record does not have: none."""
    frames = 12
    pos = np.zeros((frames, 1, 3))
    pos[..., 0], pos[..., 1] = 0.01, -0.03
    pos[..., 2] = 1e-3 * np.arange(frames)[:, None]
    ex = np.zeros((frames, 1))
    ex[2:4, 0] = ex[5:7, 0] = 2 * THR
    traj = trajectory(pos, ex)
    split = passages.passages(traj, surface(), rest=0.0)
    np.testing.assert_allclose(split["t_s"].values, [0.2, 0.2], rtol=1e-9)
    one = passages.passages(traj, surface(), rest=0.15)
    np.testing.assert_allclose(one["t_s"].values, [0.5], rtol=1e-9)
    np.testing.assert_allclose(one["dz"].values, [5e-3], rtol=1e-9)
    np.testing.assert_allclose(one["t_entry"].values, [T0 + 1.5 * DT], rtol=1e-12)
    assert passages.passages(traj, surface(), rest=0.5).sizes["passage"] == 0
    # the rest is checked at the frames: at frame 4, 0.05 s after the landing, the particle is still
    # out, so rests up to 0.05 s split the passage, longer ones (the next frame finds it back) do not
    res = passages.layer_statistics(traj, surface(), rest=0.04)
    np.testing.assert_allclose(res["layer_rest"].values, [0.02, 0.04, 0.08, 0.16, 0.32])
    # 0.16 and 0.32 s: one passage too, landed at 6.5 frames and confirmed at frames 9 and 10
    np.testing.assert_array_equal(res["passages_by_rest_dem"].values, [2, 2, 1, 1, 1])


def test_bad_layer_options_are_refused_before_any_work(known):
    traj, _, _ = known
    with pytest.raises(ValueError, match="layer_threshold = -1"):
        passages.layer_statistics(traj, surface(), threshold=-1)
    with pytest.raises(ValueError, match="profile_bin = 1"):
        passages.layer_statistics(traj, surface(), profile_bin=1.0)
    with pytest.raises(ValueError, match="layer_rest = -1"):
        passages.layer_statistics(traj, surface(), rest=-1)
    with pytest.raises(ValueError, match="profile_width"):
        analysis.AnalysisParams(profile_width=0.0)
