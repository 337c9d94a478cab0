"""The cycles' axial step against Eq. 7, and what the measured step would do to the Monte Carlo (issue 18).

Usage:
    python validation/cycles/step_law.py RESULTS > validation/cycles/step_law.txt

RESULTS: the default run's results/ (the cube, the DEM trajectories and point files, the measured Monte Carlo's
points). Exploratory: not part of the workflow.

Why. The measured Monte Carlo steps (w1 + w2) tan(alpha) per avalanche (Eq. 7) plus the collisional term. The
DEM's cycles carry its bulk flux, and their step per chord through the origin is 1.2-1.3 tan(alpha)
(docs/validation.md): with Eq. 7 the Monte Carlo's bulk velocity is 18-25 % below the DEM's although its RMSD
follows the DEM's. This script fits the cycles' step dz_k against the chord L_k = w_k + w_k+1 (least squares,
with an intercept: dz = c0 + c1 L) and against (L, dt_k); runs the measured Monte Carlo (the landing table, the
t_x line, the stationary start; variants.py's loop with the step c0 + c1 L + sigma L xi) with Eq. 7, with the
step through the origin (c0 = 0, c1 = sum L dz / sum L^2) and with the affine fit; and measures which part of
the DEM's flux moves in rigid rotation (|v - Omega x r| below 10 % of Omega r plus 1 mm/s, every fifth frame).
"""

import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr
from inputs import agreement, cycle_table, dem_curve, measured_point, point_name
from variants import rmsd

from rotdisp.cube.oscillation import oscillation_period
from rotdisp.dem.rmsd import open_trajectory, read_frames
from rotdisp.montecarlo.landing import read_landing_cdf

PARTICLES = 100_000
TIMES = (5.04, 10.08, 20.16)


def rigid_share(path: Path) -> tuple[float, float, float]:
    """Fraction of particle-frames in rigid rotation, their mean vz [m/s], and their share of the flux."""
    ds = open_trajectory(path)
    frames = slice(0, ds.sizes["time"], 5)
    x, y, vx, vy, vz = (read_frames(ds, v, frames) for v in ("x", "y", "vx", "vy", "vz"))
    omega = 2 * math.pi * float(ds.attrs["rps"])
    rigid = np.hypot(vx + omega * y, vy - omega * x) < 0.1 * omega * np.hypot(x, y) + 1e-3
    return float(rigid.mean()), float(vz[rigid].mean()), float(vz[rigid].sum() / vz.sum())


def main(results: Path) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    rps = float(cube.attrs["rps_dem"])
    print(f"# python validation/cycles/step_law.py {results}  ({PARTICLES} particles)")
    for fill in cube.fill.values:
        point = measured_point(results, fill)
        tan_a, sigma = point["tan_alpha"], point["sigma"]
        table = cycle_table(results, fill)
        L, dz, dt = (table.w1 + table.w2).values, table.dz.values, table.dt.values
        c1, c0 = np.polyfit(L, dz, 1)
        m = float(np.sum(L * dz) / np.sum(L * L))
        (a_l, a_t, a_0), *_ = np.linalg.lstsq(np.c_[L, dt, np.ones_like(L)], dz, rcond=None)
        share = rigid_share(results / "dem" / point_name(fill, 7.5))
        print(f"fill {fill:g}: tan alpha {tan_a:.4f}")
        corr = np.corrcoef(L, dz)[0, 1]
        print(f"   dz = {c0 * 1e3:+.3f} mm + {c1:.4f} L (corr(dz, L) {corr:.3f}); through 0: {m:.4f} L")
        print(f"   dz = {a_l:.4f} L + {a_t * 1e3:.3f} mm/s dt {a_0 * 1e3:+.3f} mm")
        print(
            f"   rigid rotation: {share[0]:.2f} of the particle-frames, mean vz {share[1] * 1e3:.3f} mm/s, "
            f"{share[2]:.3f} of the flux"
        )
        cdf = read_landing_cdf(point["landing_table"], point["landing_variable"])
        t, y, err = dem_curve(cube, fill)
        velocity = float(cube.axial_velocity_dem.sel(fill=fill, beta=7.5, length=0.012))
        at = " / ".join(f"{np.interp(s, t, y) * 1e6:.1f}" for s in TIMES)
        print(f"   DEM: RMSD at 5, 10, 20 s {at} mm^2, period {oscillation_period(t, y, rps):.2f} s, "
              f"velocity {velocity * 1e3:.3f} mm/s")  # fmt: skip
        for label, (k0, k1) in (("Eq. 7", (0.0, tan_a)), ("through 0", (0.0, m)), ("affine", (c0, c1))):
            v, s1 = rmsd(point, PARTICLES, int(point["seed"]), t.size, cdf, c0=k0, c1=k1, sigma=sigma)
            rms = agreement(t, v, y, err)[1]
            at = " / ".join(f"{np.interp(s, t, v) * 1e6:.1f}" for s in TIMES)
            print(
                f"   MC step {label:9s}: RMSD at 5, 10, 20 s {at} mm^2, RMS deviation {rms:.3f}, "
                f"velocity {s1[-1] / t[-1] * 1e3:.3f} mm/s"
            )


if __name__ == "__main__":
    main(Path(sys.argv[1]))
