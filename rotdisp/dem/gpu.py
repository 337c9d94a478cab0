"""The DEM on a GPU (``rotdisp dem --backend cuda``): a batch of drums resident on the device.

:class:`CudaBatch` holds B independent drums (sweep points: fills, betas, seeds, L) on one GPU,
their particles concatenated, and advances them together, one launch of each kernel of
:mod:`rotdisp.dem.gpu_kernels` per step for the whole batch (one paper-scale drum fills a small
part of a large GPU). The physics is the CPU engine's (:mod:`rotdisp.dem.engine`), compiled from
the same functions; float64 throughout. One step of the batch: (1) the drums whose particles moved
more than skin/2 since their last build rebuild their full neighbour list from a cell list, spring
histories carried over; (2) the wall's motion and roughener lines; (3) forces and torques,
gathered per particle in a fixed order (no float atomics); (4) the AB3 update with the periodic
wrap, and the rebuild test for the next step.

Host transfers: the states go to the device once (when a :class:`CudaBatch` is made), frames come back
as positions, velocities and images (:meth:`CudaBatch.frame`), checkpoints as the whole state
(:meth:`CudaBatch.state`); per block of steps the host sends B step counters and flags and reads
two overflow flags. The state comes back as a :class:`~rotdisp.dem.state.DEMState` with the CPU
engine's half neighbour list (:func:`half_list`), so checkpoints are the CPU backend's files and a
run moves between backends in either direction (:func:`full_list` turns a half list, in any row
order, into the device's full sorted rows). The GPU never renumbers particles (the CPU engine's
cache-locality sort): row k stays particle pid[k].

Capacity: cells hold at most ``cell_cap`` particles and rows ``row_cap`` neighbours; a block that
overflows either is redone from a device copy of its start with 1.5 times the room, so results
never depend on the capacities.

Needs numba-cuda (the ``gpu`` extra) and a CUDA device, or numba-cuda's simulator
(``NUMBA_ENABLE_CUDASIM=1``, for tests: slow); :func:`unavailable` says what is missing.
"""

from __future__ import annotations

import functools
import inspect
import time

import numpy as np

from rotdisp.dem.drum import Drum
from rotdisp.dem.state import DEMState
from rotdisp.dem.walls import line_angles

#: threads per block on a GPU (one thread per particle); the simulator runs one thread (``block`` 1:
#: each simulated thread is a Python thread), the kernels' grid-stride loops doing the rest
BLOCK = 128
#: first capacity of a cell [particles] and of a neighbour row [neighbours]
CELL_CAP, ROW_CAP = 16, 32


def unavailable() -> str:
    """Why the cuda backend cannot run here ('' if it can): numba-cuda missing, or no CUDA device (and no
    simulator)."""
    try:
        from numba import cuda
    except ImportError as err:  # pragma: no cover - numba always has a cuda module
        return f"numba.cuda cannot be imported ({err})"
    try:
        import numba_cuda  # noqa: F401  (the maintained CUDA target: the `gpu` extra)
    except ImportError:
        return "numba-cuda is not installed (pip install 'rotdisp[gpu]')"
    try:
        if cuda.is_available():
            return ""
    except Exception as err:  # a broken driver: say so instead of a traceback
        return f"no usable CUDA device ({' '.join(str(err).split())[:200]})"
    return "no CUDA device found (and NUMBA_ENABLE_CUDASIM is not set for the simulator)"


def full_list(nbr: np.ndarray, nn: np.ndarray, phist: np.ndarray, cap: int) -> tuple[np.ndarray, ...]:
    """The device's full list from a half list (nbr, nn, phist as :class:`~rotdisp.dem.state.DEMState`
    holds them, rows in any order): rows (N, cap) int32 sorted by neighbour, counts (N,) int32 and the
    histories (N, cap, 3) [m] in the orientation of the pair's lower index; (None, None, None, need)
    if a row needs more than ``cap`` (need: the longest row)."""
    n = nn.shape[0]
    rows = np.repeat(np.arange(n), nn)
    cols = np.concatenate([nbr[i, : nn[i]] for i in range(n)]).astype(np.int64) if n else np.zeros(0, np.int64)
    h = np.concatenate([phist[i, : nn[i]] for i in range(n)]) if n else np.zeros((0, 3))
    h = np.where((rows < cols)[:, None], h, -h)  # the spring of the lower index relative to the higher
    a = np.concatenate([rows, cols])
    b = np.concatenate([cols, rows])
    hh = np.concatenate([h, h])
    order = np.lexsort((b, a))
    a, b, hh = a[order], b[order], hh[order]
    counts = np.bincount(a, minlength=n)
    need = int(counts.max()) if n else 0
    if need > cap:
        return None, None, None, need
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.arange(a.shape[0]) - start[a]
    fnbr = np.zeros((n, cap), np.int32)
    fh = np.zeros((n, cap, 3))
    fnbr[a, slot] = b
    fh[a, slot] = hh
    return fnbr, counts.astype(np.int32), fh, need


def half_list(fnbr: np.ndarray, fnn: np.ndarray, fhist: np.ndarray, cap: int) -> tuple[np.ndarray, ...]:
    """The CPU engine's half list from the device's full one: for each row i its neighbours j > i
    (ascending) and their histories (of i relative to j, the lower index's orientation); rows of
    width max(cap, longest row)."""
    n = fnn.shape[0]
    k = np.arange(fnbr.shape[1])[None, :]
    keep = (k < fnn[:, None]) & (fnbr > np.arange(n)[:, None])
    nn = keep.sum(axis=1).astype(np.int32)
    width = max(cap, int(nn.max()) if n else 0)
    rows, slots = np.nonzero(keep)
    start = np.concatenate([[0], np.cumsum(nn)[:-1]]) if n else np.zeros(0, np.int64)
    pos = np.arange(rows.shape[0]) - start[rows]
    nbr = np.zeros((n, width), np.int32)
    phist = np.zeros((n, width, 3))
    nbr[rows, pos] = fnbr[rows, slots]
    phist[rows, pos] = fhist[rows, slots]
    return nbr, nn, phist


@functools.cache
def parameters(kernel) -> tuple[str, ...]:
    """The names of ``kernel``'s parameters, in order (:meth:`CudaBatch.launch` binds them by name)."""
    return tuple(inspect.signature(kernel.py_func).parameters)


def grid_of(n: int, block: int, simulator: bool) -> tuple[int, int]:
    """(blocks, threads per block) of a kernel over ``n`` items: one thread per item in blocks of ``block``
    on a GPU; on the simulator one block of ``block`` threads (grid-stride loops)."""
    threads = max(1, min(block, n))
    return (1 if simulator else max(1, (n + threads - 1) // threads)), threads


class CudaBatch:
    """B drums on the device (module docstring): ``states`` their :class:`~rotdisp.dem.state.DEMState`
    (host copies, updated only by :meth:`frame` and :meth:`state`), ``drums`` their
    :class:`~rotdisp.dem.drum.Drum` records."""

    def __init__(
        self,
        states: list[DEMState],
        drums: list[Drum],
        cell_cap: int = CELL_CAP,
        row_cap: int = ROW_CAP,
        block: int | None = None,
    ):
        from numba import config, cuda

        from rotdisp.dem import gpu_kernels as gk

        self.cuda, self.gk = cuda, gk
        self.simulator = bool(config.ENABLE_CUDASIM)
        #: None, or a dict that collects each kernel's wall seconds (:meth:`launch`; slows the steps)
        self.timings: dict[str, float] | None = None
        self.block = int(block or (1 if self.simulator else BLOCK))
        self.states, self.drums = list(states), list(drums)
        nb = len(self.states)
        sizes = [s.n for s in self.states]
        self.first = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        par = np.zeros((nb, gk.NPAR))
        ipar = np.zeros((nb, gk.NIPAR), np.int64)
        ncell = 0
        nl = max([1] + [d.wall.n_r for d in self.drums])
        base_cos = np.zeros((nb, nl))
        base_sin = np.zeros((nb, nl))
        for b, (s, d) in enumerate(zip(self.states, self.drums)):
            w = d.wall
            cut = 2.0 * float(0.5 * s.diameter.max()) + d.skin
            nx = int(2.0 * (w.radius + cut) / cut) + 1
            nz = int(w.length / cut)
            if nz < 3:
                raise ValueError(
                    f"length = {w.length:g} m is out of range for the cuda backend: at least 3 cells of "
                    f"{cut:g} m (d_max + skin) along the axis"
                )
            par[b, [gk.P_RADIUS, gk.P_LENGTH, gk.P_OMEGA, gk.P_PHASE0, gk.P_DR]] = (
                w.radius,
                w.length,
                w.omega,
                w.phase0,
                w.d_r,
            )
            par[b, [gk.P_GX, gk.P_GY, gk.P_GZ]] = d.gravity
            par[b, [gk.P_DT, gk.P_SKIN, gk.P_CUT, gk.P_CZ, gk.P_XMIN]] = (
                d.dt,
                d.skin,
                cut,
                w.length / nz,
                -(w.radius + cut),
            )
            par[b, gk.P_PAIR : gk.P_PAIR + 6] = tuple(d.pair)
            par[b, gk.P_WALL : gk.P_WALL + 6] = tuple(d.wall_law)
            ipar[b] = (w.step_rot, w.n_r, w.n_line, nx, nx, nz, ncell, self.first[b])
            ncell += nx * nx * nz
            c, sn = line_angles(w.n_r, 0.0)
            base_cos[b, : w.n_r] = c
            base_sin[b, : w.n_r] = sn
        cat = lambda name: np.ascontiguousarray(np.concatenate([getattr(s, name) for s in self.states]))  # noqa: E731
        self.host_arrays = {
            name: cat(name)
            for name in ("pos", "vel", "omg", "image", "hv", "ha", "hal", "ref", "whist", "rid", "rhist", "mass")
        }
        diameter = cat("diameter")
        self.host_arrays["radius"] = 0.5 * diameter
        self.host_arrays["inv_mass"] = 1.0 / cat("mass")
        self.host_arrays["inv_inertia"] = 1.0 / cat("inertia")
        self.host_arrays["drum"] = np.repeat(np.arange(nb, dtype=np.int32), sizes)
        self.n = int(self.first[-1])
        self.par, self.ipar = par, ipar
        self.step = np.array([s.step for s in self.states], np.int64)  #: each drum's step count
        self.builds = np.array([s.n_builds for s in self.states], np.int64)
        self.cell_cap = int(cell_cap)
        self.row_cap = max(int(row_cap), 2 * max(int(s.nn.max()) if s.n else 0 for s in self.states))
        fl = self._full_lists()
        d = cuda.to_device
        self.dev = {name: d(a) for name, a in self.host_arrays.items()}
        self.dev.update(
            nbr=d(fl[0]),
            nn=d(fl[1]),
            hist=d(fl[2]),
            par=d(par),
            ipar=d(ipar),
            base_cos=d(base_cos),
            base_sin=d(base_sin),
            ccos=d(np.zeros((nb, nl))),
            csin=d(np.zeros((nb, nl))),
            wall=d(np.zeros((nb, 2))),
            force=d(np.zeros((self.n, 6))),
            need=d(np.zeros(nb, np.int32)),
            builds=d(self.builds),
            over=d(np.zeros(2, np.int32)),
            count=d(np.zeros(ncell, np.int32)),
        )
        self._work_space()

    # ------------------------------------------------------------ layout
    def _full_lists(self):
        while True:
            parts = [full_list(s.nbr, s.nn, s.phist, self.row_cap) for s in self.states]
            need = max(p[3] for p in parts)
            if need <= self.row_cap:
                break
            self.row_cap = need + 4
        nbr = np.concatenate([p[0] + self.first[b] for b, p in enumerate(parts)])  # global particle indices
        return nbr.astype(np.int32), np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts])

    def _work_space(self) -> None:
        """The rebuild's scratch rows and the cells, sized by the capacities."""
        cuda = self.cuda
        ncell = self.dev["count"].shape[0]
        self.dev["members"] = cuda.device_array((ncell, self.cell_cap), np.int32)
        self.dev["nbr2"] = cuda.device_array((self.n, self.row_cap), np.int32)
        self.dev["nn2"] = cuda.device_array(self.n, np.int32)
        self.dev["hist2"] = cuda.device_array((self.n, self.row_cap, 3), np.float64)

    def _grow_rows(self, cap: int) -> None:
        """Neighbour rows of ``cap`` slots, keeping the list (a rare host round trip)."""
        cuda = self.cuda
        old_nbr = self.dev["nbr"].copy_to_host()
        old_hist = self.dev["hist"].copy_to_host()
        nbr = np.zeros((self.n, cap), np.int32)
        hist = np.zeros((self.n, cap, 3))
        nbr[:, : old_nbr.shape[1]] = old_nbr
        hist[:, : old_hist.shape[1]] = old_hist
        self.dev["nbr"], self.dev["hist"] = cuda.to_device(nbr), cuda.to_device(hist)
        self.row_cap = cap

    # ------------------------------------------------------------ stepping
    #: the arrays a block of steps changes (saved before it, for a redo after an overflow)
    MUTABLE = ("pos", "vel", "omg", "image", "hv", "ha", "hal", "ref", "whist", "rid", "rhist", "nbr", "nn", "hist")

    def advance(self, nsteps: int, active: np.ndarray | None = None) -> None:
        """Advance the drums with ``active`` (bool (B,), default all) by ``nsteps`` steps each."""
        nsteps = int(nsteps)
        if nsteps <= 0:
            return
        act = np.ones(len(self.states), np.int32) if active is None else np.asarray(active, np.int32)
        cuda, dev = self.cuda, self.dev
        saved = self._snapshot()
        while True:
            self._block(nsteps, cuda.to_device(act), cuda.to_device(self.step))
            over = dev["over"].copy_to_host()
            if not over.any():
                break
            # redo the block from its start with more room (the capacities never change results)
            for name, a in saved.items():
                dev[name].copy_to_device(a)
            if over[1]:
                self._grow_rows(int(self.row_cap * 1.5) + 4)
                saved = self._snapshot()
            if over[0]:
                self.cell_cap = int(self.cell_cap * 1.5) + 4
            self._work_space()
            dev["over"] = cuda.to_device(np.zeros(2, np.int32))
        self.step = self.step + nsteps * (act != 0)

    def launch(self, kernel, grid: tuple, **given) -> None:
        """Launch ``kernel`` on ``grid`` (blocks, threads), its arguments bound by their names: those
        ``given`` (the per-step values ``active``, ``step0``, ``q``), every other one the device array of
        that name in ``dev`` (so the kernel's signature is the one home of its argument order).
        With :attr:`timings` a dict, synchronised and its wall time [s] added there under the kernel's
        name (the benchmark's per-kernel times)."""
        args = [given[a] if a in given else self.dev[a] for a in parameters(kernel)]
        if self.timings is None:
            kernel[grid](*args)
            return
        self.cuda.synchronize()
        t0 = time.perf_counter()
        kernel[grid](*args)
        self.cuda.synchronize()
        name = kernel.py_func.__name__
        self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - t0

    def _snapshot(self) -> dict:
        """Device copies of the arrays a block changes (device to device: no host transfer)."""
        out = {}
        for name in self.MUTABLE + ("builds",):
            a = self.cuda.device_array_like(self.dev[name])
            a.copy_to_device(self.dev[name])
            out[name] = a
        return out

    def _block(self, nsteps: int, active, step0) -> None:
        n, nb, bs = self.n, len(self.states), self.block
        sim = self.simulator
        gp, gb = grid_of(n, bs, sim), grid_of(nb, bs, sim)
        gl = grid_of(nb * self.dev["ccos"].shape[1], bs, sim)
        self.launch(self.gk.k_check, gp, active=active)
        for q in range(nsteps):
            self._rebuild(gp, gb)
            self._lines(gl, active, step0, q)
            self.forces(gp, active)
            self._integrate(gp, active, step0, q)

    def _lines(self, gl: tuple, active, step0, q: int) -> None:
        """The wall's motion and the roughener lines at step step0 + q."""
        self.launch(self.gk.k_lines, gl, active=active, step0=step0, q=q)

    def _integrate(self, gp: tuple, active, step0, q: int) -> None:
        """The AB3 update of step step0 + q with the forces of ``dev['force']``."""
        self.launch(self.gk.k_integrate, gp, active=active, step0=step0, q=q)

    def _rebuild(self, gp: tuple, gb: tuple) -> None:
        """The neighbour-list kernels (each returns at once for drums that need no rebuild)."""
        for kernel in (self.gk.k_bin, self.gk.k_gather, self.gk.k_commit):
            self.launch(kernel, gp)
        self.launch(self.gk.k_reset, gb)

    def forces(self, gp: tuple, active) -> None:
        """The force pass of this step into ``dev['force']`` (also used alone by the tests and benchmark)."""
        self.launch(self.gk.k_forces, gp, active=active)

    # ------------------------------------------------------------ single kernels (tests, benchmark)
    def force_pass(self) -> np.ndarray:
        """The forces and torques (N, 6) [N, N m] at the drums' current steps (lists rebuilt where needed),
        without integrating; the spring histories advance as in a step. For tests and the benchmark."""
        cuda, dev = self.cuda, self.dev
        nb, bs, sim = len(self.states), self.block, self.simulator
        gp, gb = grid_of(self.n, bs, sim), grid_of(nb, bs, sim)
        active = cuda.to_device(np.ones(nb, np.int32))
        step0 = cuda.to_device(self.step)
        self.launch(self.gk.k_check, gp, active=active)
        self._rebuild(gp, gb)
        self._lines(grid_of(nb * dev["ccos"].shape[1], bs, sim), active, step0, 0)
        self.forces(gp, active)
        return dev["force"].copy_to_host()

    def integrate_pass(self, force: np.ndarray) -> None:
        """One AB3 update of every drum with the given forces and torques (N, 6) [N, N m] (tests)."""
        cuda, dev = self.cuda, self.dev
        nb = len(self.states)
        dev["force"] = cuda.to_device(np.ascontiguousarray(force, np.float64))
        self._integrate(
            grid_of(self.n, self.block, self.simulator),
            cuda.to_device(np.ones(nb, np.int32)),
            cuda.to_device(self.step),
            0,
        )
        self.step = self.step + 1

    # ------------------------------------------------------------ back to the host
    def frame(self, b: int) -> DEMState:
        """Drum b's host state with its positions, velocities and images as on the device (a frame)."""
        s = self.states[b]
        sl = slice(int(self.first[b]), int(self.first[b + 1]))
        for name in ("pos", "vel", "image"):
            getattr(s, name)[...] = self.dev[name][sl].copy_to_host()
        s.step = int(self.step[b])
        return s

    def state(self, b: int) -> DEMState:
        """Drum b's complete host state as on the device (a checkpoint: the CPU engine's half list)."""
        s = self.states[b]
        sl = slice(int(self.first[b]), int(self.first[b + 1]))
        for name in ("pos", "vel", "omg", "image", "hv", "ha", "hal", "ref", "whist", "rid", "rhist"):
            setattr(s, name, np.ascontiguousarray(self.dev[name][sl].copy_to_host()))
        fnbr = self.dev["nbr"][sl].copy_to_host() - int(self.first[b])
        fnn = self.dev["nn"][sl].copy_to_host()
        fhist = self.dev["hist"][sl].copy_to_host()
        s.nbr, s.nn, s.phist = half_list(fnbr, fnn, fhist, s.nbr.shape[1])
        s.step = int(self.step[b])
        s.n_builds = int(self.dev["builds"].copy_to_host()[b])
        return s


class CudaStepper:
    """Drum b of a :class:`CudaBatch` as a :class:`rotdisp.dem.simulate.Stepper`: its step count,
    ``advance`` (the other drums of the batch wait), its frame and its complete host state."""

    def __init__(self, batch: CudaBatch, b: int) -> None:
        self.batch, self.b = batch, b

    @property
    def step(self) -> int:
        """Steps drum b has taken since t = 0."""
        return int(self.batch.step[self.b])

    def advance(self, nsteps: int) -> None:
        """Advance drum b alone by ``nsteps`` steps."""
        active = np.zeros(len(self.batch.states), bool)
        active[self.b] = True
        self.batch.advance(nsteps, active)

    def frame(self) -> DEMState:
        """Drum b's host state with current positions, velocities and images."""
        return self.batch.frame(self.b)

    def host(self) -> DEMState:
        """Drum b's complete current host state."""
        return self.batch.state(self.b)
