"""CUDA kernels of the DEM (numba-cuda): the CPU engine's physics, compiled a second time for the GPU.

One source of physics: every scalar function the kernels call -- the contact law and its
kinematics (:mod:`rotdisp.dem.contact`, Eqs. 16-17), the pair contact
(:func:`rotdisp.dem.forces.pair_contact`), the wall and roughener contacts
(:func:`rotdisp.dem.walls.particle_wall`), the wall's motion, the roughener line angles and the
AB3 update (:func:`rotdisp.dem.integrate.advance_particle`) -- is the very Python function of the
CPU kernel (its ``py_func``), compiled by ``numba.cuda.jit(device=True)`` with its calls to other
kernels resolved to their device versions (:func:`device`). Nothing of the physics is written here;
this module only lays out the threads and the memory.

Layout (a batch of B independent drums, their particles concatenated, drum[i] the drum of
particle i; per-drum constants in ``par`` (B, NPAR) float64 and ``ipar`` (B, NIPAR) int64, columns
named by the ``P_*`` and ``I_*`` constants). Every kernel is one thread per particle (or drum, or
drum and roughener line) in a grid-stride loop (any launch shape gives the same result; the
simulator runs one thread, the GPU one per particle); a drum that is not ``active`` is left as it is.

Neighbour list: a full Verlet list (both (i, j) and (j, i)), each row sorted by j, built from a
cell list with fixed-capacity cells (:func:`k_bin`: an integer atomic gives each particle a slot
in its cell; the slot order varies from run to run, but rows are sorted afterwards, so the list
does not; :func:`k_commit` empties the cells again). A drum rebuilds its list when one of its
particles has moved more than skin/2 since the last build (``need[b]``, set by :func:`k_integrate`;
the classical criterion, never less often than the CPU engine's d_1 + d_2 > skin); the rebuild
kernels run every step and return at once for drums that need none, so the host never waits for
the device. Overflowing cells or
rows set ``over`` and the host redoes the block with more room (:mod:`rotdisp.dem.gpu`).

Deterministic force pass (no float atomics): thread i gathers the forces on particle i from its
row in the row's fixed (ascending j) order and from the wall, in registers, and writes them once.
Each pair is evaluated by both its particles in one canonical orientation (the lower index as
body i of :func:`~rotdisp.dem.forces.pair_contact`), so both get bitwise the same force (Newton's
third law exactly) and both copies of the pair's spring history (in rows i and j, kept in the
orientation of the lower index) stay bitwise equal. Results are therefore bitwise the same from
run to run and for any block size or batch composition; they differ from the CPU backend's in the
last bits (another summation order, and the GPU compiler's own choice of fused multiply-adds).
"""

from __future__ import annotations

import math
import types

from numba import cuda, float64
from numba.core.dispatcher import Dispatcher

from rotdisp.dem import contact, forces, integrate, neighbour, walls
from rotdisp.dem.contact import ContactLaw
from rotdisp.dem.walls import Cylinder

_DEVICE: dict[int, object] = {}


def device(kernel: Dispatcher):
    """The CUDA device function of the CPU kernel ``kernel``: the same Python function, its calls to
    other numba kernels (module globals of its own module) resolved to their device versions."""
    key = id(kernel)
    if key not in _DEVICE:
        f = kernel.py_func
        env = dict(f.__globals__)
        for name in f.__code__.co_names:
            obj = env.get(name)
            if isinstance(obj, Dispatcher):
                env[name] = device(obj)
        clone = types.FunctionType(f.__code__, env, f.__name__, f.__defaults__, f.__closure__)
        clone.__qualname__ = f.__qualname__
        clone.__doc__ = f.__doc__
        _DEVICE[key] = cuda.jit(device=True)(clone)
    return _DEVICE[key]


pair_contact = device(forces.pair_contact)
particle = device(contact.particle)
wall_of_particle = device(walls.wall_of_particle)
add6 = device(walls.add6)
wall_motion = device(walls.wall_motion)
rotate_line = device(walls.rotate_line)
listed = device(neighbour.listed)
commit_row = device(neighbour.commit_row)
advance_particle = device(integrate.advance_particle)
ab_coefficients = device(integrate.ab_coefficients)

#: scratch values per thread of the wall contact (candidate roughener ids, walls.wall_forces)
SCRATCH = forces.SCRATCH

# columns of par (float64 per drum)
P_RADIUS, P_LENGTH, P_OMEGA, P_PHASE0, P_DR = 0, 1, 2, 3, 4
P_GX, P_GY, P_GZ, P_DT, P_SKIN, P_CUT, P_CZ, P_XMIN = 5, 6, 7, 8, 9, 10, 11, 12
P_PAIR = 13  #: first of the pair law's six fields (k_n, k_t, eta_n, eta_t, mu, dt)
P_WALL = 19  #: first of the wall law's six fields
NPAR = 25
# columns of ipar (int64 per drum)
I_STEP_ROT, I_NR, I_NLINE, I_NX, I_NY, I_NZ, I_CELL0, I_FIRST = 0, 1, 2, 3, 4, 5, 6, 7
NIPAR = 8


@cuda.jit(device=True)
def cylinder(par, ipar, b):
    """The :class:`~rotdisp.dem.walls.Cylinder` of drum b."""
    return Cylinder(
        par[b, P_RADIUS],
        par[b, P_LENGTH],
        par[b, P_OMEGA],
        par[b, P_PHASE0],
        ipar[b, I_STEP_ROT],
        ipar[b, I_NR],
        ipar[b, I_NLINE],
        par[b, P_DR],
    )


@cuda.jit(device=True)
def law(par, b, c):
    """The :class:`~rotdisp.dem.contact.ContactLaw` of drum b whose fields start at column c."""
    return ContactLaw(par[b, c], par[b, c + 1], par[b, c + 2], par[b, c + 3], par[b, c + 4], par[b, c + 5])


@cuda.jit(device=True)
def moved_far(pos, image, ref, i, length, skin):
    """Whether particle i has moved more than skin/2 [m] since ``ref`` (z unwrapped with L = ``length``)."""
    dx = pos[i, 0] - ref[i, 0]
    dy = pos[i, 1] - ref[i, 1]
    dz = pos[i, 2] + image[i] * length - ref[i, 2]
    half = 0.5 * skin
    return dx * dx + dy * dy + dz * dz > half * half


@cuda.jit
def k_check(pos, image, ref, drum, par, active, need):
    """need[b] = 1 where a particle of an active drum b moved more than skin/2 since ``ref``."""
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        b = drum[i]
        if active[b] != 0 and moved_far(pos, image, ref, i, par[b, P_LENGTH], par[b, P_SKIN]):
            need[b] = 1


@cuda.jit(device=True)
def cell_coords(x, y, z, par, ipar, b):
    """(ix, iy, iz) of the cell of the point (x, y, z) in drum b's grid (clamped to the grid)."""
    cut = par[b, P_CUT]
    xmin = par[b, P_XMIN]
    ix = int((x - xmin) / cut)
    iy = int((y - xmin) / cut)
    iz = int(z / par[b, P_CZ])
    ix = min(max(ix, 0), ipar[b, I_NX] - 1)
    iy = min(max(iy, 0), ipar[b, I_NY] - 1)
    iz = min(max(iz, 0), ipar[b, I_NZ] - 1)
    return ix, iy, iz


@cuda.jit(device=True)
def cell_of(pos, i, par, ipar, b):
    """The batch-wide index of particle i's cell (drum b's cells are numbered axial slab first)."""
    ix, iy, iz = cell_coords(pos[i, 0], pos[i, 1], pos[i, 2], par, ipar, b)
    return ipar[b, I_CELL0] + (iz * ipar[b, I_NX] + ix) * ipar[b, I_NY] + iy


@cuda.jit
def k_bin(pos, drum, par, ipar, need, count, members, over):
    """Put each particle of a rebuilding drum into its cell (integer atomics: slot order varies)."""
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        b = drum[i]
        if need[b] == 0:
            continue
        c = cell_of(pos, i, par, ipar, b)
        slot = cuda.atomic.add(count, c, 1)
        if slot < members.shape[1]:
            members[c, slot] = i
        else:
            over[0] = 1


@cuda.jit
def k_gather(pos, radius, drum, par, ipar, need, count, members, nbr, nn, hist, nbr2, nn2, hist2, over):
    """The new sorted row of each particle of a rebuilding drum into nbr2, nn2, with the spring
    histories of pairs already listed (hist2; zero for new pairs)."""
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        b = drum[i]
        if need[b] != 0:
            gather_row(i, b, pos, radius, par, ipar, count, members, nbr, nn, hist, nbr2, nn2, hist2, over)


@cuda.jit(device=True)
def gather_row(i, b, pos, radius, par, ipar, count, members, nbr, nn, hist, nbr2, nn2, hist2, over):
    """Row i of the new list (sorted by neighbour) and its carried-over histories (:func:`k_gather`)."""
    cap = nbr2.shape[1]
    length = par[b, P_LENGTH]
    skin = par[b, P_SKIN]
    nx = ipar[b, I_NX]
    ny = ipar[b, I_NY]
    nz = ipar[b, I_NZ]
    cell0 = ipar[b, I_CELL0]
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    ri = radius[i] + skin
    ix, iy, iz = cell_coords(xi, yi, zi, par, ipar, b)
    m = 0
    for ax in range(max(ix - 1, 0), min(ix + 2, nx)):
        for ay in range(max(iy - 1, 0), min(iy + 2, ny)):
            for dz in range(-1, 2):
                az = (iz + dz + nz) % nz
                c = cell0 + (az * nx + ax) * ny + ay
                for s in range(min(count[c], members.shape[1])):
                    j = members[c, s]
                    if j == i:
                        continue
                    if listed(pos, j, xi, yi, zi, ri + radius[j], length):
                        if m < cap:  # insertion into the row, ascending j
                            q = m
                            while q > 0 and nbr2[i, q - 1] > j:
                                nbr2[i, q] = nbr2[i, q - 1]
                                q -= 1
                            nbr2[i, q] = j
                        else:
                            over[1] = 1
                        m += 1
    m = min(m, cap)
    nn2[i] = m
    # carry the springs over: both rows ascending, one merge
    q = 0
    old = nn[i]
    for k in range(m):
        j = nbr2[i, k]
        while q < old and nbr[i, q] < j:
            q += 1
        if q < old and nbr[i, q] == j:
            hist2[i, k, 0] = hist[i, q, 0]
            hist2[i, k, 1] = hist[i, q, 1]
            hist2[i, k, 2] = hist[i, q, 2]
        else:
            hist2[i, k, 0] = 0.0
            hist2[i, k, 1] = 0.0
            hist2[i, k, 2] = 0.0


@cuda.jit
def k_commit(pos, image, drum, par, ipar, need, count, nbr, nn, hist, nbr2, nn2, hist2, ref, builds):
    """Copy the new rows into the list (every slot past a row's end zero), set ``ref``, count the build,
    and empty the particle's cell for the next build (every particle of a cell writes the same 0)."""
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        b = drum[i]
        if need[b] == 0:
            continue
        commit_row(i, nbr.shape[1], pos, image, par[b, P_LENGTH], nbr, nn, hist, ref, nbr2, nn2, hist2)
        if i == ipar[b, I_FIRST]:
            builds[b] += 1
        count[cell_of(pos, i, par, ipar, b)] = 0


@cuda.jit
def k_reset(need):
    """need[b] = 0 once drum b's list is rebuilt."""
    for b in range(cuda.grid(1), need.shape[0], cuda.gridsize(1)):
        need[b] = 0


@cuda.jit
def k_lines(par, ipar, active, step0, q, base_cos, base_sin, ccos, csin, wall):
    """The wall's (Omega, phase mod 2 pi) at step step0[b] + q into wall[b], and the cos, sin of
    its roughener lines into ccos[b], csin[b] (one thread per drum and line)."""
    nl = ccos.shape[1]
    for t in range(cuda.grid(1), ccos.shape[0] * nl, cuda.gridsize(1)):
        b = t // nl
        k = t - b * nl
        if active[b] == 0:
            continue
        omega, phase = wall_motion(cylinder(par, ipar, b), step0[b] + q, par[b, P_DT])
        if k == 0:
            wall[b, 0] = omega
            wall[b, 1] = phase % (2.0 * math.pi)
        if k < ipar[b, I_NR]:
            ccos[b, k], csin[b, k] = rotate_line(math.cos(phase), math.sin(phase), base_cos[b, k], base_sin[b, k])


@cuda.jit
def k_forces(
    pos, vel, omg, radius, mass, drum, par, ipar, active, nbr, nn, hist, whist, rid, rhist, ccos, csin, wall, force
):
    """force[i] = (F, T) [N, N m] on particle i from its wall and its row, in the row's order."""
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        b = drum[i]
        if active[b] != 0:
            particle_forces(
                i, b, pos, vel, omg, radius, mass, par, ipar, nbr, nn, hist, whist, rid, rhist, ccos, csin, wall, force
            )


@cuda.jit(device=True)
def particle_forces(
    i, b, pos, vel, omg, radius, mass, par, ipar, nbr, nn, hist, whist, rid, rhist, ccos, csin, wall, force
):
    """force[i] of :func:`k_forces`."""
    cyl = cylinder(par, ipar, b)
    pair_law = law(par, b, P_PAIR)
    sc = cuda.local.array(SCRATCH, float64)
    fx, fy, fz, tx, ty, tz = wall_of_particle(
        i, pos, vel, omg, radius, mass, whist, rid, rhist, cyl, wall[b, 0], wall[b, 1], ccos[b], csin[b],
        law(par, b, P_WALL), sc,
    )  # fmt: skip
    length = cyl.length
    for k in range(nn[i]):
        j = nbr[i, k]
        lo = min(i, j)
        hi = max(i, j)
        pi = particle(pos, vel, omg, radius, lo)
        pj = particle(pos, vel, omg, radius, hi)
        h = (hist[i, k, 0], hist[i, k, 1], hist[i, k, 2])
        touch, cfx, cfy, cfz, tix, tiy, tiz, tjx, tjy, tjz, hx, hy, hz = pair_contact(
            pi, pj, h, mass[lo], mass[hi], length, pair_law
        )
        hist[i, k, 0] = hx
        hist[i, k, 1] = hy
        hist[i, k, 2] = hz
        if touch:  # the force on i, or on j (minus it: a + (-b) is a - b exactly), and the torque on either
            if i == lo:
                fx, fy, fz, tx, ty, tz = add6(fx, fy, fz, tx, ty, tz, cfx, cfy, cfz, tix, tiy, tiz)
            else:
                fx, fy, fz, tx, ty, tz = add6(fx, fy, fz, tx, ty, tz, -cfx, -cfy, -cfz, tjx, tjy, tjz)
    force[i, 0] = fx
    force[i, 1] = fy
    force[i, 2] = fz
    force[i, 3] = tx
    force[i, 4] = ty
    force[i, 5] = tz


@cuda.jit
def k_integrate(
    pos, vel, omg, hv, ha, hal, image, ref, inv_mass, inv_inertia, drum, par, active, step0, q, force, need
):
    """AB3 step of every particle of an active drum (order min(step + 1, 3)); need[b] = 1 where a
    particle has moved more than skin/2 since its drum's last build."""
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        b = drum[i]
        if active[b] != 0:
            integrate_particle(
                i, b, pos, vel, omg, hv, ha, hal, image, ref, inv_mass, inv_inertia, par, step0, q, force, need
            )


@cuda.jit(device=True)
def integrate_particle(i, b, pos, vel, omg, hv, ha, hal, image, ref, inv_mass, inv_inertia, par, step0, q, force, need):
    """Particle i of :func:`k_integrate`."""
    length = par[b, P_LENGTH]
    f = (force[i, 0], force[i, 1], force[i, 2], force[i, 3], force[i, 4], force[i, 5])
    gravity = (par[b, P_GX], par[b, P_GY], par[b, P_GZ])
    coeffs = ab_coefficients(min(step0[b] + q + 1, 3))
    advance_particle(
        pos, vel, omg, hv, ha, hal, image, i, f, inv_mass[i], inv_inertia[i], gravity, coeffs, par[b, P_DT], length
    )
    if moved_far(pos, image, ref, i, length, par[b, P_SKIN]):
        need[b] = 1
