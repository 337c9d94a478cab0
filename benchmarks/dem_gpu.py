"""DEM throughput on one GPU (the cuda backend, rotdisp.dem.gpu): particle-steps/s of batched drums.

    python benchmarks/dem_gpu.py                    # 1, 4 and 8 drums at fill 0.26 and 0.5, L = 0.21 m
    python benchmarks/dem_gpu.py --drums 1 --fills 0.26 --steps 2000 --json gpu.json

For each fill and batch size: B drums of Table 1 (R = 0.05 m, L = ``--length``, seeds 0..B-1)
are built on the CPU, settled on the GPU for ``--settle`` s with the cylinder at rest and rotated
for ``--spin`` s so that the beds flow; then ``--steps`` steps of the whole batch are timed (neighbour
rebuilds included, no output; kernels are compiled before). The figure is (sum of the drums'
particles) x steps / wall seconds. Then ``--kernel-steps`` more steps with every kernel synchronised
and timed alone give the time per kernel and step [us] (the sum exceeds the free-running step: the
launches no longer overlap). The issue's goals (issue 21) on one H100: 4e8 particle-steps/s for one
drum, 8e8 batched.

Needs numba-cuda (``pip install -e '.[gpu]'``) and a CUDA device; without one it says so in one line
and exits with status 2 (the simulator is no benchmark and is refused too). ``--json`` writes the
figures with the date, the device and the versions.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def refusal() -> str:
    """Why this benchmark cannot run here ('' if it can)."""
    from numba import config

    if config.ENABLE_CUDASIM:
        return "NUMBA_ENABLE_CUDASIM is set: the simulator is no benchmark (unset it on a GPU machine)"
    from rotdisp.dem.gpu import unavailable

    return unavailable()


def batch_of(fill: float, length: float, drums: int, settle: float, spin: float):
    """A :class:`~rotdisp.dem.gpu.CudaBatch` of ``drums`` settled, rotating Table 1 drums (seeds 0..drums-1)."""
    from rotdisp.dem.drum import drum_of
    from rotdisp.dem.gpu import CudaBatch
    from rotdisp.dem.insert import insert_bed
    from rotdisp.dem.params import DEMParams
    from rotdisp.dem.state import make_state

    states, records = [], []
    n_settle = 0
    for seed in range(drums):
        p = DEMParams(fill=fill, length=length, seed=seed)
        pos, diam = insert_bed(p, np.random.default_rng(p.seed))
        states.append(make_state(pos, diam, p.rho))
        n_settle = int(round(settle / p.dt))
        records.append(drum_of(p, step_rot=n_settle))
    batch = CudaBatch(states, records)
    batch.advance(n_settle + int(round(spin / records[0].dt)))
    return batch


def measure(batch, steps: int, kernel_steps: int) -> dict:
    """Particle-steps/s of ``steps`` free-running steps and the time per kernel and step [us]."""
    cuda = batch.cuda
    batch.advance(10)  # warm: every kernel compiled and launched
    cuda.synchronize()
    t0 = time.perf_counter()
    batch.advance(steps)
    cuda.synchronize()
    wall = time.perf_counter() - t0
    batch.timings = {}
    batch.advance(kernel_steps)
    per_kernel = {k: 1e6 * v / kernel_steps for k, v in sorted(batch.timings.items())}
    batch.timings = None
    return {
        "particles": int(batch.n),
        "steps": steps,
        "wall_s": wall,
        "particle_steps_per_s": batch.n * steps / wall,
        "kernel_us_per_step": per_kernel,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fills", type=float, nargs="+", default=[0.26, 0.5], help="fill fractions [1]")
    ap.add_argument("--drums", type=int, nargs="+", default=[1, 4, 8], help="batch sizes [1]")
    ap.add_argument("--length", type=float, default=0.21, help="periodic cell length, multiple of 3 mm [m]")
    ap.add_argument("--steps", type=int, default=5000, help="timed steps [1]")
    ap.add_argument("--kernel-steps", type=int, default=200, help="steps timed kernel by kernel [1]")
    ap.add_argument("--settle", type=float, default=0.4, help="settling before rotation [s]")
    ap.add_argument("--spin", type=float, default=1.0, help="rotation before timing [s]")
    ap.add_argument("--json", default=None, help="write the figures to this JSON file")
    args = ap.parse_args()
    why = refusal()
    if why:
        print(f"benchmarks/dem_gpu.py: cannot run: {why}", file=sys.stderr)
        return 2
    import numba
    import numba_cuda
    from numba import cuda

    import rotdisp

    device = cuda.get_current_device()
    name = device.name.decode() if isinstance(device.name, bytes) else str(device.name)
    out = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "device": name,
        "compute_capability": list(device.compute_capability),
        "rotdisp": rotdisp.__version__,
        "numba": numba.__version__,
        "numba_cuda": numba_cuda.__version__,
        "length_m": args.length,
        "runs": [],
    }
    print(f"device: {name}; L = {args.length} m; {args.steps} timed steps")
    for fill in args.fills:
        for drums in args.drums:
            batch = batch_of(fill, args.length, drums, args.settle, args.spin)
            res = dict(fill=fill, drums=drums, **measure(batch, args.steps, args.kernel_steps))
            out["runs"].append(res)
            kernels = ", ".join(f"{k} {v:.1f}" for k, v in res["kernel_us_per_step"].items())
            print(
                f"fill {fill:g}, {drums} drum(s), {res['particles']} particles: "
                f"{res['particle_steps_per_s']:.3g} particle-steps/s; us per step: {kernels}",
                flush=True,
            )
            del batch
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
