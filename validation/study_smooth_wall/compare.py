"""Question (i) of the study (docs/study.md): the smooth wall against the paper's roughened one.

Usage:
    python validation/study_smooth_wall/compare.py ROUGH_RESULTS SMOOTH_RESULTS > numbers.txt

ROUGH_RESULTS: the results/ of the default run (52 roughener lines; its cube has no rougheners axis);
SMOOTH_RESULTS: the results/ of the smooth-wall sweep (docs/study.md, question (i)):
    snakemake -j2 --config 'dem={grid: {fill: [0.26, 0.5], beta: [7.5], length: [0.012], rougheners: [0]}}'
The two share every DEM seed (rotdisp.points.grid: the wall does not enter a point's seed), so each
difference is the wall's. Printed per fill and beta: the cube's DEM figures with their errors, the RMSD at
5, 10 and 20 s (mm^2), the ripple's period, the closed-form bulk velocity at the DEM's gamma and fill, and
the rotation ratio s of the particles within one diameter of the wall (rotdisp.dem.observables.rotation_ratio,
from the trajectory: 1 where the bed turns with the wall, below 1 where it slips). (Not over the whole bed:
the layer's particles near the axis, r -> 0, would dominate a mean of angular velocities.)
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.oscillation import rmsd_periods
from rotdisp.dem.observables import rotation_ratio
from rotdisp.montecarlo.theory import bulk_velocity

LENGTH = 0.012
TIMES = (5.04, 10.08, 20.16)


def point(cube: xr.Dataset, **sel) -> xr.Dataset:
    c = cube.sel(**sel)
    return c.squeeze("rougheners", drop=True) if "rougheners" in c.dims else c


def trajectory(results: Path, fill: float, beta: float) -> Path:
    names = sorted((results / "dem").glob(f"fill~{fill:g}_beta~{beta:.1f}_length~{LENGTH:g}*.nc"))
    if len(names) != 1:
        raise SystemExit(f"{results}/dem: expected one trajectory of fill {fill}, beta {beta}, found {names}")
    return names[0]


def rotation(path: Path) -> tuple[float, int]:
    """(s in the shell R - d <= r < R, n_rougheners) of one trajectory."""
    with xr.open_dataset(path) as t:
        p = json.loads(t.attrs["parameters"])
        omega = 2 * math.pi * p["rps"]
        radius, d = p["radius"], p["d"]
        x, y, vx, vy = (t[v].values for v in ("x", "y", "vx", "vy"))
    return rotation_ratio(x, y, vx, vy, omega, radius - d, radius), p["n_rougheners"]


def main(rough: Path, smooth: Path) -> None:
    cubes = {"rough": xr.open_dataset(rough / "rmsd.nc"), "smooth": xr.open_dataset(smooth / "rmsd.nc")}
    periods = {k: rmsd_periods(c) for k, c in cubes.items()}
    dirs = {"rough": rough, "smooth": smooth}
    for fill in (0.26, 0.5):
        for beta in (7.5, 0.0):
            print(f"fill {fill}, beta {beta}, L = {LENGTH} m")
            for wall, c in cubes.items():
                d = point(c, fill=fill, beta=beta, length=LENGTH)
                shell, n_r = rotation(trajectory(dirs[wall], fill, beta))
                g, f = float(d.gamma_dem), float(d.fill_dem)
                v = float(d.axial_velocity_dem)
                line = (
                    f"  {wall:6s} (n_rougheners {n_r:2d}): gamma {g:.2f} deg, fill {f:.3f}, "
                    f"s at the wall {shell:.3f}, layer fraction {float(d.layer_fraction_dem):.3f}, "
                    f"passages {float(d.passages_dem):.0f}, corr(w1, w2) {float(d.passage_corr_dem):.3f}, "
                    f"u_s {float(d.surface_velocity_dem):.4f} m/s, delta_0 {float(d.layer_thickness_dem) * 1e3:.1f} mm"
                )
                if beta:
                    closed = bulk_velocity(min(f, 0.5), beta, g) if np.isfinite(g) else math.nan
                    per = point(periods[wall], fill=fill, beta=beta, length=LENGTH)
                    line += (
                        f", v_ax {v * 1e3:.3f} mm/s (closed form at its gamma and fill {closed * 1e3:.3f}, "
                        f"ratio {v / closed:.3f}), period {float(per.period_dem):.2f} s"
                    )
                else:
                    sc = point(c, fill=fill, length=LENGTH)
                    line += f", sigma_cal {float(sc.sigma_cal):.4f} +- {float(sc.sigma_cal_err):.4f}"
                print(line)
                rm = [
                    f"{float(d.rmsd_dem.sel(t=t, method='nearest')) * 1e6:.1f} +- "
                    f"{float(d.rmsd_dem_err.sel(t=t, method='nearest')) * 1e6:.1f}"
                    for t in TIMES
                ]
                print(f"         RMSD at {', '.join(f'{t:g}' for t in TIMES)} s [mm^2]: {' / '.join(rm)}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
