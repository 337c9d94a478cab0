"""Force and torque on every particle: pair contacts, rotating wall and rougheners.

System-level loop over the contact model of :mod:`rotdisp.dem.contact` (Eqs. 16-17 with
their kinematics and torques). Pairs come from the half Verlet list of
:mod:`rotdisp.dem.neighbour` (each pair once, in the row of one of its particles, called
i); with n the unit vector from i to j, the overlap delta = r_i + r_j - |x_j - x_i| and
lever arms a_i = r_i - delta/2, a_j = r_j - delta/2, every listed pair goes through
:func:`rotdisp.dem.contact.contact`: the force F on i acts as -F on j, torques
a_i n x F_t on i and a_j n x F_t on j [N, N m].

Wall and rougheners (:func:`rotdisp.dem.walls.wall_forces`) are evaluated only for
particles within reach of them (r > R - r_i - d_r/2); the others just drop stale wall
springs.

Parallel without races, bitwise independent of the number of threads: particles are
split into a fixed number of index chunks (:func:`chunk_bounds`: about ``chunk``
particles each, at most :data:`MAX_CHUNKS`; a function of N, not of the thread count),
processed in parallel. Chunk c accumulates the forces on its own particles i and on
their partners j into private windows of the force buffer (:class:`Windows`): the half
list holds j > i, so the near window reaches from the chunk's first particle to its last
nearby partner, and the partners across the periodic seam (in spatial order the last
axial slab, N/2 or more indices away) go to a tail window that ends at N. The integrator
sums, for each particle, the windows that cover it in a fixed order (near windows by
ascending chunk, then tails) and clears them. Every sum is a fixed sequence of operations
whatever the thread count. Particles are renumbered in spatial order (axial slabs), so a
near window overhangs its chunk by about one slab and a particle is covered by about
1 + slab/chunk windows. :data:`CHUNK` = 256 particles gives the paper's fill-0.26 drum
60 chunks at L = 0.21 m (slabs of ~240 particles), 12 at L = 0.042 m and 3 at the
default's L = 0.012 m, so the loop can keep 16 threads busy at Table 1 scale; on 2 cores
chunks of 192 to 1536 particles ran equally fast (docs, Performance, "The DEM on many cores").
:data:`MAX_CHUNKS` = 64 keeps chunks of large drums at least a slab long (R = 0.3 m:
1.1e6 particles, ~18000 per slab). (One pair slot per pair gathered per
particle, the shape of a GPU kernel, was measured 9-19 % slower on 2 cores: it reads every
listed pair's slot once more per step.)

Floating point: the kernels of contact, walls, forces and integrate are compiled with
``fastmath={"contract"}`` only, which lets LLVM fuse a*b + c into one fused multiply-add
(one rounding instead of two, ~4 % faster). Nothing is reassociated, so every result is
still a fixed function of the inputs, the same for any thread count; a CPU without FMA
gives different last bits. (numba's ``error_model="numpy"``, which drops the zero-divisor test
of every division, was tried on 2026-12-17 and gave no measurable gain; it would turn two
coincident centres into silent NaN instead of an error, so it is not used.)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)
from rotdisp.dem.contact import contact, damping, particle
from rotdisp.dem.neighbour import nearest_image
from rotdisp.dem.walls import ROUGH_SLOTS, add6, rotate_line, wall_of_particle

#: default particles per work chunk (module docstring; a chunk is one task of a thread)
CHUNK = 256
#: most chunks (threads a run can use); keeps a chunk of a large drum at least a slab long
MAX_CHUNKS = 64
#: scratch values per chunk (candidate roughener ids of one particle, see walls.wall_forces)
SCRATCH = 2 * ROUGH_SLOTS


@njit(cache=True)
def chunk_bounds(n, chunk):
    """First particle of each of the max(1, min(MAX_CHUNKS, n // chunk)) chunks, and n: (chunks + 1,) int64."""
    nch = max(1, min(MAX_CHUNKS, n // chunk))
    lo = np.empty(nch + 1, np.int64)
    for c in range(nch + 1):
        lo[c] = c * n // nch
    return lo


class Windows(NamedTuple):
    """The chunks and their force-buffer windows (int64 arrays; :func:`new_windows`, :func:`windows`).

    Chunk c's particles are lo[c] <= i < lo[c + 1]. Its near window holds buffer rows for
    particles lo[c] <= j < wend[c] from row woff[c] on; its tail window, for the partners
    across the periodic seam, particles tlo[c] <= j < N from row toff[c] on (tlo[c] = N:
    none). The integrator adds, for a particle of chunk c, the near windows of chunks
    cfirst[c] .. c that cover it, then the tail windows of the chunks listed in ``tails``
    (ascending, -1 after the last) that cover it.
    """

    lo: np.ndarray  #: (chunks + 1,) first particle of each chunk, and N
    wend: np.ndarray  #: (chunks,) end of each near window (exclusive)
    woff: np.ndarray  #: (chunks,) buffer row of each near window's first particle
    cfirst: np.ndarray  #: (chunks,) first chunk whose near window reaches into chunk c
    tlo: np.ndarray  #: (chunks,) first particle of each tail window (N: none)
    toff: np.ndarray  #: (chunks,) buffer row of each tail window's first particle
    tails: np.ndarray  #: (chunks,) the chunks with a tail window, ascending, then -1


@njit(cache=True)
def new_windows(n, chunk):
    """:class:`Windows` of the max(1, min(MAX_CHUNKS, n // chunk)) chunks of n particles (filled by :func:`windows`)."""
    lo = chunk_bounds(n, chunk)
    nch = lo.shape[0] - 1
    return Windows(
        lo,
        np.empty(nch, np.int64),
        np.empty(nch, np.int64),
        np.empty(nch, np.int64),
        np.full(nch, n, np.int64),
        np.empty(nch, np.int64),
        np.full(nch, -1, np.int64),
    )


@njit(cache=True)
def windows(nbr, nn, w):
    """Fill the :class:`Windows` ``w`` for the half list (nbr, nn); returns the buffer rows they need.

    A partner j of a particle of chunk c is in the tail window when j >= lo[c] + N // 2
    (in spatial order only pairs across the periodic seam are that far apart in index),
    else in the near window, which always holds the chunk's own particles.
    """
    lo = w.lo
    nch = lo.shape[0] - 1
    n = lo[nch]
    total = 0
    ntail = 0
    for c in range(nch):
        split = lo[c] + n // 2
        end = lo[c + 1]
        tail = n
        for i in range(lo[c], lo[c + 1]):
            for k in range(nn[i]):
                j = nbr[i, k]
                if j >= split:
                    tail = min(tail, j)
                elif j >= end:
                    end = j + 1
        w.wend[c] = end
        w.woff[c] = total
        total += end - lo[c]
        w.tlo[c] = tail
        w.toff[c] = total
        total += n - tail
        if tail < n:
            w.tails[ntail] = c
            ntail += 1
    w.tails[ntail:] = -1
    for c in range(nch):
        b = 0
        while b < c and w.wend[b] <= lo[c]:
            b += 1
        w.cfirst[c] = b
    return total


@njit(cache=True, inline="always", fastmath={"contract"})
def pair_contact(pi, pj, h, mi, mj, length, law):
    """The contact of particles i and j (module docstring), each a :func:`~rotdisp.dem.contact.particle`
    tuple: centre [m] (z in [0, L), minimum image along z), velocity [m/s], angular velocity [rad/s], radius [m];
    spring history h (h0, h1, h2) of i relative to j [m]; masses mi, mj [kg] (the dashpot's
    :func:`~rotdisp.dem.contact.damping` of m_ij = mi mj / (mi + mj), computed only for a touching
    pair); ``length`` L [m]; ``law`` the :class:`~rotdisp.dem.contact.ContactLaw`.

    Returns (touching, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, hx, hy, hz): whether they overlap,
    the force on i [N] (on j: minus it), the torques on i and on j [N m], the updated history [m];
    zeros where they do not overlap (the caller drops the spring).
    """
    xi, yi, zi, vxi, vyi, vzi, wxi, wyi, wzi, ri = pi
    xj, yj, zj, vxj, vyj, vzj, wxj, wyj, wzj, rj = pj
    h0, h1, h2 = h
    dx = xj - xi
    dy = yj - yi
    dz = zj - zi
    dz = nearest_image(dz, length)
    rs = ri + rj
    r2 = dx * dx + dy * dy + dz * dz
    if r2 >= rs * rs:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    damp = damping(mi * mj / (mi + mj), law.k_n)
    r = math.sqrt(r2)
    inv = 1.0 / r
    nx = dx * inv
    ny = dy * inv
    nz = dz * inv
    dlt = rs - r
    fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, hx, hy, hz = contact(
        dlt,
        nx,
        ny,
        nz,
        ri - 0.5 * dlt,
        rj - 0.5 * dlt,
        vxi - vxj,
        vyi - vyj,
        vzi - vzj,
        wxi,
        wyi,
        wzi,
        wxj,
        wyj,
        wzj,
        h0,
        h1,
        h2,
        damp,
        law,
    )
    return True, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, hx, hy, hz


@njit(cache=True)
def compute_forces(s, drum, win, buf, scratch, omega, phase, base_cos, base_sin):
    """:func:`contact_forces` of the :class:`~rotdisp.dem.state.KernelArrays` ``s`` in the
    :class:`~rotdisp.dem.drum.Drum` ``drum`` (its wall and its two contact laws).

    win, buf, scratch, omega, phase, base_cos, base_sin as :func:`contact_forces` takes them. (The
    records are unpacked here, outside the parallel kernel: numba's parfors cannot lower a loop over
    fields of a record that is itself a field of an argument.)
    """
    contact_forces(
        s.pos,
        s.vel,
        s.omg,
        s.radius,
        s.mass,
        s.nbr,
        s.nn,
        s.phist,
        s.whist,
        s.rid,
        s.rhist,
        win,
        buf,
        scratch,
        drum.wall,
        omega,
        phase,
        base_cos,
        base_sin,
        drum.pair,
        drum.wall_law,
    )


@njit(cache=True, parallel=True, fastmath={"contract"})
def contact_forces(
    pos,
    vel,
    omg,
    radius,
    mass,
    nbr,
    nn,
    phist,
    whist,
    rid,
    rhist,
    win,
    buf,
    scratch,
    cyl,
    omega,
    phase,
    base_cos,
    base_sin,
    pair_law,
    wall_law,
):
    """Accumulate contact forces and torques of this step into the chunk windows of ``buf``.

    pos (N, 3) [m], z in [0, L); vel [m/s]; omg [rad/s]; radius [m], mass [kg] (N,);
    nbr, nn half neighbour list; phist (N, cap, 3) pair spring histories [m]; whist (N, 3)
    wall histories; rid (N, ROUGH_SLOTS) roughener ids, rhist (N, ROUGH_SLOTS, 3) [m];
    ``win`` the :class:`Windows` of this list; buf (rows, 6) their force [N] and torque
    [N m] rows, zero on entry (the integrator clears them); scratch (chunks, SCRATCH);
    ``cyl`` the :class:`~rotdisp.dem.walls.Cylinder`; the wall's angular velocity omega
    [rad/s] and phase [rad] (angle of roughener line 0) at this step; base_cos/base_sin
    (n_r,) cos, sin of 2 pi k / n_r; ``pair_law`` and ``wall_law`` the
    :class:`~rotdisp.dem.contact.ContactLaw` of particle-particle and of particle-wall and
    particle-roughener contacts. Histories are updated in place.
    """
    length = cyl.length
    n_r = cyl.n_r
    cp = math.cos(phase)
    sp = math.sin(phase)
    turn = phase % (2.0 * math.pi)  # the phase within one turn, for walls.wall_forces
    ccos = np.empty(max(n_r, 1))
    csin = np.empty(max(n_r, 1))
    for k in range(n_r):
        ccos[k], csin[k] = rotate_line(cp, sp, base_cos[k], base_sin[k])
    lo = win.lo
    for c in prange(lo.shape[0] - 1):
        sc = scratch[c]
        base = win.woff[c] - lo[c]  # buffer row of particle j in this chunk's near window: base + j
        tlo = win.tlo[c]
        tbase = win.toff[c] - tlo  # ... and in its tail window (j >= tlo)
        for i in range(lo[c], lo[c + 1]):
            pi = particle(pos, vel, omg, radius, i)
            mi = mass[i]
            fx, fy, fz, tx, ty, tz = wall_of_particle(
                i, pos, vel, omg, radius, mass, whist, rid, rhist, cyl, omega, turn, ccos, csin, wall_law, sc
            )
            for k in range(nn[i]):
                j = nbr[i, k]
                h = (phist[i, k, 0], phist[i, k, 1], phist[i, k, 2])
                pj = particle(pos, vel, omg, radius, j)
                touch, cfx, cfy, cfz, tix, tiy, tiz, tjx, tjy, tjz, hx, hy, hz = pair_contact(
                    pi, pj, h, mi, mass[j], length, pair_law
                )
                if not touch:
                    if phist[i, k, 0] != 0.0 or phist[i, k, 1] != 0.0 or phist[i, k, 2] != 0.0:
                        phist[i, k, 0] = 0.0
                        phist[i, k, 1] = 0.0
                        phist[i, k, 2] = 0.0
                    continue
                phist[i, k, 0] = hx
                phist[i, k, 1] = hy
                phist[i, k, 2] = hz
                fx, fy, fz, tx, ty, tz = add6(fx, fy, fz, tx, ty, tz, cfx, cfy, cfz, tix, tiy, tiz)
                row = (tbase if j >= tlo else base) + j
                buf[row, 0] -= cfx
                buf[row, 1] -= cfy
                buf[row, 2] -= cfz
                buf[row, 3] += tjx
                buf[row, 4] += tjy
                buf[row, 5] += tjz
            row = base + i
            buf[row, 0] += fx
            buf[row, 1] += fy
            buf[row, 2] += fz
            buf[row, 3] += tx
            buf[row, 4] += ty
            buf[row, 5] += tz
