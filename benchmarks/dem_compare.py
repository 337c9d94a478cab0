"""One-thread DEM throughput of two checkouts, interleaved on the same beds: the ratio new / base.

    git worktree add /tmp/base 9655ada            # the code to compare against
    python benchmarks/dem_compare.py /tmp/base . --pairs 3

For every prepared bed (:mod:`benchmarks.dem_beds`, the same state for both codes) each
checkout runs in its own process (``python`` of this interpreter with the checkout first
on ``sys.path``), base and new alternately, ``--pairs`` times: ``--warm`` steps (springs,
lists, numba cache load), then ``--steps`` timed steps of the compiled loop
(:func:`rotdisp.dem.engine.advance`, the same call in every version). Printed per bed:
each run's particle-steps/s, the medians and the ratio of medians new / base, and the
median of the per-pair ratios (robust to drifts in the machine's load). The physics is
the one of the beds' parameters (Table 1) in both: same dt, contact law and AB3.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

try:
    from benchmarks.dem_beds import BEDS
except ImportError:  # run as a script from benchmarks/
    from dem_beds import BEDS

#: the timed child: argv = checkout, bed name, warm steps, timed steps, beds module folder
CHILD = r"""
import sys, time
sys.path.insert(0, sys.argv[1]); sys.path.insert(1, sys.argv[5])
import numba
numba.set_num_threads(1)
from dem_beds import load_bed, state_from_bed
from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance
st, p = state_from_bed(load_bed(sys.argv[2]))
drum = drum_of(p)
advance(st, drum, int(sys.argv[3]))
t = time.perf_counter()
advance(st, drum, int(sys.argv[4]))
print(st.n * int(sys.argv[4]) / (time.perf_counter() - t))
"""


def rate(checkout: Path, bed: str, warm: int, steps: int) -> float:
    """Particle-steps/s of ``checkout`` on ``bed`` (one process, one thread)."""
    here = str(Path(__file__).resolve().parent)
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE", PYTHONPATH="")
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(checkout), bed, str(warm), str(steps), here],
        capture_output=True,
        text=True,
        env=env,
        cwd=checkout,
    )
    if out.returncode:
        raise SystemExit(f"{checkout} on {bed} failed:\n{out.stderr[-2000:]}")
    return float(out.stdout.split()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base", type=Path, help="checkout to compare against (e.g. a worktree of 9655ada)")
    ap.add_argument("new", type=Path, help="checkout under test")
    ap.add_argument("--beds", nargs="+", default=["f0.5_L0.012", "f0.26_L0.042"], choices=list(BEDS))
    ap.add_argument("--pairs", type=int, default=3, help="interleaved (base, new) pairs per bed [1]")
    ap.add_argument("--warm", type=int, default=2000, help="untimed steps first [1]")
    ap.add_argument("--steps", type=int, default=20000, help="timed steps [1]")
    args = ap.parse_args()
    for c in (args.base, args.new):
        if not (c / "rotdisp" / "dem" / "engine.py").is_file():
            raise SystemExit(f"checkout = {c} has no rotdisp/dem/engine.py: give a rotdisp checkout")
    print(
        f"base {args.base}, new {args.new}; {args.pairs} pairs per bed, {args.steps} steps, 1 thread, "
        f"{os.cpu_count()} cores; particle-steps/s"
    )
    for bed in args.beds:
        base, new = [], []
        for _ in range(args.pairs):
            base.append(rate(args.base, bed, args.warm, args.steps))
            new.append(rate(args.new, bed, args.warm, args.steps))
        ratios = [n / b for b, n in zip(base, new)]
        print(f"{bed}: base {' '.join(f'{r:.3g}' for r in base)} | new {' '.join(f'{r:.3g}' for r in new)}")
        print(
            f"{bed}: median base {statistics.median(base):.4g}, new {statistics.median(new):.4g}, "
            f"ratio {statistics.median(new) / statistics.median(base):.3f} "
            f"(median of pair ratios {statistics.median(ratios):.3f})",
            flush=True,
        )


if __name__ == "__main__":
    main()
