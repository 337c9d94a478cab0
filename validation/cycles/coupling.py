"""The cycle's step and its time coupled: the measured Monte Carlo with the inclined drum's own spread (issue 18).

Usage:
    python validation/cycles/coupling.py RESULTS > validation/cycles/coupling.txt
    python validation/cycles/coupling.py RESULTS DEM_POINT > validation/long_record/coupling_fill_0.26.txt

RESULTS: the default run's results/ (the cube, the DEM trajectories and point files, the measured Monte Carlo's
points). With DEM_POINT (a DEM point file of a longer record of one of its points, validation/long_record), only
that fill, judged against that record's RMSD and band. Exploratory: not part of the workflow.

Why. In the DEM a cycle whose axial step is longer than Eq. 7's for its chord also takes longer: the residuals
of dz_k (about tan(alpha) L, its mean offset removed) and of t_x (about the t_x line) are correlated (0.50 at
fill 0.26, 0.29 at fill 0.5). The measured Monte Carlo has sigma from the horizontal drum and a layer time
fixed by the chord. Here the same Monte Carlo (landing table, t_x line, stationary start; variants.py's
loop) is run with sigma from the inclined drum's own residual spread, with t_s + kappa sigma L xi (kappa the
regression of the t_x residual on the step residual [s/m]), and with the rest of the t_x scatter as
independent Gaussian noise, each against the DEM: RMSD at 5, 10, 20 s, period, the fraction inside +-2 s.e.,
the RMS of (MC - DEM) / DEM over t > 1 s.
"""

import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr
from inputs import agreement, cycle_table, dem_curve, measured_point, point_curve, timing_regression
from variants import rmsd

from rotdisp.cube.oscillation import oscillation_period
from rotdisp.montecarlo.landing import read_landing_cdf


def describe(t, y, rps):
    at = " / ".join(f"{np.interp(q, t, y) * 1e6:.1f}" for q in (5.04, 10.08, 20.16))
    return f"RMSD at 5, 10, 20 s {at} mm^2, period {oscillation_period(t, y, rps):.2f} s"


def main(results: Path, against: Path | None = None) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    rps = float(cube.attrs["rps_dem"])
    print(f"# python validation/cycles/coupling.py {results} {against or ''} (100000 particles)")
    fills = cube.fill.values if against is None else [point_curve(against)[3]]
    for fill in fills:
        a = measured_point(results, fill)
        tab = cycle_table(results, fill)
        L = (tab.w1 + tab.w2).values
        dz = tab.dz.values
        tx = tab.t_x.values
        tan_a = a["tan_alpha"]
        rz = dz - tan_a * L - np.mean(dz - tan_a * L)  # residual about Eq. 7's slope (offset removed)
        sig_i = math.sqrt(np.sum(rz**2) / np.sum(L**2))
        b, t0 = a["transit_slope"], a["transit_t0"]
        rt = tx - t0 - b * L
        kappa, noise = timing_regression(rz, rt)
        print(
            f"fill {fill:g}: sigma of the inclined drum's steps about Eq. 7 {sig_i:.4f} (the horizontal drum's "
            f"{a['sigma']:.4f}); kappa {kappa:.1f} s/m; independent timing noise {noise:.3f} s"
        )
        cdf = read_landing_cdf(a["landing_table"], a["landing_variable"])
        t, y, e = dem_curve(cube, fill) if against is None else point_curve(against)[:3]
        for label, sg, kp, nz in (
            ("now", a["sigma"], 0.0, 0.0),
            ("sigma incl", sig_i, 0.0, 0.0),
            ("sigma incl + kappa", sig_i, kappa, 0.0),
            ("sigma incl + kappa + noise", sig_i, kappa, noise),
            ("sigma h + noise", a["sigma"], 0.0, noise),
        ):
            v, _ = rmsd(a, 100_000, int(a["seed"]), t.size, cdf, sigma=sg, kappa=kp, noise=nz)
            band, rms = agreement(t, v, y, e)
            print(f"   {label:28s}: {describe(t, v, rps)}, band {band:.2f}, RMS deviation {rms:.3f}")
        print(f"   DEM: {describe(t, y, rps)}")


if __name__ == "__main__":
    main(*map(Path, sys.argv[1:]))
