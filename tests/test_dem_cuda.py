"""The DEM's cuda backend (rotdisp.dem.gpu) on numba-cuda's CUDA simulator, against the CPU engine.

numba reads NUMBA_ENABLE_CUDASIM when it is first imported, and this process imported it long
ago, so every simulator case runs in one child process (:data:`CHILD`, the module fixture
``sim``) with the variable set in its environment only; it writes what the GPU code computed to
files that the tests here compare with the CPU engine. The simulator runs each CUDA thread as a
Python thread, so the drums are tiny: ``SETTLED``, 40 spheres with 16 roughener lines in a
R = 16 mm, L = 12 mm drum, settled on the CPU for 6000 steps (rotating from step 5000: pair,
wall and roughener contacts all present), handed to the GPU as the CPU's checkpoint file; and a
pair of overlapping spinning spheres near the axis (``PAIR``).

Tolerances against the CPU (the two backends add the same terms in other orders, and the GPU
compiler fuses other multiply-adds, so the last bits differ and contact dynamics amplify them):
one force pass agrees to 1e-9 of the largest force; after 200 steps positions agree to 1e-12 m,
velocities to 1e-9 m/s and angular velocities to 1e-6 rad/s. Measured on 2026-12-17 (simulator):
3e-18 m, 6e-15 m/s, 2e-11 rad/s after 100 to 300 steps, so the bounds leave a factor >= 1e4 for
other compilers and CPUs. Run to run, for any launch shape and batch composition, the GPU code is
bitwise reproducible (no float atomics), which is asserted exactly.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

numba_cuda = pytest.importorskip(
    "numba_cuda", reason="numba-cuda (the `gpu` extra, part of `dev`) is not installed: the cuda backend is untested"
)

from rotdisp.dem import checkpoint as ckpt  # noqa: E402
from rotdisp.dem.drum import drum_of  # noqa: E402
from rotdisp.dem.engine import advance, rebuild_now  # noqa: E402
from rotdisp.dem.forces import compute_forces, new_windows, windows  # noqa: E402
from rotdisp.dem.gpu import full_list, half_list  # noqa: E402
from rotdisp.dem.insert import insert_bed  # noqa: E402
from rotdisp.dem.integrate import ab_coefficients, advance_particle  # noqa: E402
from rotdisp.dem.params import DEMParams  # noqa: E402
from rotdisp.dem.simulate import simulate  # noqa: E402
from rotdisp.dem.state import make_state  # noqa: E402
from rotdisp.dem.walls import line_angles, wall_motion  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
P = DEMParams(
    radius=0.016, length=0.012, n_particles=40, n_rougheners=16, rps=0.5, settle=0.05, warmup=0.0, duration=0.0, seed=2
)
STEP_ROT, SETTLE_STEPS, RUN_STEPS = 5000, 6000, 200
#: the end-to-end runs (rotdisp dem and dem-batch): 20 free-falling spheres, 50 steps of settling, 3 frames
RUN_OPTIONS = (
    "--radius 0.016 --length 0.012 --n-particles 20 --n-rougheners 16 --settle 0.0005 --warmup 0 "
    "--duration 0.0005 --dt-out 0.00025 --seed {seed}"
)
#: the same as DEMParams (seed 1): the runs that move between backends through their checkpoints
P_RUN = DEMParams(
    radius=0.016, length=0.012, n_particles=20, n_rougheners=16, settle=0.0005, warmup=0.0, duration=0.0005,
    dt_out=0.00025, seed=1,
)  # fmt: skip
#: simulated time between checkpoints of those runs (30 steps), and the step at which they stop as if killed
CKPT_S, KILL_AT = 0.0003, 75
P_RUN_KW = repr({f: getattr(P_RUN, f) for f in ("radius", "length", "n_particles", "n_rougheners", "settle",
                                                "warmup", "duration", "dt_out", "seed")})  # fmt: skip
TOL_X, TOL_V, TOL_W = 1e-12, 1e-9, 1e-6  # [m, m/s, rad/s] after RUN_STEPS steps (module docstring)
STATE = ("pos", "vel", "omg", "image", "hv", "ha", "hal", "whist", "rid", "rhist")

CHILD = """
import copy, sys
from pathlib import Path
import numpy as np
from rotdisp.cli import main
from rotdisp.dem import checkpoint as ckpt
from rotdisp.dem.drum import drum_of
from rotdisp.dem.gpu import CudaBatch
from rotdisp.dem.params import DEMParams

d = Path(sys.argv[1])
p = DEMParams(**eval(sys.argv[2]))
drum = drum_of(p, step_rot=int(sys.argv[3]))
settled, meta = ckpt.load(d / "settled.npz")
pair, _ = ckpt.load(d / "pair.npz")
save = lambda name, s: ckpt.save(d / f"{name}.npz", s, meta)
# kernels: one force pass, then one AB3 update with those forces (two drums in one batch)
kb = CudaBatch([copy.deepcopy(settled), copy.deepcopy(pair)], [drum, drum])
force = kb.force_pass()
np.save(d / "force.npy", force)
kb.integrate_pass(force)
save("k_settled", kb.state(0))
save("k_pair", kb.state(1))
# runs: the settled drum alone, in two blocks; again with another launch shape; the pair alone; both batched
a = CudaBatch([copy.deepcopy(settled)], [drum])
a.advance(100)
save("a100", a.state(0))
a.advance(int(sys.argv[4]) - 100)
save("a_end", a.state(0))
a3 = CudaBatch([copy.deepcopy(settled)], [drum], block=3)
a3.advance(100)
save("a3_100", a3.state(0))
b = CudaBatch([copy.deepcopy(pair)], [drum])
b.advance(100)
save("b100", b.state(0))
ab = CudaBatch([copy.deepcopy(settled), copy.deepcopy(pair)], [drum, drum])
ab.advance(100)
save("ab_a100", ab.state(0))
save("ab_b100", ab.state(1))
# the benchmark's measurement (benchmarks/dem_gpu.py) on a few steps
import json
from benchmarks.dem_gpu import measure
(d / "bench.json").write_text(json.dumps(measure(CudaBatch([copy.deepcopy(settled)], [drum]), 3, 2)))
# a cpu run's checkpoint (step 60) finished on cuda; a cuda run stopped as if killed after step 75
from rotdisp.dem.simulate import simulate
p_run = DEMParams(**eval(sys.argv[6]))
kw = dict(backend="cuda", checkpoint_interval=3e-4, progress=False)
assert simulate(p_run, d / "cpu2cuda.nc", resume=True, **kw)
assert simulate(p_run, d / "cuda2cpu.nc", stop_after=75, **kw) is None
# end to end: two single `rotdisp dem --backend cuda` runs and one `rotdisp dem-batch` of both
opts = sys.argv[5]
for k in (1, 2):
    single = ["dem", "--backend", "cuda", "--no-progress", *opts.format(seed=k).split()]
    assert main([*single, "-o", str(d / f"s{k}.nc")]) == 0
runs = [f"{opts.format(seed=k)} -o {d / f'b{k}.nc'}" for k in (1, 2)]
assert main(["dem-batch", "--no-progress", "--run", runs[0], "--run", runs[1]]) == 0
print("done")
"""


def load(path):
    return ckpt.load(path)[0]


@pytest.fixture(scope="module")
def settled(tmp_path_factory, one_thread_module):
    """The settled drum (CPU, 6000 steps) and the overlapping pair, as CPU checkpoint files."""
    d = tmp_path_factory.mktemp("cuda")
    pos, diam = insert_bed(P, np.random.default_rng(P.seed))
    st = make_state(pos, diam, P.rho)
    advance(st, drum_of(P, step_rot=STEP_ROT), SETTLE_STEPS)
    assert (st.phist != 0).any(-1).sum() >= 5 and (st.whist != 0).any(-1).sum() >= 3 and (st.rid >= 0).sum() >= 3
    pair = make_state(
        [[0.0, 0.0, 0.006], [0.0024, 0.0015, 0.0065]],
        [3e-3, 2.9e-3],
        P.rho,
        vel=[[0.01, -0.02, 0.03], [-0.01, 0.0, 0.01]],
        omg=[[5.0, -3.0, 1.0], [0.0, 2.0, -7.0]],
    )
    pair.step = SETTLE_STEPS
    rebuild_now(pair, drum_of(P, step_rot=STEP_ROT))
    meta = {"params": {}, "frames": 0, "figures": ckpt.BedSums()}
    ckpt.save(d / "settled.npz", st, meta)
    ckpt.save(d / "pair.npz", pair, meta)
    # the end-to-end runs: the cpu reference, and a cpu run stopped as if killed for the child to finish on cuda
    simulate(P_RUN, d / "ref.nc", checkpoint_interval=CKPT_S, progress=False)
    assert simulate(P_RUN, d / "cpu2cuda.nc", checkpoint_interval=CKPT_S, progress=False, stop_after=KILL_AT) is None
    return d


@pytest.fixture(scope="module")
def sim(settled):
    """The child's results (module docstring): a folder of checkpoints, forces and trajectories."""
    kw = {f: getattr(P, f) for f in ("radius", "length", "n_particles", "n_rougheners", "rps", "settle", "seed")}
    kw.update(warmup=0.0, duration=0.0)
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", NUMBA_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    res = subprocess.run(
        [sys.executable, "-c", CHILD, str(settled), repr(kw), str(STEP_ROT), str(RUN_STEPS), RUN_OPTIONS, P_RUN_KW],
        env=env,
        capture_output=True,
        text=True,
        cwd=settled,
    )
    assert res.returncode == 0 and res.stdout.strip().endswith("done"), res.stderr[-3000:]
    return settled


def cpu_forces(state, drum):
    """Forces and torques (N, 6) of the CPU force loop at the state's step (one chunk: rows = particles)."""
    s = state.kernel_arrays()
    n = state.n
    win = new_windows(n, n)
    buf = np.zeros((windows(s.nbr, s.nn, win), 6))
    omega, phase = wall_motion(drum.wall, state.step, drum.dt)
    base_cos, base_sin = line_angles(drum.wall.n_r, 0.0)
    compute_forces(s, drum, win, buf, np.empty((1, 12)), omega, phase, base_cos, base_sin)
    f = buf[win.woff[0] : win.woff[0] + n].copy()
    tail = np.arange(win.tlo[0], n)
    f[tail] += buf[win.toff[0] + tail - win.tlo[0]]
    return f


def test_force_kernel_matches_the_cpu_force_loop(settled, sim):
    """One force pass (pairs, smooth wall, rougheners) of the settled drum and of the pair, to 1e-9 of the
    largest force; the pair's forces are equal and opposite to the last bit (one evaluation per pair)."""
    drum = drum_of(P, step_rot=STEP_ROT)
    gpu = np.load(sim / "force.npy")
    st = load(settled / "settled.npz")
    cpu = np.vstack([cpu_forces(st, drum), cpu_forces(load(settled / "pair.npz"), drum)])
    n = st.n
    for rows in (slice(0, n), slice(n, n + 2)):
        scale = np.abs(cpu[rows]).max(axis=0)
        assert (scale[:3] > 0).all() and (scale[3:] > 0).all()  # forces and torques really act
        assert np.all(np.abs(gpu[rows] - cpu[rows]) <= 1e-9 * scale), (gpu[rows] - cpu[rows]) / scale
    assert np.array_equal(gpu[n, :3], -gpu[n + 1, :3])


def test_integrate_kernel_matches_the_cpu_update(settled, sim):
    """One AB3 update with the GPU's forces against advance_particle of the CPU kernel, to 1e-15 relative."""
    drum = drum_of(P, step_rot=STEP_ROT)
    force = np.load(sim / "force.npy")
    for name, first in (("settled", 0), ("pair", load(settled / "settled.npz").n)):
        s = load(settled / f"{name}.npz")
        coeffs = ab_coefficients(min(s.step + 1, 3))
        k = s.kernel_arrays()
        for i in range(s.n):
            f = tuple(force[first + i])
            advance_particle(
                k.pos, k.vel, k.omg, k.hv, k.ha, k.hal, k.image, i, f, k.inv_mass[i], k.inv_inertia[i],
                drum.gravity, coeffs, drum.dt, drum.wall.length,
            )  # fmt: skip
        g = load(sim / f"k_{name}.npz")
        for a in ("pos", "vel", "omg", "hv", "ha", "hal"):
            ref = getattr(s, a)
            assert np.allclose(getattr(g, a), ref, rtol=1e-15, atol=1e-15 * np.abs(ref).max()), a
        assert np.array_equal(g.image, s.image) and g.step == s.step + 1


def close_states(a, b, what):
    """Same particles, steps and contacts; positions, velocities, spins within the module's tolerances."""
    assert a.step == b.step, what
    for name, tol in (("pos", TOL_X), ("vel", TOL_V), ("omg", TOL_W)):
        diff = np.abs(a.by_id(getattr(a, name)) - b.by_id(getattr(b, name))).max()
        assert diff <= tol, (what, name, diff)
    assert np.array_equal(a.by_id(a.image), b.by_id(b.image)), what


def test_short_run_agrees_with_the_cpu_backend_and_moves_between_backends(settled, sim):
    """The CPU's checkpoint continued on the GPU for 200 steps agrees with the CPU's own continuation;
    the GPU's checkpoint continued on the CPU for 100 more agrees with 300 CPU steps."""
    drum = drum_of(P, step_rot=STEP_ROT)
    cpu = load(settled / "settled.npz")
    advance(cpu, drum, RUN_STEPS)
    gpu = load(sim / "a_end.npz")
    close_states(gpu, cpu, "cuda from a cpu checkpoint")
    assert gpu.n_builds >= cpu.n_builds > load(settled / "settled.npz").n_builds  # lists were rebuilt
    assert (gpu.rid >= 0).sum() >= 1 and (gpu.phist != 0).any(-1).sum() >= 1  # contacts of both kinds
    back = gpu
    advance(back, drum, 100)
    advance(cpu, drum, 100)
    close_states(back, cpu, "cpu from a cuda checkpoint")


def same_state(a, b):
    return (
        a.step == b.step
        and a.n_builds == b.n_builds
        and all(np.array_equal(getattr(a, k), getattr(b, k)) for k in STATE)
    )


def test_runs_are_bitwise_reproducible_for_any_launch_shape(sim):
    """Two runs of 100 steps, with one thread and with blocks of three threads, give the same bits, the
    neighbour list and its spring histories included."""
    a, b = load(sim / "a100.npz"), load(sim / "a3_100.npz")
    assert same_state(a, b)
    assert np.array_equal(a.nbr, b.nbr) and np.array_equal(a.nn, b.nn) and np.array_equal(a.phist, b.phist)


def test_a_batch_of_two_drums_equals_the_two_single_runs(sim):
    """Drums batched in one launch give bitwise the single runs (per-drum lists, rebuilds and schedules)."""
    assert same_state(load(sim / "ab_a100.npz"), load(sim / "a100.npz"))
    assert same_state(load(sim / "ab_b100.npz"), load(sim / "b100.npz"))
    assert not np.array_equal(load(sim / "b100.npz").pos, load(sim / "pair.npz").pos)  # the drums did move


def test_dem_batch_writes_each_drums_trajectory_as_the_single_runs_do(sim):
    """`rotdisp dem-batch` of two drums writes two trajectories with the data of the two single
    `rotdisp dem --backend cuda` runs, bit for bit, and records the backend."""
    import xarray as xr

    for k in (1, 2):
        with xr.open_dataset(sim / f"s{k}.nc") as single, xr.open_dataset(sim / f"b{k}.nc") as batched:
            assert single.sizes["time"] == 3 and batched.attrs["backend"] == single.attrs["backend"] == "cuda"
            for name in single.data_vars:
                assert np.array_equal(single[name].values, batched[name].values), name
    with xr.open_dataset(sim / "s1.nc") as one, xr.open_dataset(sim / "s2.nc") as two:
        assert not np.array_equal(one["x"].values, two["x"].values)  # two seeds: two beds


def test_runs_move_between_backends_through_their_checkpoints(sim):
    """A `simulate` run killed on the CPU and resumed on cuda, one killed on cuda and resumed on the CPU, and a
    whole cuda run (rotdisp dem --backend cuda, seed 1) write the CPU run's trajectory to within TOL_X (its
    float32 positions: the same numbers but for the last bit); every file says which backend finished it."""
    import xarray as xr

    assert simulate(P_RUN, sim / "cuda2cpu.nc", resume=True, checkpoint_interval=CKPT_S, progress=False)
    with xr.open_dataset(sim / "ref.nc") as ref:
        assert ref.attrs["backend"] == "cpu" and ref.sizes == {"time": 3, "particle": 20}
        for name, backend in (("cpu2cuda", "cuda"), ("cuda2cpu", "cpu"), ("s1", "cuda")):
            with xr.open_dataset(sim / f"{name}.nc") as other:
                assert other.attrs["backend"] == backend, name
                for v in ("x", "y", "z"):
                    tol = TOL_X + 2 * np.spacing(np.abs(ref[v].values))
                    assert np.all(np.abs(other[v].values.astype(float) - ref[v].values) <= tol), (name, v)
                assert not (sim / f"{name}.nc.ckpt.npz").exists()


def test_the_cuda_backend_without_a_device_is_a_one_line_error(tmp_path):
    """Without a CUDA device (and without the simulator) `--backend cuda` is refused before any work, and
    so is the GPU benchmark."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    for cmd in (["dem", "--backend", "cuda", "-o", "x.nc"], ["dem-batch", "--run", "-o x.nc"]):
        res = subprocess.run(
            [sys.executable, "-m", "rotdisp", *cmd], env=env, cwd=tmp_path, capture_output=True, text=True
        )
        assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
        assert "backend = 'cuda'" in res.stderr and "--backend cpu" in res.stderr
        assert list(tmp_path.iterdir()) == []
    res = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "dem_gpu.py")], env=env, cwd=tmp_path, capture_output=True, text=True
    )
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "no CUDA device" in res.stderr, res.stderr


def test_the_benchmark_times_every_kernel(sim):
    """benchmarks/dem_gpu.py's measurement, run on the simulator for a few steps: a throughput and the
    time per step of each of the eight kernels (their figures on a GPU await a device: docs/gpu.md)."""
    res = json.loads((sim / "bench.json").read_text())
    assert res["particles"] == P.n_particles and res["particle_steps_per_s"] > 0
    kernels = {"k_check", "k_bin", "k_gather", "k_commit", "k_reset", "k_lines", "k_forces", "k_integrate"}
    assert set(res["kernel_us_per_step"]) == kernels and all(v > 0 for v in res["kernel_us_per_step"].values())


def test_full_and_half_lists_convert_both_ways():
    """A half list in renumbered row order (pairs listed in either particle's row) becomes full rows sorted
    by neighbour with each pair's history in the lower index's orientation, and back: the same pairs
    and springs (of i relative to j = -(of j relative to i))."""
    rng = np.random.default_rng(3)
    n, cap = 30, 6
    pairs = {tuple(sorted(rng.choice(n, 2, replace=False).tolist())) for _ in range(60)}
    nbr, nn, phist = np.zeros((n, cap), np.int32), np.zeros(n, np.int32), np.zeros((n, cap, 3))
    spring = {}
    for i, j in sorted(pairs):
        row, other = (i, j) if rng.random() < 0.5 and nn[i] < cap else (j, i)
        if nn[row] >= cap:
            continue
        h = rng.normal(size=3)
        nbr[row, nn[row]], phist[row, nn[row]] = other, h
        nn[row] += 1
        spring[(row, other)] = h
    fnbr, fnn, fh, need = full_list(nbr, nn, phist, 2 * cap + 10)
    assert need == fnn.max() and fnn.sum() == 2 * len(spring)
    for i in range(n):
        row = fnbr[i, : fnn[i]]
        assert np.all(np.diff(row) > 0)
        for k, j in enumerate(row):
            h = spring[(i, j)] if (i, j) in spring else -spring[(j, i)]
            assert np.array_equal(fh[i, k], h if i < j else -h)
    assert full_list(nbr, nn, phist, need - 1)[0] is None
    hnbr, hnn, hh = half_list(fnbr, fnn, fh, 2)
    back = {(i, int(hnbr[i, k])): hh[i, k] for i in range(n) for k in range(hnn[i])}
    assert len(back) == len(spring) and all(i < j for i, j in back)
    for (i, j), h in spring.items():
        lo, hi = min(i, j), max(i, j)
        assert np.array_equal(back[(lo, hi)], h if i == lo else -h)


PTX = """
import types
import numba.cuda.dispatcher as dispatcher

# no GPU here: give the device functions' compilation a compute capability (an H100's)
dispatcher.get_current_device = lambda: types.SimpleNamespace(compute_capability=(9, 0))
from numba import cuda, float64 as f8, int32 as i4, int64 as i8
from rotdisp.dem import gpu_kernels as g

A1, A2, A3 = (lambda t: t[::1]), (lambda t: t[:, ::1]), (lambda t: t[:, :, ::1])
SIGNATURES = {
    "k_check": (A2(f8), A1(i8), A2(f8), A1(i4), A2(f8), A1(i4), A1(i4)),
    "k_bin": (A2(f8), A1(i4), A2(f8), A2(i8), A1(i4), A1(i4), A2(i4), A1(i4)),
    "k_gather": (A2(f8), A1(f8), A1(i4), A2(f8), A2(i8), A1(i4), A1(i4), A2(i4), A2(i4), A1(i4), A3(f8),
                 A2(i4), A1(i4), A3(f8), A1(i4)),
    "k_commit": (A2(f8), A1(i8), A1(i4), A2(f8), A2(i8), A1(i4), A1(i4), A2(i4), A1(i4), A3(f8), A2(i4), A1(i4),
                 A3(f8), A2(f8), A1(i8)),
    "k_reset": (A1(i4),),
    "k_lines": (A2(f8), A2(i8), A1(i4), A1(i8), i8, A2(f8), A2(f8), A2(f8), A2(f8), A2(f8)),
    "k_forces": (A2(f8), A2(f8), A2(f8), A1(f8), A1(f8), A1(i4), A2(f8), A2(i8), A1(i4), A2(i4), A1(i4), A3(f8),
                 A2(f8), A2(i8), A3(f8), A2(f8), A2(f8), A2(f8), A2(f8)),
    "k_integrate": (A2(f8), A2(f8), A2(f8), A3(f8), A3(f8), A3(f8), A1(i8), A2(f8), A1(f8), A1(f8), A1(i4),
                    A2(f8), A1(i4), A1(i8), i8, A2(f8), A1(i4)),
}
kernels = sorted(k for k in dir(g) if k.startswith("k_"))
assert kernels == sorted(SIGNATURES), kernels
for name, sig in SIGNATURES.items():
    ptx, _ = cuda.compile_ptx(getattr(g, name).py_func, sig, cc=(9, 0))
    assert ".entry" in ptx and "fma.rn.f64" in ptx or name in ("k_bin", "k_reset"), name
    print(name)
"""


def test_every_kernel_compiles_to_ptx_for_a_gpu():
    """The simulator runs the kernels as Python, so it cannot catch what the CUDA compiler refuses: every
    kernel (with its device functions, the CPU kernels' own) is compiled here to PTX for sm_90, through
    NVVM as on a GPU machine (the `gpu` extra's toolkit; no device needed)."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(PTX)], env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    assert len(res.stdout.split()) == 8
