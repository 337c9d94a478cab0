"""The DEM step loop of the rotating drum (paper Section 3): advance a state by n steps.

Layers (each uses only those above it): :mod:`~rotdisp.dem.params` (Table 1),
:mod:`~rotdisp.dem.contact` (Eqs. 16-17, kinematics, torques),
:mod:`~rotdisp.dem.neighbour` (Verlet list), :mod:`~rotdisp.dem.walls` (cylinder,
rougheners), :mod:`~rotdisp.dem.forces`, :mod:`~rotdisp.dem.integrate` (AB3),
:mod:`~rotdisp.dem.state` (state arrays), :mod:`~rotdisp.dem.drum` (kernel records), this
module (the step loop); beside it :mod:`~rotdisp.dem.insert` (initial bed) and
:mod:`~rotdisp.dem.observables`; the caller (:mod:`~rotdisp.dem.simulate`) owns phases,
output, checkpoints and progress.

One step n -> n+1 (time t_n = n dt, dt [s]): (1) rebuild the neighbour list if the two
particles that moved most since the last build moved more than the skin together (no
pair can then have closed in; spring histories carried over);
before every :data:`SORT_EVERY`-th build, renumber the particles in spatial order (cache
locality); (2) forces and torques at t_n with the wall at angle phase(t_n) and angular
velocity Omega(t_n) (:func:`~rotdisp.dem.walls.wall_motion`); (3) AB3 update of x, v,
omega and the periodic wrap of z into [0, L).

Work space of the force loop (the chunks' force windows, :mod:`rotdisp.dem.forces`) lives
inside :func:`run_block`: the chunks are a function of N and ``drum.chunk``, the windows a
function of the list, and the buffer is zero between steps, so it is neither part of the
state nor of a checkpoint.

Capacity: neighbour rows have a fixed length; :func:`run_block` stops with status
:data:`OVERFLOW` when a row needs more, and :func:`advance` enlarges the rows and goes on
(explicit flag, as jax-md's ``did_buffer_overflow``), so results never depend on it.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)
from rotdisp.dem.drum import Drum
from rotdisp.dem.forces import SCRATCH, compute_forces, new_windows, windows
from rotdisp.dem.integrate import integrate, max_displacement
from rotdisp.dem.neighbour import build, commit_row, spatial_order, transfer_history
from rotdisp.dem.state import DEMState, grow_capacity, renumber
from rotdisp.dem.walls import line_angles, wall_motion

#: renumber particles in spatial order at every SORT_EVERY-th neighbour-list build
SORT_EVERY = 20
#: status codes of :func:`run_block`
OK, OVERFLOW = 0, 1


@njit(cache=True)
def _rebuild(pos, radius, image, skin, length, nbr, nn, phist, ref):
    nbr2 = np.empty_like(nbr)  # build and transfer_history write slots k < nn2[i] only
    nn2 = np.empty_like(nn)
    need = build(pos, radius, skin, length, nbr2, nn2)
    if need > nbr.shape[1]:
        return need
    phist2 = np.empty_like(phist)
    transfer_history(nbr, nn, phist, nbr2, nn2, phist2)
    _commit(pos, image, length, nbr, nn, phist, ref, nbr2, nn2, phist2)
    return need


@njit(cache=True, parallel=True)
def _commit(pos, image, length, nbr, nn, phist, ref, nbr2, nn2, phist2):
    """Copy the new list's used slots into the state; slots past a row's end stay zero (clean checkpoints).

    Invariant (kept by every writer of the list): nbr[i, k] = 0 and phist[i, k] = 0 for
    k >= nn[i], so only the old rows' used slots need clearing.
    """
    for i in prange(pos.shape[0]):
        commit_row(i, nn[i], pos, image, length, nbr, nn, phist, ref, nbr2, nn2, phist2)


@njit(cache=True)
def _buffer_rows(rows):
    """Room for the force windows and some growth (fewer reallocations as windows change)."""
    return rows + rows // 8 + 64


@njit(cache=True)
def run_block(s, drum, base_cos, base_sin, step0, builds0, nsteps):
    """Advance the :class:`~rotdisp.dem.state.KernelArrays` ``s`` by ``nsteps`` steps from global step ``step0``.

    ``drum`` the :class:`~rotdisp.dem.drum.Drum` records; base_cos, base_sin (n_r,) cos and
    sin of 2 pi k / n_r (roughener lines at phase 0). Returns (steps done, status, builds).
    status OVERFLOW: a neighbour row needed more room than ``nbr.shape[1]``; the state is
    the one after the returned number of steps with its previous (valid) list, and the
    caller must enlarge the rows and call again. Before every SORT_EVERY-th build (counted
    from ``builds0``, the builds so far) the particles are renumbered in spatial order.
    """
    cyl = drum.wall
    length = cyl.length
    skin = drum.skin
    dt = drum.dt
    win = new_windows(s.pos.shape[0], drum.chunk)
    scratch = np.empty((win.lo.shape[0] - 1, SCRATCH))
    buf = np.zeros((_buffer_rows(windows(s.nbr, s.nn, win)), 6))
    moved = max_displacement(s.pos, s.image, s.ref, length)
    builds = 0
    for q in range(nsteps):
        step = step0 + q
        if moved > skin:
            if (builds0 + builds) % SORT_EVERY == 0:
                renumber(spatial_order(s.pos, length, 2.0 * s.radius.max() + skin), s)
            need = _rebuild(s.pos, s.radius, s.image, skin, length, s.nbr, s.nn, s.phist, s.ref)
            if need > s.nbr.shape[1]:
                return q, OVERFLOW, builds
            builds += 1
            rows = windows(s.nbr, s.nn, win)  # buf is all zero here
            if rows > buf.shape[0]:
                buf = np.zeros((_buffer_rows(rows), 6))
        omega, phase = wall_motion(cyl, step, dt)
        compute_forces(s, drum, win, buf, scratch, omega, phase, base_cos, base_sin)
        moved = integrate(s, drum, win, buf, min(step + 1, 3))
    return nsteps, OK, builds


def advance(state: DEMState, drum: Drum, nsteps: int) -> None:
    """Advance ``state`` by ``nsteps`` steps, growing the neighbour rows on overflow."""
    base_cos, base_sin = line_angles(drum.wall.n_r, 0.0)
    left = int(nsteps)
    while left > 0:
        done, status, builds = run_block(
            state.kernel_arrays(), drum, base_cos, base_sin, state.step, state.n_builds, left
        )
        state.step += int(done)
        state.n_builds += int(builds)
        left -= int(done)
        if status == OVERFLOW:
            grow_capacity(state, int(state.nbr.shape[1] * 1.5) + 4)


def rebuild_now(state: DEMState, drum: Drum) -> None:
    """Rebuild the neighbour list at once (histories carried over), e.g. to test the transfer."""
    while True:
        need = _rebuild(
            state.pos,
            0.5 * state.diameter,
            state.image,
            drum.skin,
            drum.wall.length,
            state.nbr,
            state.nn,
            state.phist,
            state.ref,
        )
        if need <= state.nbr.shape[1]:
            state.n_builds += 1
            return
        grow_capacity(state, int(need) + 4)
