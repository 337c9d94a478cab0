"""The cycles through the bed (rotdisp.dem.cycles): a trajectory of rigid arcs and straight avalanches
with known cycles, recovered exactly; their statistics; independence of the slab size; bad input."""

import math

import numpy as np
import pytest
import xarray as xr

from rotdisp.dem import cycles

R = 0.05
RPS = 1.0 / 12.0
OMEGA = 2.0 * math.pi * RPS
D = 0.02  # the surface's distance below the axis [m]: the line y = -D
DT = 0.04  # frame interval [s]
T0 = 40.0  # first frame [s]


def surface():
    """A bed_surface-like result with the flat line y = -D (what the cycles read of it)."""
    out = xr.Dataset({"surface_intercept": ((), -D), "surface_slope": ((), 0.0), "gamma": ((), 30.0)})
    out.attrs["beta"] = 7.5
    return out


def path(w, layer, steps, phi0, t):
    """Positions at times ``t`` of a particle that starts at angle ``phi0`` from the ray into the bed
    (0, -1) on the circle of half-chord w[0], rises rigidly to the surface at U = (w_k, -D), slides
    along the surface line to D = (-w_k+1, -D) in ``layer[k]`` seconds while z grows by ``steps[k]``,
    and so on; after the last landing it rotates up to U and rests there. Also the times of its
    crossings."""
    pos = np.zeros((t.size, 3))
    theta = [math.atan2(wk, D) for wk in w]
    start, phi_start, z = T0, phi0, 0.0
    crossings = [T0 - phi0 / OMEGA]
    for k in range(len(w)):
        r = math.hypot(w[k], D)
        arc_end = start + (theta[k] - phi_start) / OMEGA  # reaches U
        last = k == len(w) - 1
        sel = (t >= start) & ((t < arc_end) | last)
        phi = np.minimum(phi_start + OMEGA * (t[sel] - start), theta[k])
        pos[sel] = np.stack([r * np.sin(phi), -r * np.cos(phi), np.full(phi.size, z)], axis=-1)
        if last:
            break
        land = arc_end + layer[k]
        sel = (t >= arc_end) & (t < land)
        q = (t[sel] - arc_end) / layer[k]
        pos[sel] = np.stack([w[k] - q * (w[k] + w[k + 1]), np.full(q.size, -D), z + q * steps[k]], axis=-1)
        start, phi_start, z = land, -theta[k + 1], z + steps[k]
        crossings.append(land + theta[k + 1] / OMEGA)
    return pos, crossings


#: three particles' schedules: half-chords at the crossings, layer times [s], axial steps [m], start angle
SCHEDULES = [
    ([0.03, 0.015, 0.04, 0.025, 0.035], [0.8, 0.3, 1.1, 0.6], [0.004, 0.002, 0.006, 0.003], -0.6),
    ([0.02, 0.038, 0.012, 0.03], [0.5, 0.9, 0.4], [0.003, 0.005, 0.0008], -0.3),
    ([0.036, 0.036, 0.02], [0.7, 0.45], [0.005, -0.0015], -1.0),
]


@pytest.fixture(scope="module")
def known():
    """The trajectory of :data:`SCHEDULES` over 24 s, and the cycles it holds, in the order they end."""
    t = T0 + DT * np.arange(600)
    pos, expect = [], []
    for i, (w, layer, steps, phi0) in enumerate(SCHEDULES):
        p, tc = path(w, layer, steps, phi0, t)
        pos.append(p)
        for k in range(len(w) - 1):
            if tc[k + 1] <= t[-1]:
                expect.append((tc[k + 1], i, tc[k], w[k], w[k + 1], tc[k + 1] - tc[k], steps[k], layer[k]))
    pos = np.stack(pos, axis=1)
    dims = ("time", "particle")
    ds = xr.Dataset(
        {k: (dims, pos[..., j], {"units": "m"}) for j, k in enumerate("xyz")}
        | {"diameter": ("particle", np.full(len(SCHEDULES), 0.003), {"units": "m"})},
        coords={"time": ("time", t, {"units": "s"})},
        attrs={"radius": R, "rps": RPS, "length": 0.012, "beta": 7.5},
    )
    expect.sort()
    return ds, np.array([e[1:] for e in expect])


def test_the_ray_into_the_bed_of_a_flat_surface_below_the_axis():
    ray = cycles.bed_ray(surface(), R)
    assert ray["d"] == pytest.approx(D, abs=1e-15)
    assert ray["W"] == pytest.approx(math.sqrt(R * R - D * D), abs=1e-15)
    assert ray["ray"] == pytest.approx(-0.5 * math.pi, abs=1e-15)


def test_every_cycle_is_recovered_exactly(known):
    """Crossing times, half-chords, cycle times, steps and the layer time t_x, to rounding: in rigid
    rotation phi is linear in time and r, z are constant, so the interpolation is exact."""
    ds, expect = known
    got = cycles.cycles(ds, surface())
    assert got.sizes["cycle"] == len(expect) == sum(len(s[0]) - 1 for s in SCHEDULES)
    order = np.lexsort((got["t_start"].values + got["dt"].values,))
    table = np.stack([got[v].values[order] for v in ("particle", "t_start", "w1", "w2", "dt", "dz", "t_x")], axis=1)
    np.testing.assert_array_equal(table[:, 0], expect[:, 0])
    np.testing.assert_allclose(table[:, 1:], expect[:, 1:], rtol=0, atol=1e-9)
    assert got.attrs["surface_distance"] == pytest.approx(D)


def test_the_statistics_are_those_of_the_cycles(known):
    ds, expect = known
    _, _, w1, w2, dt, dz, tx = expect.T
    st = cycles.cycle_statistics(ds, surface())
    L = w1 + w2
    assert int(st["cycles_dem"]) == len(expect)
    assert float(st["cycle_time_dem"]) == pytest.approx(dt.mean(), rel=1e-12)
    assert float(st["cycle_time_std_dem"]) == pytest.approx(dt.std(ddof=1), rel=1e-9)
    assert float(st["cycle_corr_dem"]) == pytest.approx(np.corrcoef(w1, w2)[0, 1], rel=1e-9)
    b, a = np.polyfit(L, tx, 1)
    assert float(st["cycle_excess_t0_dem"]) == pytest.approx(a, rel=1e-9)
    assert float(st["cycle_excess_slope_dem"]) == pytest.approx(b, rel=1e-9)
    assert float(st["cycle_excess_dem"]) == pytest.approx(tx.mean(), rel=1e-12)
    m = (L * dz).sum() / (L * L).sum()
    assert float(st["cycle_slope_dem"]) == pytest.approx(m, rel=1e-12)
    assert float(st["cycle_velocity_dem"]) == pytest.approx(dz.mean() / dt.mean(), rel=1e-12)
    # the landing table: every cycle in its (w_k, w_k+1) bin, each visited row a density over w2/W
    W = math.sqrt(R * R - D * D)
    dens = st["cycle_landing_density"].values
    visited = np.unique(np.minimum((w1 / W * 20).astype(int), 19))
    np.testing.assert_allclose(np.nansum(dens, axis=1)[visited] / 20.0, 1.0, rtol=1e-12)
    assert np.isnan(dens[np.setdiff1d(np.arange(20), visited)]).all()
    # the hysteresis does not matter here: every arc reaches beyond 2 x 0.1 rad on both sides
    np.testing.assert_allclose(st["cycle_corr_by_hysteresis_dem"].values, float(st["cycle_corr_dem"]), rtol=1e-12)
    assert list(st["cycle_hysteresis"].values) == [0.05, 0.1, 0.2]
    for name, da in st.variables.items():
        assert "units" in da.attrs and "long_name" in da.attrs, name


def test_the_slab_size_changes_nothing(known):
    ds, _ = known
    whole = cycles.cycle_statistics(ds, surface())
    slabs = cycles.cycle_statistics(ds, surface(), max_bytes=7 * 8 * 3 * 4)  # 7 frames a slab
    xr.testing.assert_identical(whole, slabs)


def test_a_jitter_about_the_ray_is_not_a_cycle():
    """A particle that rocks across the ray by less than the hysteresis is never armed: no cycle. One
    that rocks by more (phi = 0.3 sin(2 (t - T0) + 0.5), starting above the ray) counts the upward
    crossings at 2 (t - T0) + 0.5 = 2 pi k, k = 1 .. 7 in 24 s: 6 cycles."""
    t = T0 + DT * np.arange(600)
    r = math.hypot(0.03, D)
    dims = ("time", "particle")
    phase = 2.0 * (t - T0) + 0.5
    phis = np.stack([0.05 * np.sin(phase), 0.3 * np.sin(phase)], axis=1)
    ds = xr.Dataset(
        {
            "x": (dims, r * np.sin(phis), {"units": "m"}),
            "y": (dims, -r * np.cos(phis), {"units": "m"}),
            "z": (dims, np.zeros_like(phis), {"units": "m"}),
            "diameter": ("particle", np.full(2, 0.003), {"units": "m"}),
        },
        coords={"time": ("time", t, {"units": "s"})},
        attrs={"radius": R, "rps": RPS, "length": 0.012, "beta": 7.5},
    )
    got = cycles.cycles(ds, surface())
    assert list(got["particle"].values) == [1] * 6
    np.testing.assert_allclose(got["dt"].values, math.pi, rtol=0, atol=1e-3)  # the rocking period


@pytest.mark.parametrize("value", [0.0, -0.1, 0.6, math.nan])
def test_a_bad_hysteresis_is_refused_by_name(known, value):
    ds, _ = known
    with pytest.raises(ValueError, match="hysteresis"):
        cycles.cycle_statistics(ds, surface(), hysteresis=value)


def test_the_step_line_its_spread_and_the_timing_regression_are_those_of_the_cycles(known):
    """c0 + c1 L by least squares, the spread sqrt(sum r^2 / sum L^2) of its residual r, and the regression
    through 0 of the t_x line's residual e on r (kappa, and the sd of the rest): numpy on the known cycles."""
    ds, expect = known
    _, _, w1, w2, _, dz, tx = expect.T
    st = cycles.cycle_statistics(ds, surface())
    L = w1 + w2
    c1, c0 = np.polyfit(L, dz, 1)
    r = dz - c0 - c1 * L
    b, a = np.polyfit(L, tx, 1)
    e = tx - a - b * L
    kappa = (r * e).sum() / (r * r).sum()
    assert float(st["cycle_step_intercept_dem"]) == pytest.approx(c0, rel=1e-9)
    assert float(st["cycle_step_slope_dem"]) == pytest.approx(c1, rel=1e-9)
    assert float(st["cycle_step_spread_dem"]) == pytest.approx(math.sqrt((r * r).sum() / (L * L).sum()), rel=1e-6)
    assert float(st["cycle_timing_kappa_dem"]) == pytest.approx(kappa, rel=1e-6)
    assert float(st["cycle_timing_noise_dem"]) == pytest.approx(math.sqrt(np.var(e) - kappa**2 * np.var(r)), rel=1e-6)
    # the errors of the line are those of ordinary least squares
    cov = np.polyfit(L, dz, 1, cov="unscaled")[1] * (r * r).sum() / (L.size - 2)
    assert float(st["cycle_step_slope_err_dem"]) == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-6)


def test_the_rise_time_is_that_of_the_sampled_steps(known):
    """Each synthetic step grows linearly over its time in the layer, so it rises from 10 % to 90 % of itself
    in 0.8 x that time, up to the frame interval (the path is sampled every DT and joined by straight lines):
    its rise along the sampled path (numpy's interp on the frames between the two crossings) has the median
    the analysis reports, to its histogram's bin (the value where the count reaches half: the lower of the two
    middle ones for an even count); the ramp of that rise is the rise / 0.8."""
    ds, expect = known
    t, z = ds.time.values, ds.z.values
    rises, layer = [], []
    for i, t_a, _, _, dt, dz, _ in expect:
        if abs(dz) <= cycles.RISE_MIN_STEP:
            continue
        _, times, steps, _ = SCHEDULES[int(i)]
        layer.append(times[int(np.argmin(np.abs(np.array(steps) - dz)))])
        t_b = t_a + dt
        inside = (t > t_a) & (t < t_b)
        zi = z[:, int(i)]
        z_a = np.interp(t_a, t, zi)
        ts = np.r_[t_a, t[inside], t_b]
        made = (np.r_[z_a, zi[inside], z_a + dz] - z_a) * np.sign(dz)
        rises.append(np.interp(0.9 * abs(dz), made, ts) - np.interp(0.1 * abs(dz), made, ts))
    np.testing.assert_array_less(np.abs(np.array(rises) - 0.8 * np.array(layer)), 2 * DT)
    st = cycles.cycle_statistics(ds, surface())
    assert int(st["cycle_rises_dem"]) == len(rises) > 5
    lower_median = np.sort(rises)[(len(rises) - 1) // 2]  # where the cumulative count reaches half
    assert float(st["cycle_rise_time_dem"]) == pytest.approx(lower_median, abs=cycles.RISE_BIN)
    assert float(st["cycle_step_width_dem"]) == pytest.approx(float(st["cycle_rise_time_dem"]) / 0.8, rel=1e-12)
