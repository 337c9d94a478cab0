"""The workflow's measured Monte Carlo against the DEM in a cube: period, band, RMSD at 5, 10, 20 s (issue 18).

Usage:
    python validation/default_run_2026-12-22/dag_numbers.py results/rmsd.nc > dag_numbers.txt

For every fill at beta 7.5, L = 0.012 m: the DEM's ripple period (rotdisp.cube.oscillation) and RMSD, and for
rmsd_mc_measured, rmsd_mc_p_fit and the matched perfect-mixing Monte Carlo the period and the fraction of the
DEM's window inside rmsd_dem +- 2 rmsd_dem_err; p_fit and the correlations of the cycles and the passages.
"""

import sys
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.oscillation import oscillation_period

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "cycles"))
from inputs import agreement  # the band fraction of validation/cycles

TIMES = (5.04, 10.08, 20.16)


def describe(t, y, rps):
    at = " / ".join(f"{np.interp(s, t, y) * 1e6:.1f}" for s in TIMES)
    return f"period {oscillation_period(t, y, rps):.2f} s, RMSD at 5, 10, 20 s {at} mm^2"


def main(path: str) -> None:
    cube = xr.open_dataset(path)
    if "rougheners" in cube.dims:
        cube = cube.squeeze("rougheners", drop=True)
    rps = float(cube.attrs["rps_dem"])
    for fill in cube.fill.values:
        d = cube.sel(fill=fill, beta=7.5, length=0.012)
        ok = d.rmsd_dem.notnull().values
        t, dem, err = d.t.values[ok], d.rmsd_dem.values[ok], d.rmsd_dem_err.values[ok]
        print(f"fill {fill:g}: DEM {describe(t, dem, rps)}")
        curves = {v: d[v].values[ok] for v in ("rmsd_mc_measured", "rmsd_mc_p_fit")}
        curves["rmsd_mc_matched (perfect)"] = d.rmsd_mc_matched.sel(mixing="perfect").values[ok]
        for name, y in curves.items():
            print(f"   {name}: {describe(t, y, rps)}, inside +-2 s.e. {agreement(t, y, dem, err)[0]:.2f}")
        print(
            f"   p_fit {float(d.p_fit):.3f} +- {float(d.p_fit_err):.3f}; cycle_corr_dem {float(d.cycle_corr_dem):.3f};"
            f" passage_corr_dem {float(d.passage_corr_dem):.3f}"
        )


if __name__ == "__main__":
    main(sys.argv[1])
