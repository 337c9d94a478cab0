"""The DEM gives bitwise the same trajectory and state for any number of numba threads;
the chunk windows of the force loop cover every write.

numba's thread pool is sized once, by NUMBA_NUM_THREADS at start-up (default: the core
count), and ``numba.set_num_threads`` may then use any number up to it. So one child
process with a pool of 8 runs the same drum with 1, 2, 3 and 8 threads (8 threads on 2
cores is oversubscribed, which is fine). The run: 553 spheres with rougheners
(R = 3 cm, L = 21 mm) settling for 1500 steps and then rotating at 0.5 rev/s, 4000 steps
in all, so pairs, the smooth wall, rougheners, neighbour-list rebuilds and renumbering
all take part; with work chunks of 64 particles (``drum_of(..., chunk=64)``) it has 8
chunks, enough to keep 8 threads busy. For each thread count the child prints a SHA-256 over every state array; all must
agree. The child waits passively at OpenMP barriers (OMP_WAIT_POLICY=PASSIVE): spinning
threads on busy cores would take minutes, and the policy cannot change results.
"""

import os
import subprocess
import sys

import numpy as np

from rotdisp.dem.forces import MAX_CHUNKS, chunk_bounds, new_windows, windows
from rotdisp.dem.neighbour import build

RUN = """
import hashlib
import sys

import numba
import numpy as np

from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance
from rotdisp.dem.insert import insert_bed
from rotdisp.dem.params import DEMParams
from rotdisp.dem.state import make_state

p = DEMParams(radius=0.03, length=0.021, rps=0.5, settle=0.015, warmup=0.0, duration=0.0, seed=2)
for threads in map(int, sys.argv[1:]):
    numba.set_num_threads(threads)
    pos, diam = insert_bed(p, np.random.default_rng(p.seed))
    st = make_state(pos, diam, p.rho)
    advance(st, drum_of(p, step_rot=1500, chunk=64), 4000)
    h = hashlib.sha256()
    for name, a in sorted(st.arrays().items()):
        h.update(name.encode())
        h.update(np.ascontiguousarray(a).tobytes())
    print(numba.get_num_threads(), st.n, st.step, st.n_builds, int((st.rid >= 0).sum()), h.hexdigest())
"""

THREADS = (1, 2, 3, 8)


def test_state_is_bitwise_independent_of_the_thread_count():
    env = dict(os.environ, NUMBA_NUM_THREADS=str(max(THREADS)), OMP_WAIT_POLICY="PASSIVE")
    res = subprocess.run(
        [sys.executable, "-c", RUN, *map(str, THREADS)], env=env, check=True, capture_output=True, text=True
    )
    lines = [line.split() for line in res.stdout.splitlines()]
    assert [int(line[0]) for line in lines] == list(THREADS)  # each run really used that many threads
    for _t, n, step, builds, rough, _ in lines:
        assert int(n) == 553 and int(step) == 4000
        assert int(builds) > 20 and int(rough) > 0  # renumbered at least once; roughener contacts present
    digests = {int(line[0]): line[-1] for line in lines}
    assert len(set(digests.values())) == 1, digests


def _check_windows(nbr, nn, w, rows):
    """Every row a chunk writes lies in its windows, windows tile the buffer, and the
    integrator's walk (near windows cfirst[c] .. c, then the listed tails) reads every
    buffer row exactly once, each at the particle whose row it is."""
    lo, n = w.lo, w.lo[-1]
    nch = len(lo) - 1
    slots = {}  # buffer row -> particle, from the windows' layout
    for c in range(nch):
        near = range(lo[c], w.wend[c])
        tail = range(w.tlo[c], n)
        assert w.woff[c] == len(slots)
        slots.update({w.woff[c] + k: j for k, j in enumerate(near)})
        assert w.toff[c] == len(slots)
        slots.update({w.toff[c] + k: j for k, j in enumerate(tail)})
        for i in range(lo[c], lo[c + 1]):
            assert i in near
            for j in nbr[i, : nn[i]]:
                assert (j in near) != (j in tail)  # one window holds it
        listed = [b for b in w.tails if b >= 0]
        assert listed == [b for b in range(nch) if w.tlo[b] < n] and list(w.tails[len(listed) :]) == [-1] * (
            nch - len(listed)
        )
    assert rows == len(slots)
    read = []
    for c in range(nch):
        for i in range(lo[c], lo[c + 1]):
            mine = [w.woff[b] - lo[b] + i for b in range(w.cfirst[c], c + 1) if i < w.wend[b]]
            mine += [w.toff[b] - w.tlo[b] + i for b in w.tails if 0 <= b <= c and i >= w.tlo[b]]
            assert [slots[r] for r in mine] == [i] * len(mine)
            read += mine
    assert sorted(read) == list(range(rows))


def test_chunk_windows_cover_every_write_and_the_integrator_reads_each_row_once():
    """chunk_bounds splits N into max(1, min(MAX_CHUNKS, N // chunk)) contiguous chunks. For a half
    list of random spheres in random order (wide, non-monotone windows) and in axial order
    (narrow windows, the pairs across the periodic seam in tail windows), the windows hold
    every row a chunk writes and the integrator reads each buffer row once (_check_windows)."""
    assert chunk_bounds(100, 1536).tolist() == [0, 100]
    assert chunk_bounds(3072, 1536).tolist() == [0, 1536, 3072]
    assert len(chunk_bounds(10**7, 1536)) == MAX_CHUNKS + 1
    rng = np.random.default_rng(4)
    n, length = 500, 0.024
    pos = np.c_[rng.uniform(-0.006, 0.006, (n, 2)), rng.uniform(0.0, length, n)]
    radius = rng.uniform(1.425e-3, 1.575e-3, n)
    for order in ("random", "axial"):
        if order == "axial":
            pos = pos[np.argsort(pos[:, 2])]
        nbr = np.zeros((n, 64), np.int32)
        nn = np.zeros(n, np.int32)
        assert build(pos, radius, 3e-4, length, nbr, nn) <= 64
        w = new_windows(n, 60)
        rows = windows(nbr, nn, w)
        assert len(w.lo) - 1 == 8
        _check_windows(nbr, nn, w, rows)
        if order == "axial":
            assert (w.tails >= 0).sum() >= 1 and w.tlo[0] > n // 2  # the seam's pairs: chunk 0's tail
            assert rows < 2 * n  # narrow near windows, short tails (random order: about N per chunk)
    # non-monotone near windows: chunk 0 reaches chunk 3 over chunks 1 and 2 (j = 3 < split = 4)
    nbr = np.zeros((8, 2), np.int32)
    nbr[0, 0] = 3
    nbr[0, 1] = 7  # >= split: chunk 0's tail
    nn = np.array([2, 0, 0, 0, 0, 0, 0, 0], np.int32)
    w = new_windows(8, 2)
    rows = windows(nbr, nn, w)
    assert w.wend.tolist() == [4, 4, 6, 8] and w.tlo.tolist() == [7, 8, 8, 8] and w.tails.tolist() == [0, -1, -1, -1]
    assert w.cfirst.tolist() == [0, 0, 2, 3] and rows == 4 + 1 + 2 + 2 + 2
    _check_windows(nbr, nn, w, rows)
