"""Question (i) of the study (docs/study.md): the smooth wall against the paper's roughened one.

Usage:
    python validation/study_smooth_wall/compare.py RESULTS > numbers.txt   # also writes smooth_wall_rmsd.png

RESULTS: the results/ of the default config with the wall as a DEM axis (docs/study.md, question (i)):
    snakemake -j2 --config 'dem={grid: {fill: [0.26, 0.5], beta: [7.5], length: [0.012], rougheners: [0, 52]}}'
The two walls of a point share its seed (rotdisp.points.grid: the wall does not enter a point's seed), so
each difference is the wall's. Printed per fill and beta: the cube's DEM figures with their errors, the RMSD at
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


WALLS = {"smooth": 0.0, "roughened": 52.0}  # roughener lines


def trajectory(results: Path, fill: float, beta: float, rougheners: float) -> Path:
    path = results / "dem" / f"fill~{fill:g}_beta~{beta:.1f}_length~{LENGTH:g}_rougheners~{rougheners:.1f}.nc"
    if not path.is_file():
        raise SystemExit(f"{path}: no such trajectory")
    return path


def rotation(path: Path) -> tuple[float, int]:
    """(s in the shell R - d <= r < R, n_rougheners) of one trajectory."""
    with xr.open_dataset(path) as t:
        p = json.loads(t.attrs["parameters"])
        omega = 2 * math.pi * p["rps"]
        radius, d = p["radius"], p["d"]
        x, y, vx, vy = (t[v].values for v in ("x", "y", "vx", "vy"))
    return rotation_ratio(x, y, vx, vy, omega, radius - d, radius), p["n_rougheners"]


def draw(cube: xr.Dataset, out: Path) -> None:
    """The DEM's RMSD(t) of both walls at beta 7.5, a panel per fill, with their +-2 s.e. bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for ax, fill in zip(axes, (0.26, 0.5), strict=True):
        for (wall, n_lines), colour in zip(WALLS.items(), ("tab:red", "k"), strict=True):
            d = cube.sel(fill=fill, beta=7.5, length=LENGTH, rougheners=n_lines)
            ok = d.rmsd_dem.notnull()
            t, y, e = (a.where(ok, drop=True).values for a in (d.t, d.rmsd_dem * 1e6, d.rmsd_dem_err * 1e6))
            ax.fill_between(t, y - 2 * e, y + 2 * e, color=colour, alpha=0.2, lw=0)
            ax.plot(t, y, color=colour, label=f"{wall} wall ({n_lines:.0f} roughener lines)")
        ax.set(title=f"fill = {fill}", xlabel="t (s)", ylabel="RMSD (mm$^2$)")
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(f"DEM, beta = 7.5 deg, L = {LENGTH} m: smooth against roughened wall (same seeds), band +-2 s.e.")
    fig.savefig(out, dpi=120)


def main(results: Path) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    draw(cube, Path(__file__).with_name("smooth_wall_rmsd.png"))
    periods = rmsd_periods(cube)
    for fill in (0.26, 0.5):
        for beta in (7.5, 0.0):
            print(f"fill {fill}, beta {beta}, L = {LENGTH} m")
            for wall, n_lines in WALLS.items():
                at = dict(fill=fill, length=LENGTH, rougheners=n_lines)
                d = cube.sel(beta=beta, **at)
                shell, n_r = rotation(trajectory(results, fill, beta, n_lines))
                g, f = float(d.gamma_dem), float(d.fill_dem)
                v = float(d.axial_velocity_dem)
                line = (
                    f"  {wall:9s} (n_rougheners {n_r:2d}): gamma {g:.2f} deg, fill {f:.3f}, "
                    f"s at the wall {shell:.3f}, layer fraction {float(d.layer_fraction_dem):.3f}, "
                    f"passages {float(d.passages_dem):.0f}, corr(w1, w2) {float(d.passage_corr_dem):.3f}, "
                    f"u_s {float(d.surface_velocity_dem):.4f} m/s, delta_0 {float(d.layer_thickness_dem) * 1e3:.1f} mm"
                )
                if beta:
                    closed = bulk_velocity(min(f, 0.5), beta, g) if np.isfinite(g) else math.nan
                    per = periods.sel(beta=beta, **at)
                    line += (
                        f", v_ax {v * 1e3:.3f} mm/s (closed form at its gamma and fill {closed * 1e3:.3f}, "
                        f"ratio {v / closed:.3f}), period {float(per.period_dem):.2f} s"
                    )
                else:
                    sc = cube.sel(**at)
                    line += f", sigma_cal {float(sc.sigma_cal):.4f} +- {float(sc.sigma_cal_err):.4f}"
                print(line)
                rm = [
                    f"{float(d.rmsd_dem.sel(t=t, method='nearest')) * 1e6:.1f} +- "
                    f"{float(d.rmsd_dem_err.sel(t=t, method='nearest')) * 1e6:.1f}"
                    for t in TIMES
                ]
                print(f"         RMSD at {', '.join(f'{t:g}' for t in TIMES)} s [mm^2]: {' / '.join(rm)}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
