"""The passage statistics at longer rest times than the cube's (tau = 1, 1.5, 2, 3 s), and the
measured Monte Carlo with them, on a run's trajectories (docs/validation.md, "What the passages are").

Usage: python validation/default_run_2026-12-17/rest_scan.py RESULTS (the run's results/ folder).
Takes about 5 minutes on 2 cores. The Monte Carlo runs 20000 particles with base seed 1 and sigma
from the horizontal drum's passages; "const" uses the mean t_x as a constant layer time, "law" its
least-squares law (refused where it goes negative)."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.oscillation import oscillation_period
from rotdisp.dem.passages import layer_statistics, passages
from rotdisp.dem.surface import bed_surface
from rotdisp.montecarlo.model import run
from rotdisp.sweep.calibrate import measured_params

results = Path(sys.argv[1])
out = Path("rest_scan_points")
out.mkdir(exist_ok=True)
for fill in (0.26, 0.5):
    name = f"fill~{fill}_beta~7.5_length~0.012.nc"
    horizontal = xr.open_dataset(results / "points" / "dem" / f"fill~{fill}_beta~0.0_length~0.012.nc")
    traj = results / "dem" / name
    surface = bed_surface(traj)
    for rest in (1.0, 1.5, 2.0, 3.0):
        stats = layer_statistics(traj, surface, rest=rest)
        table = passages(traj, surface, rest=rest)
        point = xr.open_dataset(results / "points" / "dem" / name).load()
        for k in stats.data_vars:
            if k in point:
                point[k] = stats[k]
        path = out / f"rest~{rest}_{name}"
        point.to_netcdf(path)
        p = measured_params(
            point, path, particles=20000, base_seed=1, t_end=20.16, radius=0.05, rps=1 / 12, horizontal=horizontal
        )
        tx = float(stats.transit_excess_dem)
        law = (float(stats.transit_excess_t0_dem), float(stats.transit_excess_slope_dem))
        print(
            f"fill {fill} rest {rest}: passages {table.sizes['passage']} t_x<0 {np.mean(table.t_x.values < 0):.3f} "
            f"corr {float(stats.passage_corr_dem):.2f} t_x {tx:.2f} law {law[0]:.2f} + {law[1]:.1f} L "
            f"step/chord {float(stats.passage_slope_dem) / float(stats.tan_alpha_passage_dem):.2f} tan alpha "
            f"entries {float(stats.entry_rate_dem):.3f}/s"
        )
        for label, change in (
            ("const", dict(transit_t0=max(tx, 0.0), transit_slope=0.0)),
            ("law", dict(transit_t0=law[0], transit_slope=law[1])),
        ):
            try:
                r = run(dataclasses.replace(p, **change))
            except ValueError as err:
                print(f"      {label}: refused: {err}")
                continue
            y = r.rmsd.sel(t=slice(0.0, 20.17))
            rmsd = r.rmsd.sel(t=[5.04, 10.08, 15.12, 20.16], method="nearest").values * 1e6
            v = float(r.mean_dz.sel(t=20.16, method="nearest")) / 20.16 * 1e3
            period = oscillation_period(y.t.values, y.values, 1 / 12)
            print(f"      {label}: RMSD {rmsd.round(0)} mm^2, period {period:.2f} s, v {v:.2f} mm/s")
