"""Question (iii) of the study (docs/study.md): the DEM at four fills in the default's 12 mm cell.

Usage:
    python validation/study_fills/fill_numbers.py RESULTS [LENGTH] > validation/study_fills/numbers.txt

LENGTH: the DEM cell's length [m] (default 0.012; question (ii) prints the 21 mm cell's with 0.021,
validation/study_length/).

RESULTS: the results/ of the default config with the DEM at the study's four fills and the paper's wall:
    snakemake -j2 --config 'dem={grid: {fill: [0.15, 0.26, 0.35, 0.5], beta: [7.5], length: [0.012], rougheners: [52]}}'
Printed per fill: the DEM's gamma and fill (beta 7.5 and the horizontal drum), sigma_cal, the measured
avalanche (corr(w1, w2), 1 - p_fit, t_s, delta_0, u_s), the bulk velocity against the closed form at the
DEM's gamma and fill, the RMSD at 5, 10 and 20 s (mm^2, one standard error; beta 7.5 and the horizontal
drum, whose RMSD is the collisional part alone), the ripple's period (DEM,
perfect-mixing and measured Monte Carlo) and amplitude (rotdisp.cube.study_figures.oscillation_amplitude; the
Monte Carlo's over the DEM's window).
"""

import sys
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.dem_layer import bulk_velocity_budget
from rotdisp.cube.oscillation import rmsd_periods
from rotdisp.cube.study_figures import oscillation_amplitude

TIMES = (5.04, 10.08, 20.16)


def amplitude(curve: xr.DataArray) -> float:
    ok = np.isfinite(curve.values)
    return oscillation_amplitude(curve.values[ok], curve.t.values[ok])


def main(results: Path, length: float = 0.012) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    if "rougheners" in cube.dims:
        cube = cube.squeeze("rougheners", drop=True)
    periods = rmsd_periods(cube).sel(beta=7.5, length=length)
    budget = bulk_velocity_budget(cube).sel(beta=7.5, length=length)
    for fill in cube.fill.values:
        d = cube.sel(fill=fill, beta=7.5, length=length)
        h = cube.sel(fill=fill, beta=0.0, length=length)
        c = cube.sel(fill=fill, length=length)
        if not np.isfinite(float(d.gamma_dem)):
            continue  # a Monte Carlo fill without a DEM point
        p = periods.sel(fill=fill)
        print(
            f"fill {fill:g} (N = {int(d.n_particles_dem)}): gamma {float(d.gamma_dem):.2f} deg (horizontal "
            f"{float(h.gamma_dem):.2f}), fill_dem {float(d.fill_dem):.3f}, sigma_cal {float(c.sigma_cal):.4f} +- "
            f"{float(c.sigma_cal_err):.4f}"
        )
        print(
            f"   corr(w1, w2) {float(d.passage_corr_dem):.3f}, 1 - p_fit {1 - float(d.p_fit):.2f} +- "
            f"{float(d.p_fit_err):.2f}, t_s {float(d.transit_time_dem):.2f} s, delta_0 "
            f"{float(d.layer_thickness_dem) * 1e3:.1f} mm, u_s {float(d.surface_velocity_dem):.3f} m/s, layer "
            f"fraction {float(d.layer_fraction_dem):.3f}, v_ax / closed form "
            f"{float(budget.velocity_ratio.sel(fill=fill)):.3f}"
        )
        rm = [
            f"{float(d.rmsd_dem.sel(t=t, method='nearest')) * 1e6:.1f} +- "
            f"{float(d.rmsd_dem_err.sel(t=t, method='nearest')) * 1e6:.1f}"
            for t in TIMES
        ]
        print(f"   DEM RMSD at {', '.join(f'{t:g}' for t in TIMES)} s [mm^2]: {' / '.join(rm)}")
        rh = [
            f"{float(h.rmsd_dem.sel(t=t, method='nearest')) * 1e6:.1f} +- "
            f"{float(h.rmsd_dem_err.sel(t=t, method='nearest')) * 1e6:.1f}"
            for t in TIMES
        ]
        print(f"   horizontal DEM RMSD at {', '.join(f'{t:g}' for t in TIMES)} s [mm^2]: {' / '.join(rh)}")
        perfect = d.rmsd_mc_matched.sel(mixing="perfect").where(d.rmsd_dem.notnull())
        print(
            f"   ripple period: DEM {float(p.period_dem):.2f} s, perfect mixing "
            f"{float(p.period_mc_perfect):.2f} s, measured MC {float(p.period_mc_measured):.2f} s; amplitude: DEM "
            f"{amplitude(d.rmsd_dem):.3f}, perfect mixing {amplitude(perfect):.3f}"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1]), *(float(a) for a in sys.argv[2:3]))
