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

The cycles are measured by rotdisp.dem.cycles (its docstring: the ray, d, the crossings, w_k, dt_k, dz_k and
t_x = dt_k - T(w_k) / 2 - T(w_k+1) / 2) on the free surface the DEM point's analysis fitted. The Monte Carlo is
then run with the cycles' landing table (cycle_landing_density), their least-squares line t_x = t_0 + b (w_k +
w_k+1) and sigma from the horizontal drum's cycles (sigma_cycle_dem, collisional alone). A negative t_x is a
cycle shorter than its rigid arcs; the Monte Carlo takes it as measured (rotdisp.montecarlo: floored at
-min(T(w1), T(w2)) / 2, which binds only for chords near the surface's centre).
"""

import sys
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr
from inputs import fitted_surface, point_name

from rotdisp import geometry
from rotdisp.cube.oscillation import oscillation_period
from rotdisp.dem.cycles import cycle_statistics
from rotdisp.montecarlo import MonteCarloParams, simulate

TIMES = (5.04, 10.08, 20.16)
PARTICLES = 100_000
SEED = 20141231


def measured(results: Path, fill: float, beta: float, length: float) -> xr.Dataset:
    """The cycles' statistics of one DEM run (rotdisp.dem.cycles), on the surface its analysis fitted."""
    name = point_name(fill, beta, length)
    return cycle_statistics(results / "dem" / name, fitted_surface(results, name, beta))


def monte_carlo(fill, gamma, t_end, **kw):
    p = MonteCarloParams(fill, 7.5, gamma, particles=PARTICLES, seed=SEED, t_end=t_end, dt_out=0.12, **kw)
    ds = simulate(**{f: getattr(p, f) for f in p.__dataclass_fields__})
    return ds.t.values, ds.rmsd.values


def main(results: Path, fill: float, length: float) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    if "rougheners" in cube.dims:
        cube = cube.squeeze("rougheners", drop=True)
    d = cube.sel(fill=fill, beta=7.5, length=length)
    c = cube.sel(fill=fill, length=length)
    ok = d.rmsd_dem.notnull().values
    t, dem, err = d.t.values[ok], d.rmsd_dem.values[ok], d.rmsd_dem_err.values[ok]
    fill_dem, gamma = min(float(d.fill_dem), 0.5), float(d.gamma_dem)
    rps = float(cube.attrs["rps_dem"])
    cyc, hor = measured(results, fill, 7.5, length), measured(results, fill, 0.0, length)
    v = {k: float(cyc[k]) for k in cyc.data_vars if cyc[k].ndim == 0}
    tan_a = geometry.tan_alpha(7.5, gamma)
    sigma = float(hor["sigma_cycle_dem"])
    print(f"fill {fill:g}, L = {length * 1e3:g} mm: {v['cycles_dem']:.0f} cycles")
    print(
        f"   cycle time mean {v['cycle_time_dem']:.3f} s, sd {v['cycle_time_std_dem']:.3f} s; corr(w_k, w_k+1) "
        f"{v['cycle_corr_dem']:.3f} (the passages': {float(d.passage_corr_dem):.3f}; by hysteresis "
        f"{np.round(cyc['cycle_corr_by_hysteresis_dem'].values, 3)})"
    )
    print(
        f"   t_x mean {v['cycle_excess_dem']:.3f} s; line t_0 {v['cycle_excess_t0_dem']:+.3f} +- "
        f"{v['cycle_excess_t0_err_dem']:.3f} s, b {v['cycle_excess_slope_dem']:+.2f} +- "
        f"{v['cycle_excess_slope_err_dem']:.2f} s/m"
    )
    print(
        f"   step per chord {v['cycle_slope_dem']:.4f} = {v['cycle_slope_dem'] / tan_a:.3f} tan alpha (gamma_dem "
        f"{gamma:.2f}); cycles' velocity {v['cycle_velocity_dem'] * 1e3:.3f} mm/s, the DEM's "
        f"{float(d.axial_velocity_dem) * 1e3:.3f} mm/s"
    )
    print(
        f"   sigma from the horizontal drum's cycles {sigma:.4f} "
        f"(sigma_cal {float(c.sigma_cal):.4f} +- {float(c.sigma_cal_err):.4f})"
    )
    with tempfile.TemporaryDirectory() as tmp:
        table = Path(tmp) / "landing.nc"
        cyc[["cycle_landing_density"]].rename(cycle_landing_density="landing_density").to_netcdf(table)
        runs = {
            "DEM": (t, dem),
            "perfect mixing, sigma_cal": monte_carlo(
                fill_dem, gamma, t[-1], mixing="perfect", sigma=float(c.sigma_cal)
            ),
            "cycles (table, t_x line, sigma)": monte_carlo(
                fill_dem, gamma, t[-1], mixing="tabulated", landing_table=str(table), sigma=sigma,
                transit_t0=v["cycle_excess_t0_dem"], transit_slope=v["cycle_excess_slope_dem"],
            ),
        }  # fmt: skip
    for name, (tt, y) in runs.items():
        y = np.interp(t, tt, y)
        values = " / ".join(f"{np.interp(s, t, y) * 1e6:.1f}" for s in TIMES)
        band = "" if name == "DEM" else f", inside +-2 s.e. {np.mean(np.abs(y - dem) <= 2 * err):.2f} of the window"
        print(f"   {name}: RMSD at 5, 10, 20 s {values} mm^2, period {oscillation_period(t, y, rps):.2f} s{band}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]))
