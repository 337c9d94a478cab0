"""The measured Monte Carlo started in its own stationary state instead of uniformly over the bed (issue 18).

Usage:
    python validation/cycles/stationary_start.py RESULTS > validation/cycles/stationary_start.txt

RESULTS: the default run's results/ (the cube, the DEM point files and the measured Monte Carlo's points, whose
attributes give every parameter of the run). Exploratory: the event loop here is rotdisp.montecarlo.kernel's
(its avalanche, layer_time, arc_half_angle and random streams) with another start; not part of the workflow.

Why. The Monte Carlo starts every particle uniformly over the bed's cross-section
(rotdisp.montecarlo.kernel.initial_position). With perfect mixing and instantaneous avalanches that is the
stationary state of its dynamics (the area element of the bed is T(w) times Eq. 9's density of w), so its
RMSD(t) is that of a bed in steady rolling, as the DEM's is (averaged over origins in a warmed-up record). With
the DEM's measured landing table it is not: the cycles never cross the ray into the bed below w/W = 0.30
(fill 0.5) or 0.45 (fill 0.26), where the flowing layer covers the ray, and the table's chain has no
stationary weight there, while 8 % and 12 % of the bed's area lie there. The Monte Carlo's particles that start
there make short, slow cycles until the chain carries them out: a transient that the DEM does not have. Three
starts, the same particles (seeds) and parameters:

- bed: the package's start (uniform over the bed);
- arcs: the package's start = "stationary" (rotdisp.montecarlo.kernel.stationary_position, found here): on a
  rigid arc, its half-chord w drawn from the chain's stationary law pi weighted by the arc time T(w), a
  uniform phase along the arc;
- renewal: the equilibrium renewal start: a cycle (take-off at w1, the avalanche to w2, the arc of w2) drawn
  with probability pi(w1) P(w2 | w1) (t_s + T(w2)), and a uniform time within it since the take-off, so that
  a fraction of the particles is in the flowing layer at t = 0 (its step booked at the middle of t_s, counted
  if that is at or after t = 0, as in the package);

each also with the step moved through the layer at a uniform rate ("+ramp": z at every output time inside
an avalanche of t_s > 0 interpolated between take-off and landing, the part after t = 0 counted) instead of
booked at the middle of t_s. Printed: RMSD at 5, 10, 20 s, the ripple's period, the fraction of the window
inside the DEM's +-2 s.e. and the RMS of (MC - DEM) / DEM over t > 1 s.
"""

import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr
from numba import njit, prange

from rotdisp.cube.oscillation import oscillation_period
from rotdisp.montecarlo.kernel import (
    MODE_TABULATED,
    arc_half_angle,
    avalanche,
    initial_position,
    layer_time,
    search_bin,
    stationary_position,
)
from rotdisp.montecarlo.landing import read_landing_cdf, start_table, stationary_law
from rotdisp.montecarlo.params import N_CHUNKS
from rotdisp.montecarlo.rng import normal, stream, uniform

STARTS = ("bed", "arcs", "renewal")
PARTICLES = 100_000
SEED = 12345
TIMES = (5.04, 10.08, 20.16)


@njit
def _bin(s, table):
    """A bin k drawn by the cumulative ``table`` (n + 1,), and a uniform v within it."""
    s, u = uniform(s)
    k = search_bin(table, u)
    s, v = uniform(s)
    return s, k, v


@njit
def _start_renewal(s, d, W, omega, cdf, stationary, t0, slope, longest):
    n = stationary.shape[0] - 1
    while True:
        s, k, v = _bin(s, stationary)
        w1 = W * (k + v) / n
        s, w2, _, _ = avalanche(s, w1, W, 0.0, 0.0, MODE_TABULATED, 0.0, cdf)
        t1 = 2.0 * arc_half_angle(w1, d) / omega
        t2 = 2.0 * arc_half_angle(w2, d) / omega
        t_s = layer_time(w1, w2, t0, slope, min(t1, t2))
        s, a = uniform(s)
        if a * longest <= t_s + t2:
            break
    s, u = uniform(s)
    return s, w1, w2, -u * (t_s + t2), t1


@njit
def _book(acc, z, z_new, t_j, dt_out, n_times):
    """Add the change of z and z^2 at time t_j to the bin of its output time."""
    j = min(int(math.ceil(t_j / dt_out)), n_times - 1)
    acc[j, 0] += z_new - z
    acc[j, 1] += z_new * z_new - z * z


@njit
def _ramp(acc, z, dz, t_a, t_s, dt_out, n_times):
    """A step moved through the layer at a uniform rate from t_a to t_a + t_s (the part after t = 0):
    z at every output time inside, then z + dz; returns z + dz (or z, the whole ramp before t = 0)."""
    t_b = t_a + t_s
    if t_b < 0.0:
        return z  # wholly before the observation
    t_first = max(t_a, 0.0)
    j = int(math.ceil(t_first / dt_out))
    z_at = z  # z at t_first (a ramp cut by t = 0 starts from z(0) = z)
    base = z - dz * (t_first - t_a) / t_s
    while j < n_times and j * dt_out < t_b:
        z_j = base + dz * (j * dt_out - t_a) / t_s
        _book(acc, z_at, z_j, j * dt_out, dt_out, n_times)
        z_at = z_j
        j += 1
    z_end = base + dz
    if t_b <= (n_times - 1) * dt_out:
        _book(acc, z_at, z_end, t_b, dt_out, n_times)
    return z_end


@njit(parallel=True)
def _rmsd(
    start, ramp, radius, d, W, tan_a, sigma, cdf, weighted, stationary, t0, slope, longest, omega, dt_out, n_times
):
    acc = np.zeros((N_CHUNKS, n_times, 2))
    t_last = (n_times - 1) * dt_out
    for c in prange(N_CHUNKS):
        for i in range(c * PARTICLES // N_CHUNKS, (c + 1) * PARTICLES // N_CHUNKS):
            s = stream(SEED, i)
            w_next = -1.0
            if start == 1:
                s, w1, t, period = stationary_position(s, d, W, omega, weighted)
            elif start == 2:
                s, w1, w_next, t, period = _start_renewal(s, d, W, omega, cdf, stationary, t0, slope, longest)
            else:
                s, w1, t, period = initial_position(s, radius, d, W, omega)
            z = 0.0
            while True:
                s, w2, dz, _ = avalanche(s, w1, W, tan_a, sigma, MODE_TABULATED, 0.0, cdf)
                if w_next >= 0.0:  # the renewal start's avalanche in progress lands where it was drawn
                    w2 = w_next
                    s, xi = normal(s)
                    dz = (tan_a + sigma * xi) * (w1 + w2)
                    w_next = -1.0
                landed = 2.0 * arc_half_angle(w2, d) / omega
                t_s = layer_time(w1, w2, t0, slope, min(period, landed))
                if ramp and t_s > 0.0:
                    if t > t_last:
                        break
                    z = _ramp(acc[c], z, dz, t, t_s, dt_out, n_times)
                else:
                    t_book = t + 0.5 * t_s
                    if t_book > t_last:
                        break
                    if t_book >= 0.0:
                        _book(acc[c], z, z + dz, t_book, dt_out, n_times)
                        z = z + dz
                period = landed
                t += t_s + period
                w1 = w2
    out = acc.sum(axis=0)
    for j in range(1, n_times):
        out[j] += out[j - 1]
    mean = out[:, 0] / PARTICLES
    return out[:, 1] / PARTICLES - mean * mean


def run(point: dict, n_times: int) -> dict[str, np.ndarray]:
    cdf = read_landing_cdf(point["landing_table"], point["landing_variable"])
    pi = stationary_law(cdf)
    W, R = point["half_chord"], point["radius"]
    d = R - point["depth"]
    omega = 2.0 * math.pi * point["rps"]
    weighted = start_table(cdf, d, W)
    stationary = np.r_[0.0, np.cumsum(pi)]
    t0, slope = point["transit_t0"], point["transit_slope"]
    longest = 2.0 * math.pi / omega + max(0.0, t0 + 2.0 * slope * W)
    args = (R, d, W, point["tan_alpha"], point["sigma"], cdf, weighted, stationary, t0, slope, longest, omega)
    out = {name: _rmsd(k, False, *args, point["dt_out"], n_times) for k, name in enumerate(STARTS)}
    out |= {f"{name}+ramp": _rmsd(k, True, *args, point["dt_out"], n_times) for k, name in enumerate(STARTS)}
    return out


def main(results: Path) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    rps = float(cube.attrs["rps_dem"])
    print(f"# python validation/cycles/stationary_start.py {results}  ({PARTICLES} particles, seed {SEED})")
    for fill in cube.fill.values:
        name = f"fill~{fill:g}_beta~7.5_length~0.012.nc"
        with xr.open_dataset(results / "points" / "mc_measured" / name) as ds:
            point = dict(ds.attrs)
        dem = cube.sel(fill=fill, beta=7.5, length=0.012)
        ok = dem.rmsd_dem.notnull().values
        t, y_dem, err = dem.t.values[ok], dem.rmsd_dem.values[ok], dem.rmsd_dem_err.values[ok]
        curves = {"DEM": y_dem, **{k: v[: t.size] for k, v in run(point, t.size).items()}}
        print(f"fill {fill:g} (fill_dem {point['mc_fill']:.3f}):")
        for label, y in curves.items():
            at = " / ".join(f"{np.interp(s, t, y) * 1e6:.1f}" for s in TIMES)
            late = t > 1.0
            rms = np.sqrt(np.mean(((y[late] - y_dem[late]) / y_dem[late]) ** 2))
            band = (
                ""
                if label == "DEM"
                else f", inside +-2 s.e. {np.mean(np.abs(y - y_dem) <= 2 * err):.2f}, RMS deviation (t > 1 s) {rms:.3f}"
            )
            print(f"   {label:8s} RMSD at 5, 10, 20 s {at} mm^2, period {oscillation_period(t, y, rps):.2f} s{band}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
