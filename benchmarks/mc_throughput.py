"""Monte Carlo throughput: numba kernel against the plain numpy event loop, in one run.

Case (issue 2): N = 1e5 particles, 10 revolutions (t_end = 120 s at n = 1/12 rps), 1001 output
times, fill 0.26, perfect mixing, sigma = 0.055, paper geometry. Prints the median wall time of
several repeats after JIT warm-up, avalanches per second, the ratio to numpy, and the cost of the
first call in a fresh interpreter (numba's on-disk cache, ``cache=True``, makes it a load, not a
compile, after the first run on a machine).

Then the cost per avalanche of the mixing models and the time in the flowing layer (issue 18:
within 1.5x of perfect mixing without a layer time), the variants timed interleaved, repeat by
repeat, so a busy machine slows them alike: partial (p = 0.5), tabulated (a 20 x 20 table of
Eq. 9, the DEM's size), and perfect, partial and tabulated with t_s = 0.3 s + 10 s/m (w1 + w2); then
tabulated with the cycles' model of the measured Monte Carlo (step line, kappa, noise, renewal start),
without and with the step made over 1.69 s (booked at every output time it covers: dt_out = 0.12 s).

    python benchmarks/mc_throughput.py [--repeats 7] [--threads 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import xarray as xr

from rotdisp import montecarlo as mc
from rotdisp.montecarlo import kernel, landing, reference

CASE = mc.MonteCarloParams(
    fill=0.26,
    beta=7.5,
    gamma=28.0,
    mixing="perfect",
    sigma=mc.SIGMA_PAPER,
    particles=100_000,
    seed=1,
    t_end=120.0,
    dt_out=0.12,
)

FIRST_CALL = (
    "import time; t = time.perf_counter(); from rotdisp import montecarlo as mc; "
    "mc.simulate(0.26, 7.5, 28.0, 'perfect', 0.055, 1000, 1, 12.0, 0.12); "
    "print(time.perf_counter() - t)"
)


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def variants(table: str) -> dict[str, mc.MonteCarloParams]:
    """The mixing models and the layer time on :data:`CASE` (``table``: a landing-table file)."""
    layer = dict(transit_t0=0.3, transit_slope=10.0)
    partial = dict(mixing="partial", mixing_p=0.5)
    tabulated = dict(mixing="tabulated", landing_table=table)
    cases = {"perfect": {}, "partial p 0.5": partial, "tabulated 20x20": tabulated, "perfect + layer": layer}
    cases.update({"partial + layer": {**partial, **layer}, "tabulated + layer": {**tabulated, **layer}})
    # the workflow's measured Monte Carlo (issue 18): the cycles' step line, timing and step width, renewal start
    cycles = dict(step_offset=0.007, step_slope=0.29, transit_kappa=44.0, transit_noise=0.41, start="renewal")
    cases["tabulated, cycles"] = {**tabulated, **layer, **cycles}
    cases["tabulated, cycles + width"] = {**tabulated, **layer, **cycles, "step_width": 1.69}
    return {name: dataclasses.replace(CASE, **kw) for name, kw in cases.items()}


def write_eq9_table(path: Path, n: int = 20) -> str:
    """Eq. 9 as a landing table of n x n bins (the layout of the DEM analysis)."""
    x = landing.uniform_centres(n)
    density = np.tile(2.0 * x, (n, 1))
    xr.Dataset({landing.VARIABLE: (landing.DIMS, density)}, coords={"w1_frac": x, "w2_frac": x}).to_netcdf(path)
    return str(path)


def per_avalanche(repeats: int) -> None:
    """Median ns per avalanche of each :func:`variants`, timed interleaved, and the ratio to perfect."""
    with tempfile.TemporaryDirectory() as tmp:
        cases = variants(write_eq9_table(Path(tmp) / "eq9.nc"))
        cdfs = {k: landing.read_landing_cdf(p.landing_table) if p.landing_table else None for k, p in cases.items()}
        counts = {k: kernel.moments(p, cdfs[k])[-1, 4] for k, p in cases.items()}  # warm-up
        times: dict[str, list[float]] = {k: [] for k in cases}
        for _ in range(repeats):
            for k, p in cases.items():
                t0 = time.perf_counter()
                kernel.moments(p, cdfs[k])
                times[k].append(time.perf_counter() - t0)
    base = statistics.median(times["perfect"]) / counts["perfect"]
    print("cost per avalanche (interleaved medians; ratio to perfect mixing without a layer time):")
    for k in cases:
        cost = statistics.median(times[k]) / counts[k]
        print(f"  {k:18s} {cost * 1e9:6.1f} ns  {counts[k]:.4g} avalanches  {cost / base:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    args = ap.parse_args()
    numba.set_num_threads(args.threads)
    first = float(subprocess.run([sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, check=True).stdout)
    sums = kernel.moments(CASE)  # warm-up (JIT compile or cache load)
    avalanches = sums[-1, 4]
    t_numba = median_time(lambda: kernel.moments(CASE), args.repeats)
    t_numpy = median_time(lambda: reference.power_sums_numpy(CASE), max(3, args.repeats // 2))
    print(f"machine: {os.cpu_count()} cores, numba threads: {numba.get_num_threads()}")
    print(
        f"case: N = {CASE.particles}, t_end = {CASE.t_end} s ({CASE.t_end * CASE.rps:g} rev), "
        f"{CASE.n_times} output times, fill {CASE.fill}, sigma {CASE.sigma}, {CASE.mixing} mixing"
    )
    print(f"avalanches: {avalanches:.4g}")
    print(f"first call in a fresh interpreter (import + cached JIT load + tiny run): {first:.2f} s")
    print(
        f"numba kernel: {t_numba * 1e3:.1f} ms median of {args.repeats}  "
        f"({avalanches / t_numba:.3g} avalanches/s, {t_numba / avalanches * 1e9 * numba.get_num_threads():.1f} "
        f"ns per avalanche per thread)"
    )
    print(f"numpy event loop: {t_numpy * 1e3:.1f} ms  ({avalanches / t_numpy:.3g} avalanches/s)")
    print(f"speed-up over numpy: {t_numpy / t_numba:.1f}x")
    per_avalanche(args.repeats)


if __name__ == "__main__":
    main()
