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

from rotdisp.dem.forces import MAX_CHUNKS, chunk_bounds, windows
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
    res = subprocess.run([sys.executable, "-c", RUN, *map(str, THREADS)], env=env, check=True,
                         capture_output=True, text=True)
    lines = [line.split() for line in res.stdout.splitlines()]
    assert [int(line[0]) for line in lines] == list(THREADS)  # each run really used that many threads
    for t, n, step, builds, rough, _ in lines:
        assert int(n) == 553 and int(step) == 4000
        assert int(builds) > 20 and int(rough) > 0  # renumbered at least once; roughener contacts present
    digests = {int(line[0]): line[-1] for line in lines}
    assert len(set(digests.values())) == 1, digests


def test_chunk_windows_cover_every_write_and_the_integrator_visits_each_once():
    """chunk_bounds splits N into max(1, min(MAX_CHUNKS, N // chunk)) contiguous chunks; for a
    half list of random spheres (scattered indices: wide windows), chunk c's window
    [lo_c, wend_c) holds its particles and all their partners, windows are laid out without
    overlap, and the chunks cfirst[c] .. c that the integrator looks at for c's particles
    start at the first one whose window reaches into chunk c (windows need not be monotone)."""
    assert chunk_bounds(100, 1536).tolist() == [0, 100]
    assert chunk_bounds(3072, 1536).tolist() == [0, 1536, 3072]
    assert len(chunk_bounds(10**7, 1536)) == MAX_CHUNKS + 1
    rng = np.random.default_rng(4)
    n = 500
    pos = np.c_[rng.uniform(-0.01, 0.01, (n, 2)), rng.uniform(0.0, 0.012, n)]
    radius = rng.uniform(1.425e-3, 1.575e-3, n)
    nbr = np.zeros((n, 64), np.int32)
    nn = np.zeros(n, np.int32)
    assert build(pos, radius, 3e-4, 0.012, nbr, nn) <= 64
    lo = chunk_bounds(n, 60)
    nch = len(lo) - 1
    wend, woff, cfirst = (np.empty(nch, np.int64) for _ in range(3))
    rows = windows(nbr, nn, lo, wend, woff, cfirst)
    assert nch == 8 and rows == woff[-1] + wend[-1] - lo[-2]
    for c in range(nch):
        written = {j for i in range(lo[c], lo[c + 1]) for j in [i, *nbr[i, :nn[i]]]}
        assert lo[c] <= min(written) and max(written) < wend[c] <= n
        reaching = [b for b in range(c + 1) if wend[b] > lo[c]]
        assert cfirst[c] == reaching[0]  # the integrator looks at chunks cfirst[c] .. c
    assert (np.diff(woff) == (wend - lo[:-1])[:-1]).all()
    # non-monotone windows: chunk 0 reaches chunk 3 over chunks 1 and 2, which stay inside their own
    nbr = np.zeros((8, 2), np.int32)
    nbr[0, 0] = 7
    nn = np.array([1, 0, 0, 0, 0, 0, 0, 0], np.int32)
    lo = chunk_bounds(8, 2)
    wend, woff, cfirst = (np.empty(4, np.int64) for _ in range(3))
    assert windows(nbr, nn, lo, wend, woff, cfirst) == 8 + 2 + 2 + 2
    assert wend.tolist() == [8, 4, 6, 8] and woff.tolist() == [0, 8, 10, 12] and cfirst.tolist() == [0, 0, 0, 0]
