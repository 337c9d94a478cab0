"""The numbers of docs/validation.md ("The avalanche measured in the default run") from a run's cube.

Usage: python validation/default_run_2026-12-17/cube_numbers.py RESULTS/rmsd.nc > cube_numbers.txt
(RMSD in mm^2; "frac inside": the fraction of the DEM's window where the measured Monte Carlo lies
within +-2 of the DEM's standard errors)."""

import sys

import xarray as xr

from rotdisp.cube.dem_layer import bulk_velocity_budget
from rotdisp.cube.oscillation import rmsd_periods

c = xr.open_dataset(sys.argv[1])
for fill in c.fill.values:
    d = c.sel(fill=fill, beta=7.5, length=0.012)
    h = c.sel(fill=fill, beta=0.0, length=0.012)
    print(
        f"fill {fill}: corr {float(d.passage_corr_dem):.3f} ts {float(d.transit_time_dem):.3f} "
        f"t0 {float(d.transit_t0_dem):.3f} slope {float(d.transit_slope_dem):.3f} "
        f"t_x {float(d.transit_excess_dem):.3f} sigma_p {float(d.sigma_passage_dem):.4f} "
        f"m {float(d.passage_slope_dem):.4f} tanA {float(d.tan_alpha_passage_dem):.4f} "
        f"frac {float(d.layer_fraction_dem):.3f} d0 {float(d.layer_thickness_dem) * 1e3:.2f}mm "
        f"us {float(d.surface_velocity_dem):.4f} n {float(d.passages_dem):.0f} p_fit {float(d.p_fit):.3f}"
    )
    print(
        f"   horizontal corr {float(h.passage_corr_dem):.3f} sigma_p {float(h.sigma_passage_dem):.4f} "
        f"ts {float(h.transit_time_dem):.3f}; sigma_cal {float(c.sigma_cal.sel(fill=fill, length=0.012)):.4f}"
    )
    for t in (5.04, 10.08, 20.16):
        at = dict(t=t, method="nearest")
        row = [
            f"DEM {float(d.rmsd_dem.sel(**at)) * 1e6:.1f} +- {float(d.rmsd_dem_err.sel(**at)) * 1e6:.1f}",
            f"measured {float(d.rmsd_mc_measured.sel(**at)) * 1e6:.1f}",
            f"perfect {float(d.rmsd_mc_matched.sel(mixing='perfect').sel(**at)) * 1e6:.1f}",
            f"none {float(d.rmsd_mc_matched.sel(mixing='none').sel(**at)) * 1e6:.1f}",
            f"pfit {float(d.rmsd_mc_p_fit.sel(**at)) * 1e6:.1f}",
        ]
        print(f"   t {t}: " + "  ".join(row))
    ok = d.rmsd_dem.notnull() & (d.rmsd_dem.t > 0)
    z = ((d.rmsd_mc_measured - d.rmsd_dem) / d.rmsd_dem_err).where(ok)
    print(f"   measured within +-2 s.e.: frac inside {float((abs(z) <= 2).sum() / ok.sum()):.2f}")
print(rmsd_periods(c).sel(beta=7.5, length=0.012).to_dataframe().T)
print(bulk_velocity_budget(c).sel(beta=7.5, length=0.012).to_dataframe().T)
