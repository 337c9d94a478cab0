r"""A DEM trajectory's cycles through the bed, measured without a velocity threshold (issue 18).

The Monte Carlo model (:mod:`rotdisp.montecarlo`, paper Section 2) is a renewal process of cycles:
a rigid arc through the bed, then an avalanche. The passages of :mod:`rotdisp.dem.passages` cut
the DEM's motion where a particle's departure from rigid rotation crosses a threshold, and what
they find hinges on the criterion's rest time: in a layer 3-5 diameters deep they are fragments of
the model's avalanches (docs/validation.md). This module finds the model's renewal unit itself.
Every rigid arc of a circle about the axis inside the bed, from its landing point B to its take-off
point A, is symmetric about the ray from the axis perpendicular to the free surface into the bed;
so a particle crosses that ray once per cycle, in the sense of the rotation, in rigid rotation.
Those crossings need no threshold and no velocity (a trajectory of positions is enough).

Symbols and units
-----------------
::

  Omega    angular speed of the drum, 2 pi n [rad/s] (counter-clockwise in (x, y): the engine's frame,
           :mod:`rotdisp.dem.rmsd`)
  n_s      the fitted free surface's upward unit normal, (-s, 1) / sqrt(1 + s^2) (:mod:`rotdisp.dem.surface`:
           the line y = a + s x)
  ray      the direction -n_s from the axis into the bed
  d        the surface's distance from the axis along the ray, -a / sqrt(1 + s^2) [m] (> 0 below the
           axis, fill < 0.5: the Monte Carlo's d = R - h)
  W        the surface's half-chord, sqrt(R^2 - d^2) [m]
  phi      a particle's angle about the axis from the ray, in (-pi, pi] [rad]; rigid rotation increases it
  eps      the crossing's hysteresis [rad] (``hysteresis``, default 0.1): a crossing counts only after
           phi < -eps since the last one, so a jitter about the ray is not a cycle
  crossing phi passing 0 upwards (from < 0 to >= 0, by less than 0.5 rad between frames) between two
           frames; its time t_k, radius r_k and axial position z_k interpolated linearly in phi
           (exact in rigid rotation: phi is linear in time there and r, z constant)
  w_k      the half-chord of the particle's circle at crossing k, sqrt(max(r_k^2 - d^2, 0)) [m]
  cycle k  from crossing k to k + 1: dt_k = t_{k+1} - t_k [s], dz_k = z_{k+1} - z_k [m] (z unwrapped,
           downhill positive), w_k -> w_{k+1}, the chord L_k = w_k + w_{k+1} [m]
  T(w)     the rigid arc of the circle of half-chord w in the bed, 2 atan2(w, d) / Omega [s]
  t_x      dt_k - T(w_k) / 2 - T(w_{k+1}) / 2 [s]: the cycle's time beyond its two half-arcs, the
           Monte Carlo's time in the layer (negative where a thick layer takes the particle out of
           rigid rotation before its circle reaches the surface)

Measured per trajectory (NaN where there is no cycle), named as the passages' statistics
(:func:`rotdisp.dem.passages.record_statistics` computes both from the same power sums):
the number of cycles; the mean and standard deviation of dt_k; corr(w_k, w_{k+1}); the conditional
density of w_{k+1}/W given w_k/W on the passages' 20 x 20 bins (``cycle_landing_density``, a
landing table for :mod:`rotdisp.montecarlo.landing`) and E[w_{k+1}/W | w_k/W]; the mean of t_x and
its least-squares line t_x = t_0 + b L with the standard errors; the step per chord
m = sum L dz / sum L^2 (the model: tan alpha of Eq. 6), sigma = the weighted spread of dz / L
about it, and the axial velocity the cycles carry, <dz_k> / <dt_k> [m/s]. The correlation and the
mean cycle time are also given at eps / 2 and 2 eps (``*_by_hysteresis_dem``).

The cycles' model of the measured Monte Carlo (:mod:`rotdisp.sweep.calibrate`, issue 18):

- the step line dz_k = c0 + c1 L_k by least squares, with its standard errors, and the spread of its residual
  r_k per chord, sqrt(sum r^2 / sum L^2) [1] (Eq. 7: c0 = 0, c1 = tan alpha);
- the timing: e_k, the residual of the t_x line, regressed through 0 on r_k, kappa = sum r e / sum r^2
  [s/m] (a step longer than its line takes longer), and the sd of the rest, sqrt((sum e^2 - kappa^2
  sum r^2) / n) [s];
- the rise: per cycle with |dz_k| > RISE_MIN_STEP, the time z - z_k takes from 10 % to 90 % of dz_k along
  the recorded path between the two crossings (the first crossing of each level, linear between frames);
  the median over the cycles (a histogram of RISE_BIN) and the width of the uniform ramp with that rise,
  median / 0.8 [s]. Each particle's path since its last crossing is kept for up to RISE_REVOLUTIONS
  revolutions of frames (memory 8 M N bytes, M frames per revolution; a longer cycle is not measured).

The frames are read in slabs (memory O(N x slab)); one compiled pass carries each particle's last
frame and last crossing from slab to slab, so the results do not depend on the slab size.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr
from numba import njit

from rotdisp.dem.passages import (
    CHORD_BINS,
    RECORD_COLUMNS,
    SUMS,
    W_BINS,
    add_passage,
    excess_law,
    record_statistics,
    surface_geometry,
    wrap_angle,
)
from rotdisp.dem.rmsd import DEFAULT_MAX_BYTES, data_array, open_trajectory, read_frames, slab_frames
from rotdisp.validation import check_range

#: default hysteresis of a crossing [rad] (module docstring)
DEFAULT_HYSTERESIS = 0.1
#: the hysteresis variants computed in one pass, as multiples of ``hysteresis``; the main one first
HYSTERESIS_FACTORS = (1.0, 0.5, 2.0)
#: the variants in ascending hysteresis (the coordinate ``cycle_hysteresis``)
BY_HYSTERESIS = (1, 0, 2)
#: the largest change of phi between two frames that is still a crossing [rad] (not a wrap at +-pi)
MAX_STEP = 0.5
#: per-particle state carried between slabs: has a previous frame, its phi, r, z and t, armed (one
#: per variant), has a last crossing, its t, w and z (one set per variant)
_PREV = 5
#: a cycle's rise time is measured where its step is larger than this [m] (a third of Table 1's diameter)
RISE_MIN_STEP = 1e-3
#: the rise's share of the step: from RISE_FROM to RISE_TO of it (a uniform ramp of width w rises in
#: (RISE_TO - RISE_FROM) w)
RISE_FROM, RISE_TO = 0.1, 0.9
#: bin [s] and bins of the histogram of the rise times (its median is read from it)
RISE_BIN, RISE_BINS = 1e-3, 20_000
#: the time a cycle may span for its rise to be measured, in revolutions (a longer one, a particle resting
#: near the axis, is not): the path buffer holds this many revolutions of frames per particle
RISE_REVOLUTIONS = 1.0


@njit(cache=True)
def rise_time(zbuf, tbuf, count, i, t_a, z_a, t_b, z_b):
    """The time [s] a cycle's step dz = z_b - z_a takes from RISE_FROM to RISE_TO of itself along the path
    (t_a, z_a), its ``count`` buffered frames ``tbuf[:count], zbuf[:count, i]``, (t_b, z_b): the first
    crossings of each level, linear between the points; NaN for |dz| <= RISE_MIN_STEP."""
    dz = z_b - z_a
    if not abs(dz) > RISE_MIN_STEP:
        return math.nan
    sign = 1.0 if dz > 0.0 else -1.0
    lo_level, hi_level = RISE_FROM * abs(dz), RISE_TO * abs(dz)
    t_lo = math.nan
    pt, pm = t_a, 0.0
    for m in range(count + 1):
        if m < count:
            tm, mm = tbuf[m], (zbuf[m, i] - z_a) * sign
        else:
            tm, mm = t_b, abs(dz)
        if math.isnan(t_lo) and mm >= lo_level:
            t_lo = pt + (tm - pt) * (lo_level - pm) / (mm - pm)
        if mm >= hi_level:
            return pt + (tm - pt) * (hi_level - pm) / (mm - pm) - t_lo
        pt, pm = tm, mm
    return math.nan


@njit(cache=True)
def scan_cycles(x, y, z, t, geom, eps, prev, armed, last, joint, w2acc, chord, sums, rec, path, times, f0, rises):
    """Add the cycles completed in one slab of frames to the accumulators, in frame order.

    ``x``, ``y``, ``z`` (frames, N) [m]; ``t`` (frames,) [s]; ``geom`` = (Omega, d, W, ray angle)
    [rad/s, m, m, rad]; ``eps`` (K,) the hysteresis variants [rad]. Carried between slabs: ``prev``
    (5, N) the previous frame's flag, phi, r, z, t; ``armed`` (K, N); ``last`` (K, 4, N): flag, t, w, z
    of the last crossing. Accumulated per variant k as :func:`rotdisp.dem.passages.add_passage` does
    (``ts`` the cycle time dt_k, ``tx`` its excess t_x); ``rec`` row 0 counts the cycles, rows 1 .. cap
    hold the first cap (``RECORD_COLUMNS``: variant, particle, t_k, w_k, w_k+1, dt_k, dz_k, t_x).
    The main variant's path since its last crossing: ``path`` (M + 2, N), row 0 the number of frames
    buffered in rows 2 .. M + 1 (-1: more than M, not measured), row 1 the record's index of the first
    of them (``times``: every frame's time; ``f0`` the slab's first frame); each completed cycle's
    :func:`rise_time` goes into the histogram ``rises`` (RISE_BINS,).
    """
    cap = path.shape[0] - 2
    omega, d, W, ray = geom[0], geom[1], geom[2], geom[3]
    dsq = d * d
    n_frames, n = x.shape
    n_var = eps.size
    for f in range(n_frames):
        tf = t[f]
        for i in range(n):
            xi, yi, zi = x[f, i], y[f, i], z[f, i]
            r = math.sqrt(xi * xi + yi * yi)
            phi = wrap_angle(math.atan2(yi, xi) - ray)
            if prev[0, i] > 0.0:
                pphi, pr, pz, pt = prev[1, i], prev[2, i], prev[3, i], prev[4, i]
                up = pphi < 0.0 <= phi and phi - pphi < MAX_STEP
                if up:
                    q = -pphi / (phi - pphi)
                    tc = pt + q * (tf - pt)
                    rc = pr + q * (r - pr)
                    zc = pz + q * (zi - pz)
                    w = math.sqrt(max(rc * rc - dsq, 0.0))
                for k in range(n_var):
                    if pphi < -eps[k]:
                        armed[k, i] = 1.0
                    if up and armed[k, i] > 0.0:
                        lk = last[k, :, i]
                        if lk[0] > 0.0:
                            half_arcs = (math.atan2(lk[2], d) + math.atan2(w, d)) / omega
                            dt = tc - lk[1]
                            add_passage(
                                k, i, lk[1], lk[2], w, dt, dt - half_arcs, zc - lk[3], W, joint, w2acc, chord, sums, rec
                            )
                            if k == 0 and path[0, i] >= 0.0:
                                n_path = int(path[0, i])
                                first = int(path[1, i])
                                rise = rise_time(
                                    path[2:], times[first : first + n_path], n_path, i, lk[1], lk[3], tc, zc
                                )
                                if rise == rise:  # not NaN
                                    rises[min(int(rise / RISE_BIN), RISE_BINS - 1)] += 1
                        if k == 0:
                            path[0, i] = 0.0  # a new cycle's path
                        lk[0] = 1.0
                        lk[1] = tc
                        lk[2] = w
                        lk[3] = zc
                        armed[k, i] = 0.0
            else:
                for k in range(n_var):
                    armed[k, i] = 1.0 if phi < -eps[k] else 0.0
            prev[0, i] = 1.0
            prev[1, i] = phi
            prev[2, i] = r
            prev[3, i] = zi
            prev[4, i] = tf
            m = int(path[0, i])
            if m >= 0:  # this frame on the path of the cycle under way
                if m < cap:
                    if m == 0:
                        path[1, i] = f0 + f
                    path[m + 2, i] = zi
                    path[0, i] = m + 1.0
                else:
                    path[0, i] = -1.0


def bed_ray(surface: xr.Dataset, radius: float) -> dict[str, float]:
    """The ray into the bed of :func:`rotdisp.dem.surface.bed_surface`'s fitted line: d, W [m] and the
    ray's angle about the axis [rad] (module docstring)."""
    line = surface_geometry(surface, radius)
    return {"d": -line["s0"], "W": line["W"], "ray": math.atan2(-line["ny"], -line["nx"])}


def _scan(traj, surface, hysteresis, max_bytes, cap):
    ds = open_trajectory(traj)
    radius = check_range("radius", float(ds.attrs["radius"]), 0.0, lo_open=True, unit="m")
    rps = check_range("rps", float(ds.attrs["rps"]), 0.0, lo_open=True, unit="rev/s")
    check_range("hysteresis", hysteresis, 0.0, 0.5, lo_open=True, unit="rad")
    ray = bed_ray(surface, radius)
    if not ray["W"] > 0.0:
        raise ValueError(
            f"the fitted free surface lies {-ray['d']:g} m from the axis, outside the cylinder R = {radius:g} m"
        )
    eps = np.array(HYSTERESIS_FACTORS) * hysteresis
    n_frames, n, k = ds.sizes["time"], ds.sizes["particle"], eps.size
    geom = np.array([2.0 * math.pi * rps, ray["d"], ray["W"], ray["ray"]])
    acc = {
        "prev": np.zeros((_PREV, n)),
        "armed": np.zeros((k, n)),
        "last": np.zeros((k, 4, n)),
        "joint": np.zeros((k, W_BINS, W_BINS), dtype=np.int64),
        "w2": np.zeros((k, W_BINS)),
        "chord": np.zeros((k, CHORD_BINS, 3)),
        "sums": np.zeros((k, len(SUMS))),
        "rec": np.zeros((cap + 1, len(RECORD_COLUMNS))),
        "rises": np.zeros(RISE_BINS, dtype=np.int64),
    }
    t = np.asarray(ds["time"].values, dtype=np.float64)
    frame = float(np.median(np.diff(t))) if n_frames > 1 else 1.0
    acc["path"] = np.zeros((int(math.ceil(RISE_REVOLUTIONS / rps / frame)) + 2, n))
    slab = slab_frames(n, max_bytes, arrays=4)  # three float64 reads and the stored-type copy
    for i0 in range(0, n_frames, slab):
        sl = slice(i0, min(i0 + slab, n_frames))
        x, y, z = (read_frames(ds, v, sl) for v in ("x", "y", "z"))
        scan_cycles(
            x,
            y,
            z,
            t[sl],
            geom,
            eps,
            *(acc[a] for a in ("prev", "armed", "last", "joint", "w2", "chord", "sums", "rec", "path")),
            t,
            i0,
            acc["rises"],
        )
    return ray, acc


def cycles(
    traj,
    surface: xr.Dataset,
    *,
    hysteresis: float = DEFAULT_HYSTERESIS,
    max_bytes: int = DEFAULT_MAX_BYTES,
    capacity: int = 1_000_000,
) -> xr.Dataset:
    """Every cycle of the record (up to ``capacity``) as a table on dim ``cycle``: ``particle``,
    ``t_start`` (t_k) [s], ``w1`` (w_k), ``w2`` (w_k+1) [m], ``dt`` [s], ``dz`` [m], ``t_x`` [s], in the
    order they ended. For tests and small records: the analysis keeps only the sums
    (:func:`cycle_statistics`). ``surface`` is :func:`rotdisp.dem.surface.bed_surface`'s."""
    ray, acc = _scan(traj, surface, hysteresis, max_bytes, int(capacity))
    rec = acc["rec"]
    rows = rec[1 : min(int(rec[0, 0]), int(capacity)) + 1]
    rows = rows[rows[:, 0] == 0]  # the main variant
    cols = dict(zip(RECORD_COLUMNS, rows.T))
    table = {
        "particle": (cols["particle"].astype(np.int64), "1", "particle index"),
        "t_start": (cols["t_entry"], "s", "time of the crossing k that starts the cycle"),
        "w1": (cols["w1"], "m", "half-chord w_k at the crossing that starts the cycle"),
        "w2": (cols["w2"], "m", "half-chord w_k+1 at the crossing that ends it"),
        "dt": (cols["t_s"], "s", "cycle time, crossing to crossing"),
        "dz": (cols["dz"], "m", "axial step of the cycle"),
        "t_x": (cols["t_x"], "s", "cycle time beyond the two rigid half-arcs, T(w_k) / 2 + T(w_k+1) / 2"),
    }
    out = xr.Dataset({k: data_array(v, "cycle", units=u, long_name=ln) for k, (v, u, ln) in table.items()})
    out.attrs.update(hysteresis=hysteresis, half_chord=ray["W"], surface_distance=ray["d"], total=int(rec[0, 0]))
    return out


def histogram_median(counts: np.ndarray, width: float) -> float:
    """The median of values counted in bins [k width, (k + 1) width), linear within its bin; NaN if none."""
    total = int(counts.sum())
    if total == 0:
        return math.nan
    cum = np.cumsum(counts)
    k = int(np.searchsorted(cum, 0.5 * total))
    below = cum[k - 1] if k > 0 else 0
    return (k + (0.5 * total - below) / counts[k]) * width


def cycle_statistics(
    traj, surface: xr.Dataset, *, hysteresis: float = DEFAULT_HYSTERESIS, max_bytes: int = DEFAULT_MAX_BYTES
) -> xr.Dataset:
    """The cycles' statistics of the record (module docstring) as a Dataset of scalars, the landing
    table ``cycle_landing_density(w1_frac, w2_frac)``, ``cycle_landing_mean_dem(w1_frac)`` and the
    hysteresis variants on ``cycle_hysteresis``. ``surface`` is :func:`rotdisp.dem.surface.bed_surface`'s."""
    ray, acc = _scan(traj, surface, hysteresis, max_bytes, 0)
    stats = [record_statistics(s) for s in acc["sums"]]
    st = stats[0]
    n = st["n"]
    nan = math.nan
    v = dict(zip(SUMS, acc["sums"][0]))
    dt_std = math.sqrt(max(v["tsts"] / n - st["ts_mean"] ** 2, 0.0) * n / (n - 1)) if n > 1 else nan
    joint = acc["joint"][0].astype(np.float64)
    rows = joint.sum(axis=1)
    width = 1.0 / W_BINS
    with np.errstate(invalid="ignore", divide="ignore"):
        cond = np.where(rows[:, None] > 0, joint / (rows[:, None] * width), nan)
        mean_w2 = np.where(rows > 0, acc["w2"][0] / np.maximum(rows, 1) / ray["W"], nan)
    centres = (np.arange(W_BINS) + 0.5) * width

    def scalar(value, units, long_name):
        return data_array(float(value), (), units=units, long_name=long_name)

    rise = histogram_median(acc["rises"], RISE_BIN)
    line = "the least-squares step line dz = c0 + c1 (w_k + w_k+1) of the cycles"
    variants = np.array([HYSTERESIS_FACTORS[k] for k in BY_HYSTERESIS]) * hysteresis
    by = {key: np.array([stats[k][key] for k in BY_HYSTERESIS]) for key in ("corr", "ts_mean")}
    out = xr.Dataset(
        {
            "cycle_landing_density": data_array(
                cond,
                ("w1_frac", "w2_frac"),
                units="1",
                long_name="conditional density of the half-chord w_k+1/W at a cycle's end given w_k/W at its start",
            ),
            "cycle_landing_mean_dem": data_array(
                mean_w2, "w1_frac", units="1", long_name="mean E[w_k+1/W | w_k/W] over the cycles"
            ),
            "cycles_dem": scalar(
                n, "1", "cycles through the bed counted in the record (crossings of the ray into the bed)"
            ),
            "cycle_time_dem": scalar(
                st["ts_mean"], "s", "mean cycle time, crossing to crossing of the ray into the bed"
            ),
            "cycle_time_std_dem": scalar(dt_std, "s", "standard deviation of the cycle time"),
            "cycle_corr_dem": scalar(
                st["corr"], "1", "correlation of the half-chords w_k, w_k+1 of successive crossings"
            ),
            "cycle_excess_dem": scalar(st["tx_mean"], "s", "mean cycle time beyond the two rigid half-arcs, t_x"),
            **excess_law(st, "cycle_excess", "w_k + w_k+1", scalar),
            "cycle_slope_dem": scalar(
                st["m"], "1", "axial step per chord of a cycle, sum L dz / sum L^2 (the model: tan alpha)"
            ),
            "sigma_cycle_dem": scalar(
                st["sigma"], "1", "spread of dz/(w_k + w_k+1) about cycle_slope_dem over the cycles"
            ),
            "sigma_cycle_err_dem": scalar(st["sigma_err"], "1", "standard error of sigma_cycle_dem"),
            "cycle_chord_dem": scalar(st["L_mean"], "m", "mean chord w_k + w_k+1 of a cycle"),
            "cycle_step_intercept_dem": scalar(st["c0"], "m", f"intercept c0 of {line}"),
            "cycle_step_intercept_err_dem": scalar(st["c0_err"], "m", "standard error of cycle_step_intercept_dem"),
            "cycle_step_slope_dem": scalar(st["c1"], "1", f"slope c1 of {line}"),
            "cycle_step_slope_err_dem": scalar(st["c1_err"], "1", "standard error of cycle_step_slope_dem"),
            "cycle_step_spread_dem": scalar(
                st["spread"], "1", "spread of the step about its line per chord, sqrt(sum r^2 / sum L^2)"
            ),
            "cycle_timing_kappa_dem": scalar(
                st["kappa"],
                "s m-1",
                "regression of the t_x line's residual on the step line's residual (through 0)",
            ),
            "cycle_timing_noise_dem": scalar(
                st["noise"], "s", "standard deviation of the t_x residual beyond its regression on the step's"
            ),
            "cycle_rise_time_dem": scalar(
                rise, "s", f"median time a cycle's step takes from {RISE_FROM:.0%} to {RISE_TO:.0%} of itself"
            ),
            "cycle_step_width_dem": scalar(
                rise / (RISE_TO - RISE_FROM),
                "s",
                "width of the uniform ramp with the cycles' median rise time (the Monte Carlo's step_width)",
            ),
            "cycle_rises_dem": scalar(
                int(acc["rises"].sum()), "1", f"cycles whose rise time was measured (|dz| > {RISE_MIN_STEP:g} m)"
            ),
            "cycle_velocity_dem": scalar(
                st["dz_mean"] / st["ts_mean"] if n > 0 else nan,
                "m s-1",
                "axial velocity the cycles carry, mean dz_k / mean dt_k",
            ),
            "cycle_corr_by_hysteresis_dem": data_array(
                by["corr"], "cycle_hysteresis", units="1", long_name="cycle_corr_dem at each hysteresis of the crossing"
            ),
            "cycle_time_by_hysteresis_dem": data_array(
                by["ts_mean"],
                "cycle_hysteresis",
                units="s",
                long_name="cycle_time_dem at each hysteresis of the crossing",
            ),
        },
        coords={
            "w1_frac": ("w1_frac", centres, {"units": "1", "long_name": "entry half-chord w1 / W, bin centre"}),
            "w2_frac": ("w2_frac", centres, {"units": "1", "long_name": "landing half-chord w2 / W, bin centre"}),
            "cycle_hysteresis": (
                "cycle_hysteresis",
                variants,
                {"units": "rad", "long_name": "hysteresis of a crossing of the ray into the bed"},
            ),
        },
    )
    out.attrs["cycle_hysteresis"] = hysteresis
    return out
