"""DEM strong scaling: particle-steps/s against the number of numba threads, and memory per particle.

    python benchmarks/dem_scaling.py                  # L = 0.042 and 0.21 m, threads 1 .. cpu_count
    python benchmarks/dem_scaling.py --large          # plus 1.13e6 particles (R = 0.3 m, fill 0.5)

For each cell length the fill-0.26 drum of Table 1 is built, settled (``--settle`` s, wall
at rest) and rotated (``--spin`` s); then the same ``--steps`` steps are timed from copies
of that state, once per thread count (identical work; the final states must agree
bitwise, which is checked). Printed per thread count T: particle-steps/s, speed-up
S = rate(T) / rate(1) and parallel efficiency E = S / T. Memory: bytes per particle of
the state arrays (nbytes / N) and of the process's peak resident memory growth while the
state was made and advanced (work space and neighbour-list rebuilds included; meaningful
for large N, where it exceeds the interpreter's own memory). Every figure line names the
core count. ``--large`` adds the fill-0.5 bed of an R = 0.3 m, L = 0.21 m drum (N_p = 31460
(0.3/0.05)^2 = 1.13e6; inserted and let fall for LARGE_PREP s, not settled: a timing of few
contacts, mainly to show memory O(N) and no size limits) for ``--large-steps`` steps.
Needs NUMBA_NUM_THREADS >= the largest thread count (numba's default is the core count).
A run uses at most as many threads as it has work chunks (:mod:`rotdisp.dem.forces`:
N / 256, at most 64), which is printed.
"""

from __future__ import annotations

import argparse
import copy
import gc
import os
import time

import numpy as np

#: fall time of the --large bed before the timing [s] (a few steps: the list is built, every array touched)
LARGE_PREP = 2e-4


def _status(key: str) -> int:
    """A memory figure of /proc/self/status [bytes] (Linux)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise KeyError(key)


def reset_peak_rss() -> int:
    """Reset the peak resident memory (VmHWM, Linux >= 4.0) and return the current one [bytes]."""
    gc.collect()
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass  # then the peak is the process's overall one: an upper bound
    return _status("VmRSS")


def state_bytes(st) -> int:
    return sum(a.nbytes for a in st.arrays().values())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lengths", type=float, nargs="*", default=[0.042, 0.21], help="cell lengths L [m]")
    ap.add_argument("--fill", type=float, default=0.26, help="fill fraction [1]")
    ap.add_argument("--steps", type=int, default=5000, help="timed steps per thread count [1]")
    ap.add_argument("--settle", type=float, default=0.3, help="settling time before rotation [s]")
    ap.add_argument("--spin", type=float, default=0.3, help="rotation before timing [s]")
    ap.add_argument(
        "--threads", type=int, nargs="+", default=None, help="thread counts (default 1, 2, 4, ... and cpu_count) [1]"
    )
    ap.add_argument("--large", action="store_true", help="also a 1.13e6-particle bed (R = 0.3 m, fill 0.5)")
    ap.add_argument("--large-steps", type=int, default=200, help="timed steps of the --large bed [1]")
    args = ap.parse_args()

    import numba

    from rotdisp.dem.drum import drum_of
    from rotdisp.dem.engine import advance
    from rotdisp.dem.forces import chunk_bounds
    from rotdisp.dem.insert import insert_bed
    from rotdisp.dem.params import DEMParams
    from rotdisp.dem.state import make_state

    cores = os.cpu_count()
    if args.threads:
        threads = args.threads
    else:
        threads = sorted({t for t in (1, 2, 4, 8, 16, 32, 64) if t <= cores} | {cores})
    if max(threads) > numba.config.NUMBA_NUM_THREADS:
        raise SystemExit(
            f"threads {max(threads)} > NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS}: set NUMBA_NUM_THREADS"
        )
    # compile once on a tiny bed, so that the memory figures below hold no compiler memory
    tiny = DEMParams(radius=0.03, length=0.012, settle=0.0, warmup=0.0, duration=0.0)
    pos, diam = insert_bed(tiny, np.random.default_rng(0))
    advance(make_state(pos, diam, tiny.rho), drum_of(tiny), 10)
    print(
        f"cores: {cores}, numba threading layer: {numba.threading_layer()}, NUMBA_NUM_THREADS "
        f"{numba.config.NUMBA_NUM_THREADS}"
    )

    cases = [(DEMParams(fill=args.fill, length=length), args.settle, args.spin, args.steps) for length in args.lengths]
    if args.large:
        cases.append((DEMParams(fill=0.5, radius=0.3, length=0.21), LARGE_PREP, 0.0, args.large_steps))
    for p, settle, spin, steps in cases:
        rss0 = reset_peak_rss()
        numba.set_num_threads(max(threads))
        t0 = time.perf_counter()
        pos, diam = insert_bed(p, np.random.default_rng(p.seed))
        st = make_state(pos, diam, p.rho)
        n_settle = int(round(settle / p.dt))
        drum = drum_of(p, step_rot=n_settle)
        advance(st, drum, n_settle + int(round(spin / p.dt)))
        prep = time.perf_counter() - t0
        growth = _status("VmHWM") - rss0  # state, work space and rebuilds; before the copies below
        print(
            f"\nN = {st.n} particles, R = {p.radius} m, L = {p.length} m, fill {p.fill}: "
            f"{settle} s settled + {spin} s rotated in {prep:.0f} s wall; {steps} timed steps per thread count; "
            f"{len(chunk_bounds(st.n, drum.chunk)) - 1} work chunks of ~{drum.chunk} particles (the most threads "
            f"it can use) (cores: {cores})"
        )
        rates, final = {}, None
        for t in threads:
            numba.set_num_threads(t)
            run = copy.deepcopy(st)
            t0 = time.perf_counter()
            advance(run, drum, steps)
            wall = time.perf_counter() - t0
            rates[t] = st.n * steps / wall
            snap = [a.tobytes() for a in run.arrays().values()]
            if final is None:
                final = snap
            elif snap != final:
                raise SystemExit(f"threads {t}: state differs bitwise from threads {threads[0]}")
            s = rates[t] / rates[threads[0]] * threads[0]
            print(
                f"  threads {t:3d} (cores: {cores}): {rates[t]:.4g} particle-steps/s, speed-up {s:.2f}, "
                f"parallel efficiency {s / t:.2f}"
            )
        print(
            f"  memory (cores: {cores}): state arrays {state_bytes(st) / st.n:.0f} B/particle "
            f"(neighbour-row capacity {st.nbr.shape[1]}, mean half-list row {st.nn.mean():.2f}); peak RSS growth "
            f"{growth / st.n:.0f} B/particle ({growth / 2**20:.0f} MiB)"
        )
        print(f"  final states of all thread counts bitwise equal (cores: {cores})")
        del st, run


if __name__ == "__main__":
    main()
