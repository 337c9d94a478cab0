"""The DEM's cycles through the bed, measured without a threshold, and the Monte Carlo that uses them (issue 18).

Usage:
    python validation/cycles/cycles.py RESULTS FILL LENGTH > validation/cycles/numbers_FILL.txt

RESULTS: a results/ directory with the DEM at (FILL, beta 7.5, LENGTH) and its horizontal drum, and the cube
(e.g. the 21 mm cell of question ii, validation/study_length/). Exploratory: not part of the workflow.

Why. The passages of rotdisp.dem.passages depend on the criterion's rest time and are fragments of the model's
avalanches in a layer 3-5 diameters deep (docs/validation.md). The model's renewal unit is the cycle: a rigid
arc, then an avalanche. Every rigid arc about the axis, from its landing point B to its take-off point A, is
symmetric about the ray from the axis perpendicular to the free surface into the bed; so a particle crosses
that ray once per cycle, in the sense of the rotation, in rigid rotation. Those crossings need no threshold.

Measured (symbols as rotdisp.dem.passages; Omega = 2 pi n):
  ray      the direction of the bed's centroid from the axis (the bed segment is symmetric about it)
  s_0      the free surface's distance from the axis along the ray's opposite: the median over frames of
           the least projection of the particle centres onto the ray (< 0: the surface beyond the axis)
  crossing phi = angle(r) - angle(ray) passes 0 upwards (with a hysteresis of 0.1 rad: armed only after
           phi < -0.1, so a jitter about the ray is not a cycle), time and position interpolated linearly
  w_k      the half-chord of the particle's circle at crossing k, sqrt(max(r^2 - s_0^2, 0))
  cycle k  from crossing k to k + 1: dt_k, dz_k (z unwrapped), w_k -> w_{k+1}
  t_x      dt_k - T(w_k) / 2 - T(w_{k+1}) / 2, T(w) = 2 atan2(w, s_0) / Omega: the cycle's excess over the
           rigid arcs, the Monte Carlo's time in the layer (negative where a thick layer takes a particle
           out of rigid rotation before its circle reaches the surface)
The Monte Carlo is then run with the cycles' landing table (w_{k+1}/W given w_k/W, 20 x 20 bins), the
least-squares line t_x = t_0 + b (w_k + w_{k+1}), and sigma = the spread of dz_k / (w_k + w_{k+1}) in the
horizontal drum (collisional alone). MonteCarloParams refuses a layer time below 0 anywhere on [0, 2 W];
this script calls the kernel (rotdisp.montecarlo.kernel._power_sums) directly, which handles it: each
particle's time still advances, by T(w) + t_x > 0 per cycle.
"""

import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp import geometry
from rotdisp.cube.oscillation import oscillation_period
from rotdisp.montecarlo.kernel import MODE_PERFECT, MODE_TABULATED, NO_TABLE, _power_sums
from rotdisp.montecarlo.landing import read_landing_cdf
from rotdisp.montecarlo.model import summarise

EPS = 0.1  # hysteresis of a crossing [rad]
BINS = 20  # landing table bins per axis
TIMES = (5.04, 10.08, 20.16)
PARTICLES = 100_000


def trajectory(results: Path, fill: float, beta: float, length: float) -> xr.Dataset:
    return xr.open_dataset(results / "dem" / f"fill~{fill:g}_beta~{beta:.1f}_length~{length:g}.nc")


def cycles(ds: xr.Dataset) -> tuple[np.ndarray, float]:
    """(cycles as rows (particle, w_k, w_k+1, dt_k, dz_k), s_0) of a trajectory (module docstring)."""
    t = ds.time.values
    x, y, z = (ds[v].values.astype(np.float64) for v in ("x", "y", "z"))
    length = float(json.loads(ds.attrs["parameters"])["length"])
    step = np.diff(z, axis=0)
    step -= length * np.round(step / length)  # unwrap the periodic axis
    z = np.concatenate([z[:1], z[:1] + np.cumsum(step, axis=0)])
    ray = math.atan2(y.mean(), x.mean())
    s0 = float(np.median((x * math.cos(ray) + y * math.sin(ray)).min(axis=1)))
    phi = np.angle(np.exp(1j * (np.arctan2(y, x) - ray)))
    rows = []
    for i in range(phi.shape[1]):
        p = phi[:, i]
        armed, last = bool(p[0] < -EPS), None
        for k in range(len(t) - 1):
            armed = armed or p[k] < -EPS
            if armed and p[k] < 0.0 <= p[k + 1] and p[k + 1] - p[k] < 0.5:
                f = -p[k] / (p[k + 1] - p[k])
                tc, xc, yc, zc = (a[k] + f * (a[k + 1] - a[k]) for a in (t, x[:, i], y[:, i], z[:, i]))
                w = math.sqrt(max(xc * xc + yc * yc - s0 * s0, 0.0))
                if last is not None:
                    rows.append((i, last[1], w, tc - last[0], zc - last[2]))
                last, armed = (tc, w, zc), False
    return np.array(rows), s0


def landing_table(w1: np.ndarray, w2: np.ndarray, half_chord: float, path: Path) -> np.ndarray:
    """The cycles' conditional density of w_k+1/W given w_k/W, written as a landing table and read back."""
    h, _, _ = np.histogram2d(
        np.clip(w1 / half_chord, 0, 1 - 1e-12), np.clip(w2 / half_chord, 0, 1 - 1e-12), bins=BINS, range=[[0, 1]] * 2
    )
    rows = h.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        density = np.where(rows > 0, h / rows * BINS, np.nan)
    c = (np.arange(BINS) + 0.5) / BINS
    xr.Dataset({"landing_density": (("w1_frac", "w2_frac"), density)}, coords={"w1_frac": c, "w2_frac": c}).to_netcdf(
        path
    )
    return read_landing_cdf(path)


def monte_carlo(fill, beta, gamma, mode, sigma, t0, slope, cdf, radius, rps, t_end):
    h = geometry.depth_from_fill(fill, radius)
    n_times = int(round(t_end / 0.12)) + 1
    sums = _power_sums(
        PARTICLES, 20141231, radius, radius - h, geometry.half_chord(h, radius), geometry.tan_alpha(beta, gamma),
        sigma, mode, 0.0, cdf, t0, slope, 2 * math.pi * rps, 0.12, n_times,
    )  # fmt: skip
    return np.arange(n_times) * 0.12, summarise(sums, PARTICLES)["rmsd"]


def main(results: Path, fill: float, length: float) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    if "rougheners" in cube.dims:
        cube = cube.squeeze("rougheners", drop=True)
    d = cube.sel(fill=fill, beta=7.5, length=length)
    c = cube.sel(fill=fill, length=length)
    ok = d.rmsd_dem.notnull().values
    t, dem, err = d.t.values[ok], d.rmsd_dem.values[ok], d.rmsd_dem_err.values[ok]
    fill_dem, gamma = float(d.fill_dem), float(d.gamma_dem)
    rps = float(cube.attrs["rps_dem"])
    omega = 2 * math.pi * rps
    found = {}
    for beta in (7.5, 0.0):
        with trajectory(results, fill, beta, length) as ds:
            radius = float(json.loads(ds.attrs["parameters"])["radius"])
            found[beta] = cycles(ds)
    rec, s0 = found[7.5]
    _, w1, w2, dt, dz = rec.T
    span = w1 + w2
    half_chord = math.sqrt(radius * radius - s0 * s0)
    tx = dt - np.arctan2(w1, s0) / omega - np.arctan2(w2, s0) / omega
    slope, t0 = np.polyfit(span, tx, 1)
    h_rec, _ = found[0.0]
    h_span = h_rec[:, 1] + h_rec[:, 2]
    use = h_span > 0.2 * half_chord
    sigma = float(np.std(h_rec[use, 4] / h_span[use]))
    wide = span > 0.2 * half_chord
    kappa = float(np.mean(dz[wide] / span[wide])) / geometry.tan_alpha(7.5, gamma)
    print(f"fill {fill:g}, L = {length * 1e3:g} mm: {len(rec)} cycles of {rec[:, 0].max() + 1:.0f} particles")
    print(
        f"   s_0 {s0 * 1e3:+.2f} mm, W {half_chord * 1e3:.1f} mm; cycle time mean {dt.mean():.3f} s, "
        f"median {np.median(dt):.3f} s"
    )
    print(f"   corr(w_k, w_k+1) {np.corrcoef(w1, w2)[0, 1]:.3f} (the passages': {float(d.passage_corr_dem):.3f})")
    print(
        f"   t_x mean {tx.mean():.3f} s; line t_0 {t0:+.3f} s, b {slope:+.2f} s/m; quartiles "
        f"{np.quantile(tx, [0.25, 0.5, 0.75]).round(3)}"
    )
    print(f"   dz / (w_k + w_k+1) over tan alpha at gamma_dem {gamma:.2f}: {kappa:.3f}")
    print(
        f"   sigma from the horizontal drum's cycles {sigma:.4f} (sigma_cal {float(c.sigma_cal):.4f} +- "
        f"{float(c.sigma_cal_err):.4f})"
    )
    with tempfile.TemporaryDirectory() as tmp:
        cdf = landing_table(w1, w2, half_chord, Path(tmp) / "landing.nc")
    runs = {
        "DEM": (t, dem),
        "perfect mixing, sigma_cal": monte_carlo(fill_dem, 7.5, gamma, MODE_PERFECT, float(c.sigma_cal), 0.0, 0.0,
                                                 NO_TABLE, radius, rps, t[-1]),
        "cycles (table, t_x line, sigma)": monte_carlo(fill_dem, 7.5, gamma, MODE_TABULATED, sigma, t0, slope, cdf,
                                                       radius, rps, t[-1]),
    }  # fmt: skip
    for name, (tt, y) in runs.items():
        y = np.interp(t, tt, y)
        values = " / ".join(f"{np.interp(s, t, y) * 1e6:.1f}" for s in TIMES)
        band = "" if name == "DEM" else f", inside +-2 s.e. {np.mean(np.abs(y - dem) <= 2 * err):.2f} of the window"
        print(f"   {name}: RMSD at 5, 10, 20 s {values} mm^2, period {oscillation_period(t, y, rps):.2f} s{band}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]))
