"""Force and torque on every particle: pair contacts, rotating wall and rougheners.

System-level loop over the scalar law of :mod:`rotdisp.dem.contact`. Pairs come from the
half Verlet list of :mod:`rotdisp.dem.neighbour` (each pair once, in the row of one of
its particles, called i); with n the unit vector from i to j, the overlap
delta = r_i + r_j - |x_j - x_i| and lever arms a_i = r_i - delta/2, a_j = r_j - delta/2,
every listed pair goes through :func:`rotdisp.dem.contact.contact` (kinematics, Eqs. 16-17,
torques): the force F on i acts as -F on j, torques a_i n x F_t on i and a_j n x F_t on j.

Wall and rougheners (:func:`rotdisp.dem.walls.wall_forces`) are evaluated only for
particles within reach of them (r > R - r_i - d_r/2); the others just drop stale wall
springs.

Parallel without races: particles are split into :data:`~rotdisp.dem.integrate.N_CHUNKS`
fixed index chunks; chunk c accumulates into its own buffer ``fbuf[c]`` (forces on i and
on its partners j), and the integrator sums the buffers in a fixed order. The result is
bitwise independent of the number of threads.

Floating point: the kernels of contact, walls, forces and integrate are compiled with
``fastmath={"contract"}`` only, which lets LLVM fuse a*b + c into one fused multiply-add
(one rounding instead of two, ~4 % faster). Nothing is reassociated, so every result is
still a fixed function of the inputs, the same for any thread count; a CPU without FMA
gives different last bits.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)
from rotdisp.dem.contact import contact
from rotdisp.dem.integrate import N_CHUNKS
from rotdisp.dem.walls import ROUGH_SLOTS, wall_forces


@njit(cache=True, parallel=True, fastmath={"contract"})
def compute_forces(pos, vel, omg, radius, mass, nbr, nn, phist, whist, rid, rhist, fbuf, cyl, omega, phase,
                   base_cos, base_sin, pair_law, wall_law):
    """Accumulate contact forces and torques of this step into ``fbuf`` (N_CHUNKS, N, 6).

    pos (N, 3) [m], z in [0, L); vel [m/s]; omg [rad/s]; radius [m], mass [kg] (N,);
    nbr, nn half neighbour list; phist (N, cap, 3) pair spring histories [m]; whist (N, 3)
    wall histories; rid (N, ROUGH_SLOTS) roughener ids, rhist (N, ROUGH_SLOTS, 3) [m];
    ``cyl`` the :class:`~rotdisp.dem.walls.Cylinder`; the wall's angular velocity omega
    [rad/s] and phase [rad] (angle of roughener line 0) at this step; base_cos/base_sin
    (n_r,) cos, sin of 2 pi k / n_r; ``pair_law`` and ``wall_law`` the
    :class:`~rotdisp.dem.contact.ContactLaw` of particle-particle and of particle-wall and
    particle-roughener contacts. Histories are updated in place.
    """
    n = pos.shape[0]
    length = cyl.length
    wall_radius = cyl.radius
    n_r = cyl.n_r
    d_r = cyl.d_r
    half = 0.5 * length
    half_dr = 0.5 * d_r if n_r > 0 else 0.0
    cp = math.cos(phase)
    sp = math.sin(phase)
    ccos = np.empty(max(n_r, 1))
    csin = np.empty(max(n_r, 1))
    for k in range(n_r):
        ccos[k] = cp * base_cos[k] - sp * base_sin[k]
        csin[k] = sp * base_cos[k] + cp * base_sin[k]
    # per-chunk work space allocated outside the parallel loop (numba may hoist allocations
    # out of a prange body, which would share them between threads)
    scratch_all = np.empty((N_CHUNKS, 2 * ROUGH_SLOTS))
    for c in prange(N_CHUNKS):
        buf = fbuf[c]
        scratch = scratch_all[c]
        lo = c * n // N_CHUNKS
        hi = (c + 1) * n // N_CHUNKS
        for i in range(lo, hi):
            xi = pos[i, 0]
            yi = pos[i, 1]
            zi = pos[i, 2]
            vxi = vel[i, 0]
            vyi = vel[i, 1]
            vzi = vel[i, 2]
            wxi = omg[i, 0]
            wyi = omg[i, 1]
            wzi = omg[i, 2]
            ri = radius[i]
            mi = mass[i]
            r2w = xi * xi + yi * yi
            reach = wall_radius - ri - half_dr  # inside this radius nothing of the wall is touched
            if reach < 0.0 or r2w > reach * reach:
                fx, fy, fz, tx, ty, tz = wall_forces(
                    xi, yi, zi, vxi, vyi, vzi, wxi, wyi, wzi, ri, mi, i, whist, rid, rhist, cyl, omega, phase,
                    ccos, csin, wall_law, scratch)
            else:
                fx = 0.0
                fy = 0.0
                fz = 0.0
                tx = 0.0
                ty = 0.0
                tz = 0.0
                # contacts ended: drop their springs (rare writes; slots are read-only otherwise)
                if whist[i, 0] != 0.0 or whist[i, 1] != 0.0 or whist[i, 2] != 0.0:
                    whist[i, 0] = 0.0
                    whist[i, 1] = 0.0
                    whist[i, 2] = 0.0
                for s in range(ROUGH_SLOTS):
                    if rid[i, s] >= 0:
                        rid[i, s] = -1
                        rhist[i, s, 0] = 0.0
                        rhist[i, s, 1] = 0.0
                        rhist[i, s, 2] = 0.0
            for k in range(nn[i]):
                j = nbr[i, k]
                dx = pos[j, 0] - xi
                dy = pos[j, 1] - yi
                dz = pos[j, 2] - zi
                if dz > half:
                    dz -= length
                elif dz < -half:
                    dz += length
                rj = radius[j]
                rs = ri + rj
                r2 = dx * dx + dy * dy + dz * dz
                if r2 >= rs * rs:
                    if phist[i, k, 0] != 0.0 or phist[i, k, 1] != 0.0 or phist[i, k, 2] != 0.0:
                        phist[i, k, 0] = 0.0
                        phist[i, k, 1] = 0.0
                        phist[i, k, 2] = 0.0
                    continue
                r = math.sqrt(r2)
                inv = 1.0 / r
                nx = dx * inv
                ny = dy * inv
                nz = dz * inv
                dlt = rs - r
                mj = mass[j]
                cfx, cfy, cfz, tix, tiy, tiz, tjx, tjy, tjz, hx, hy, hz = contact(
                    dlt, nx, ny, nz, ri - 0.5 * dlt, rj - 0.5 * dlt, vxi - vel[j, 0], vyi - vel[j, 1],
                    vzi - vel[j, 2], wxi, wyi, wzi, omg[j, 0], omg[j, 1], omg[j, 2],
                    phist[i, k, 0], phist[i, k, 1], phist[i, k, 2], mi * mj / (mi + mj), pair_law)
                phist[i, k, 0] = hx
                phist[i, k, 1] = hy
                phist[i, k, 2] = hz
                fx += cfx
                fy += cfy
                fz += cfz
                tx += tix
                ty += tiy
                tz += tiz
                buf[j, 0] -= cfx
                buf[j, 1] -= cfy
                buf[j, 2] -= cfz
                buf[j, 3] += tjx
                buf[j, 4] += tjy
                buf[j, 5] += tjz
            buf[i, 0] += fx
            buf[i, 1] += fy
            buf[i, 2] += fz
            buf[i, 3] += tx
            buf[i, 4] += ty
            buf[i, 5] += tz
