"""DEM throughput on a settled, rotating bed: particle-steps per wall second.

    python benchmarks/dem_throughput.py --fill 0.26 --length 0.042 --steps 40000

Builds the drum of Table 1 with the given fill and cell length, settles it (``--settle``
s, cylinder at rest), rotates it for ``--spin`` s so that the bed flows, then times
``--steps`` steps of the compiled loop (neighbour rebuilds included, no output). The
figure is N x steps / wall seconds. Compilation happens before timing (numba cache).
The last line is ``particle-steps/s: <value>``; compare with LAMMPS on the same machine
in the same session (benchmarks/lammps*).

On a machine shared with other jobs, set ``OMP_WAIT_POLICY=PASSIVE``: with the default
(spinning) OpenMP threads, a step's two parallel loops wait for a descheduled thread at
every barrier, and 2 threads ran 4-30 times slower than 1 on 2 busy cores. Compare
codes by interleaved runs (a, b, a, b, ...) and medians.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fill", type=float, default=0.26, help="fill fraction [1]")
    ap.add_argument("--length", type=float, default=0.042, help="periodic cell length, multiple of 3 mm [m]")
    ap.add_argument("--steps", type=int, default=40000, help="timed steps [1]")
    ap.add_argument("--settle", type=float, default=0.4, help="settling time before rotation [s]")
    ap.add_argument(
        "--spin",
        type=float,
        default=2.0,
        help="rotation before timing [s]; the bed needs ~1 s to reach its angle of repose",
    )
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default: all) [1]")
    ap.add_argument("--seed", type=int, default=0, help="random seed [1]")
    args = ap.parse_args()

    import numba

    from rotdisp.dem.drum import drum_of
    from rotdisp.dem.engine import advance
    from rotdisp.dem.insert import insert_bed
    from rotdisp.dem.observables import kinetic_energy
    from rotdisp.dem.params import DEMParams
    from rotdisp.dem.state import make_state

    if args.threads:
        numba.set_num_threads(args.threads)
    p = DEMParams(fill=args.fill, length=args.length, seed=args.seed)
    pos, diam = insert_bed(p, np.random.default_rng(p.seed))
    st = make_state(pos, diam, p.rho)
    n_settle = int(round(args.settle / p.dt))
    drum = drum_of(p, step_rot=n_settle)
    t0 = time.perf_counter()
    advance(st, drum, n_settle + int(round(args.spin / p.dt)))
    t_prep = time.perf_counter() - t0
    builds0 = st.n_builds
    t0 = time.perf_counter()
    advance(st, drum, args.steps)
    wall = time.perf_counter() - t0
    rate = st.n * args.steps / wall
    print(f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()} ({numba.threading_layer()})")
    print(
        f"particles: {st.n}, fill {p.fill}, L = {p.length} m, settle {args.settle} s + spin {args.spin} s "
        f"({t_prep:.1f} s wall incl. compilation)"
    )
    print(
        f"timed: {args.steps} steps in {wall:.2f} s, {st.n_builds - builds0} neighbour-list builds, "
        f"mean half-list row {st.nn.mean():.2f}, kinetic energy {kinetic_energy(st):.3g} J"
    )
    print(f"particle-steps/s: {rate:.4g}")


if __name__ == "__main__":
    main()
