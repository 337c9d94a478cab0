"""The measured Monte Carlo started in its own stationary state instead of uniformly over the bed (issue 18).

Usage:
    python validation/cycles/stationary_start.py RESULTS > validation/cycles/stationary_start.txt

RESULTS: the default run's results/ (the cube, the DEM point files and the measured Monte Carlo's points, whose
attributes give every parameter of the run). Exploratory: the event loop is variants.py's (rotdisp.montecarlo.kernel's
pieces with other starts); not part of the workflow.

Why. The Monte Carlo starts every particle uniformly over the bed's cross-section
(rotdisp.montecarlo.kernel.initial_position). With perfect mixing and instantaneous avalanches that is the
stationary state of its dynamics (the area element of the bed is T(w) times Eq. 9's density of w), so its
RMSD(t) is that of a bed in steady rolling, as the DEM's is (averaged over origins in a warmed-up record). With
the DEM's measured landing table it is not: the cycles never cross the ray into the bed below w/W = 0.30
(fill 0.5) or 0.45 (fill 0.26), where the flowing layer covers the ray, and the table's chain has no
stationary weight there, while 8 % and 12 % of the bed's area lie there. The Monte Carlo's particles that start
there make short, slow cycles until the chain carries them out: a transient that the DEM does not have. Three
starts, the same particles (seeds) and parameters:

- bed: the package's start (uniform over the bed);
- arcs: the package's start = "stationary" (rotdisp.montecarlo.kernel.stationary_position, found here): on a
  rigid arc, its half-chord w drawn from the chain's stationary law pi weighted by the arc time T(w), a
  uniform phase along the arc;
- renewal: the equilibrium renewal start: a cycle (take-off at w1, the avalanche to w2, the arc of w2) drawn
  with probability pi(w1) P(w2 | w1) (t_s + T(w2)), and a uniform time within it since the take-off, so that
  a fraction of the particles is in the flowing layer at t = 0 (its step booked at the middle of t_s, counted
  if that is at or after t = 0, as in the package);

each also with the step moved through the layer at a uniform rate ("+ramp": z at every output time inside
an avalanche of t_s > 0 interpolated between take-off and landing, the part after t = 0 counted) instead of
booked at the middle of t_s. Printed: RMSD at 5, 10, 20 s, the ripple's period, the fraction of the window
inside the DEM's +-2 s.e. and the RMS of (MC - DEM) / DEM over t > 1 s.
"""

import sys
from pathlib import Path

import numpy as np
import xarray as xr
from inputs import agreement, dem_curve, measured_point
from variants import rmsd

from rotdisp.cube.oscillation import oscillation_period
from rotdisp.montecarlo.landing import read_landing_cdf

STARTS = ("bed", "arcs", "renewal")
PARTICLES = 100_000
SEED = 12345
TIMES = (5.04, 10.08, 20.16)


def run(point: dict, n_times: int) -> dict[str, np.ndarray]:
    cdf = read_landing_cdf(point["landing_table"], point["landing_variable"])
    out = {}
    for ramp in (False, True):
        for k, name in enumerate(STARTS):
            out[name + ("+ramp" if ramp else "")] = rmsd(point, PARTICLES, SEED, n_times, cdf, start=k, ramp=ramp)[0]
    return out


def main(results: Path) -> None:
    cube = xr.open_dataset(results / "rmsd.nc")
    rps = float(cube.attrs["rps_dem"])
    print(f"# python validation/cycles/stationary_start.py {results}  ({PARTICLES} particles, seed {SEED})")
    for fill in cube.fill.values:
        point = measured_point(results, fill)
        t, y_dem, err = dem_curve(cube, fill)
        curves = {"DEM": y_dem, **{k: v[: t.size] for k, v in run(point, t.size).items()}}
        print(f"fill {fill:g} (fill_dem {point['mc_fill']:.3f}):")
        for label, y in curves.items():
            at = " / ".join(f"{np.interp(s, t, y) * 1e6:.1f}" for s in TIMES)
            inside, rms = agreement(t, y, y_dem, err)
            band = "" if label == "DEM" else f", inside +-2 s.e. {inside:.2f}, RMS deviation (t > 1 s) {rms:.3f}"
            print(f"   {label:8s} RMSD at 5, 10, 20 s {at} mm^2, period {oscillation_period(t, y, rps):.2f} s{band}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
