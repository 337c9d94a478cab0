"""Where a DEM step's time goes: ns per particle-step by kernel and phase, on flowing beds.

    python benchmarks/dem_profile.py                       # the four beds of dem_beds.BEDS
    python benchmarks/dem_profile.py --beds f0.5_L0.012 --steps 20000

For each prepared bed (:mod:`benchmarks.dem_beds`: Table 1's drum at a fill and cell
length, rolling) the step loop is first run ``--warm`` steps (springs and lists form),
then timed twice from copies of the same state:

- ``loop``: the compiled loop (:func:`rotdisp.dem.engine.advance`) over ``--steps`` steps,
  the figure a run sees;
- phases: the same steps driven from Python one kernel call at a time (the engine's own
  kernels, in the engine's order), each call timed: ``forces`` (pair, wall and roughener
  contacts, one fused kernel), ``integrate`` (force-window sums and AB3), ``rebuild``
  (neighbour-list builds with the history transfer, renumbering, window layout), and
  ``python`` (the rest of the Python-driven loop: call overheads, which ``loop`` does not
  pay). The ``forces`` kernel is then split by timing it on copies with the walls out of
  reach (``pairs``) and with an empty pair list (``walls``); ``pairs + walls`` exceeds
  ``forces`` by one particle loop.

Also printed: steps per list build, the mean half-list row, contacts per particle
(pair, wall, roughener) and listed pairs per touching pair, at the end of the timing.
Threads: ``--threads`` (default 1: the goal is throughput per core). On a shared machine
compare only figures of one run.
"""

from __future__ import annotations

import argparse
import copy
import os
import time

import numpy as np

try:
    from benchmarks.dem_beds import BEDS, load_bed, state_from_bed
except ImportError:  # run as a script from benchmarks/
    from dem_beds import BEDS, load_bed, state_from_bed


def _phases(st, drum, nsteps):
    """Python-driven copy of :func:`rotdisp.dem.engine.run_block`, each kernel call timed [s]."""
    from rotdisp.dem import engine
    from rotdisp.dem.forces import SCRATCH, compute_forces, new_windows, windows
    from rotdisp.dem.integrate import integrate, max_displacement
    from rotdisp.dem.neighbour import spatial_order
    from rotdisp.dem.state import renumber
    from rotdisp.dem.walls import line_angles, wall_motion

    t = dict(forces=0.0, integrate=0.0, rebuild=0.0)
    clock = time.perf_counter
    start = clock()
    cyl = drum.wall
    bc, bs = line_angles(cyl.n_r, 0.0)
    s = st.kernel_arrays()
    win = new_windows(st.n, drum.chunk)
    scratch = np.empty((win.lo.shape[0] - 1, SCRATCH))
    buf = np.zeros((engine._buffer_rows(windows(s.nbr, s.nn, win)), 6))
    moved = max_displacement(s.pos, s.image, s.ref, cyl.length)
    for q in range(nsteps):
        step = st.step + q
        if moved > drum.skin:
            a = clock()
            if st.n_builds % engine.SORT_EVERY == 0:
                renumber(spatial_order(s.pos, cyl.length, 2.0 * s.radius.max() + drum.skin), s)
            need = engine._rebuild(s.pos, s.radius, s.image, drum.skin, cyl.length, s.nbr, s.nn, s.phist, s.ref)
            if need > s.nbr.shape[1]:
                raise RuntimeError("neighbour rows overflowed during the profile: raise --warm")
            st.n_builds += 1
            rows = windows(s.nbr, s.nn, win)
            if rows > buf.shape[0]:
                buf = np.zeros((engine._buffer_rows(rows), 6))
            t["rebuild"] += clock() - a
        omega, phase = wall_motion(cyl, step, drum.dt)
        a = clock()
        compute_forces(s, drum, win, buf, scratch, omega, phase, bc, bs)
        b = clock()
        moved = integrate(s, drum, win, buf, min(step + 1, 3))
        c = clock()
        t["forces"] += b - a
        t["integrate"] += c - b
    st.step += nsteps
    t["python"] = clock() - start - sum(t.values())
    return t, (win, buf, scratch, bc, bs)


def _split_forces(st, drum, work, calls):
    """Seconds of ``calls`` force evaluations with walls out of reach (pairs) and with no pairs (walls)."""
    from rotdisp.dem.forces import compute_forces
    from rotdisp.dem.walls import wall_motion

    win, buf, scratch, bc, bs = work
    omega, phase = wall_motion(drum.wall, st.step, drum.dt)
    out = {}
    for name in ("pairs", "walls"):
        s2 = copy.deepcopy(st).kernel_arrays()
        if name == "walls":  # no pairs
            s2 = s2._replace(nn=np.zeros_like(s2.nn))
        # the walls out of reach (radius x 10) for the pairs alone
        drum2 = drum._replace(wall=drum.wall._replace(radius=10.0 * drum.wall.radius)) if name == "pairs" else drum
        total = 0.0
        for _ in range(calls):
            buf[:] = 0.0
            a = time.perf_counter()
            compute_forces(s2, drum2, win, buf, scratch, omega, phase, bc, bs)
            total += time.perf_counter() - a
        out[name] = total
    buf[:] = 0.0
    return out


def contact_counts(st, length, wall_radius):
    """(pair contacts, wall contacts, roughener contacts) per particle and listed pairs per pair contact."""
    i = np.repeat(np.arange(st.n), st.nn)
    j = np.concatenate([st.nbr[k, : st.nn[k]] for k in range(st.n)]).astype(np.int64)
    d = st.pos[j] - st.pos[i]
    d[:, 2] -= length * np.round(d[:, 2] / length)
    touching = int((np.einsum("ij,ij->i", d, d) < (0.5 * (st.diameter[i] + st.diameter[j])) ** 2).sum())
    r = np.hypot(st.pos[:, 0], st.pos[:, 1])
    wall = int((r + 0.5 * st.diameter > wall_radius).sum())
    rough = int((st.rid >= 0).sum())
    return 2.0 * touching / st.n, wall / st.n, rough / st.n, i.size / max(touching, 1)


def profile(name, steps, warm, calls):
    from rotdisp.dem.drum import drum_of
    from rotdisp.dem.engine import advance

    st, p = state_from_bed(load_bed(name))
    drum = drum_of(p)
    advance(st, drum, warm)
    st0 = copy.deepcopy(st)
    a = time.perf_counter()
    advance(st, drum, steps)
    loop = time.perf_counter() - a
    builds = st.n_builds - st0.n_builds
    st = copy.deepcopy(st0)
    t, work = _phases(st, drum, steps)
    split = _split_forces(st, drum, work, calls)
    cp, cw, cr, per = contact_counts(st, p.length, p.radius)
    ns = 1e9 / (st.n * steps)
    cns = 1e9 / (st.n * calls)
    return dict(
        name=name,
        n=st.n,
        loop=loop * ns,
        **{k: v * ns for k, v in t.items()},
        pairs=split["pairs"] * cns,
        walls=split["walls"] * cns,
        interval=steps / max(builds, 1),
        row=float(st.nn.mean()),
        cp=cp,
        cw=cw,
        cr=cr,
        per=per,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--beds", nargs="+", default=list(BEDS), choices=list(BEDS), help="prepared beds to profile")
    ap.add_argument("--steps", type=int, default=10000, help="timed steps per bed [1]")
    ap.add_argument("--warm", type=int, default=2000, help="steps before timing (springs, lists, compilation) [1]")
    ap.add_argument("--calls", type=int, default=500, help="force evaluations of each split timing [1]")
    ap.add_argument("--threads", type=int, default=1, help="numba threads [1]")
    args = ap.parse_args()

    import numba

    numba.set_num_threads(args.threads)
    print(
        f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()}, {args.steps} steps per bed; "
        "times in ns per particle-step"
    )
    cols = ("loop", "forces", "pairs", "walls", "integrate", "rebuild", "python")
    print(
        f"{'bed':<14}{'N':>6} "
        + "".join(f"{c:>10}" for c in cols)
        + f"{'steps/build':>12}{'row':>6}{'c_pair':>7}{'c_wall':>7}{'c_rough':>8}{'listed/c':>9}"
    )
    for name in args.beds:
        r = profile(name, args.steps, args.warm, args.calls)
        print(
            f"{name:<14}{r['n']:>6} "
            + "".join(f"{r[c]:>10.1f}" for c in cols)
            + f"{r['interval']:>12.1f}{r['row']:>6.2f}{r['cp']:>7.2f}{r['cw']:>7.3f}{r['cr']:>8.3f}"
            + f"{r['per']:>9.2f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
