"""Monte Carlo throughput: numba kernel against the plain numpy event loop, in one run.

Case (issue 2): N = 1e5 particles, 10 revolutions (t_end = 120 s at n = 1/12 rps), 1001 output
times, fill 0.26, perfect mixing, sigma = 0.055, paper geometry. Prints the median wall time of
several repeats after JIT warm-up, avalanches per second, the ratio to numpy, and the cost of the
first call in a fresh interpreter (numba's on-disk cache, ``cache=True``, makes it a load, not a
compile, after the first run on a machine).

    python benchmarks/mc_throughput.py [--repeats 7] [--threads 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

import numba

from rotdisp import montecarlo as mc
from rotdisp.montecarlo import kernel, reference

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


if __name__ == "__main__":
    main()
