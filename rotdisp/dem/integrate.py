"""Third-order Adams-Bashforth integration of the equations of motion (paper Section 3).

The state y = (x, v, omega) of every sphere obeys the first-order system
dx/dt = v, dv/dt = a = F/m + g, d(omega)/dt = alpha = T/I (I = m d^2/10, spheres need no
orientation). Each component is advanced with the explicit three-step Adams-Bashforth
formula (one force evaluation per step)::

    y_{n+1} = y_n + dt (23 f_n - 16 f_{n-1} + 5 f_{n-2}) / 12          (order 3)

Start-up (documented lower order): the very first step of a run uses the forward Euler
formula y_1 = y_0 + dt f_0 (order 1), the second one AB2,
y_2 = y_1 + dt (3 f_1 - f_0) / 2, and AB3 from the third step on. The Euler step makes a
single local error O(dt^2); a DEM run starts from rest without contacts, where f is
constant (free fall), so this costs nothing in practice. Restarts from a checkpoint carry
the history f_{n-1}, f_{n-2} and therefore continue at third order.

Periodic axial boundary: after each step z is wrapped into [0, L) and the per-particle
image counter is incremented (z >= L) or decremented (z < 0), so the unwrapped position
z + image L is the true axial displacement. The kernel also returns the largest squared
displacement since the last neighbour-list build (for the Verlet skin criterion).

Deterministic parallelism: particles are split into a fixed number of index chunks
(:data:`N_CHUNKS`, independent of the number of threads), so results are bitwise the same
for any thread count.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)

#: fixed number of work chunks of the force kernel (not the thread count: reproducibility).
#: Each chunk has its own N x 6 force buffer that the integrator sums and clears, so more
#: chunks cost memory traffic every step; 2 matches the 2-core target machine (7 % faster
#: than 4 there) and parallelises the force loop over at most 2 threads.
N_CHUNKS = 2


@njit(cache=True)
def ab_coefficients(order):
    """Adams-Bashforth weights (c0, c1, c2) of f_n, f_{n-1}, f_{n-2} for order 1, 2 or 3."""
    if order <= 1:
        return 1.0, 0.0, 0.0
    if order == 2:
        return 1.5, -0.5, 0.0
    return 23.0 / 12.0, -16.0 / 12.0, 5.0 / 12.0


@njit(cache=True, parallel=True, fastmath={"contract"})
def integrate(pos, vel, omg, hv, ha, hal, fbuf, inv_mass, inv_inertia, gravity, dt, order, length, image, ref):
    """Advance every particle by one step; returns the largest squared displacement since ``ref``.

    pos, vel, omg (N, 3) [m, m/s, rad/s] are advanced in place; hv, ha, hal (N, 2, 3) hold
    v, a, alpha of the two previous steps (index 0: n-1, 1: n-2) and are shifted;
    fbuf (N_CHUNKS, N, 6) holds the chunk-wise force [N] and torque [N m] sums of this step
    and is reset to zero (chunk b only writes rows from its first row b N / N_CHUNKS on, so
    row i sums the buffers of the chunks up to its own, in chunk order); inv_mass [1/kg],
    inv_inertia [1/(kg m^2)] (N,); ``gravity`` (gx, gy, gz) [m/s^2]; dt [s]; ``order`` 1, 2 or 3
    (start-up); image (N,) int64 periodic image counters; ref (N, 3) positions (z unwrapped)
    at the last neighbour-list build [m].
    """
    n = pos.shape[0]
    gx, gy, gz = gravity
    c0, c1, c2 = ab_coefficients(order)
    h = dt
    dmax = np.zeros(N_CHUNKS)
    # chunk c integrates the rows whose forces it computed (they stay in its thread's cache);
    # chunk b writes rows >= its first row only, so rows of chunk c sum buffers 0..c
    for c in prange(N_CHUNKS):
        dm = 0.0
        lo = c * n // N_CHUNKS
        hi = (c + 1) * n // N_CHUNKS
        for i in range(lo, hi):
            fx = 0.0
            fy = 0.0
            fz = 0.0
            tx = 0.0
            ty = 0.0
            tz = 0.0
            for b in range(c + 1):
                fx += fbuf[b, i, 0]
                fy += fbuf[b, i, 1]
                fz += fbuf[b, i, 2]
                tx += fbuf[b, i, 3]
                ty += fbuf[b, i, 4]
                tz += fbuf[b, i, 5]
                for k in range(6):
                    fbuf[b, i, k] = 0.0
            im = inv_mass[i]
            ii = inv_inertia[i]
            acc = (fx * im + gx, fy * im + gy, fz * im + gz)
            alp = (tx * ii, ty * ii, tz * ii)
            for k in range(3):
                v = vel[i, k]
                pos[i, k] += h * (c0 * v + c1 * hv[i, 0, k] + c2 * hv[i, 1, k])
                hv[i, 1, k] = hv[i, 0, k]
                hv[i, 0, k] = v
                a = acc[k]
                vel[i, k] = v + h * (c0 * a + c1 * ha[i, 0, k] + c2 * ha[i, 1, k])
                ha[i, 1, k] = ha[i, 0, k]
                ha[i, 0, k] = a
                al = alp[k]
                omg[i, k] += h * (c0 * al + c1 * hal[i, 0, k] + c2 * hal[i, 1, k])
                hal[i, 1, k] = hal[i, 0, k]
                hal[i, 0, k] = al
            z = pos[i, 2]
            if z >= length:
                pos[i, 2] = z - length
                image[i] += 1
            elif z < 0.0:
                pos[i, 2] = z + length
                image[i] -= 1
                if pos[i, 2] >= length:  # z + L rounded up to L
                    pos[i, 2] = 0.0
            ddx = pos[i, 0] - ref[i, 0]
            ddy = pos[i, 1] - ref[i, 1]
            ddz = pos[i, 2] + image[i] * length - ref[i, 2]
            d2 = ddx * ddx + ddy * ddy + ddz * ddz
            if d2 > dm:
                dm = d2
        dmax[c] = dm
    return dmax.max()


@njit(cache=True)
def max_displacement2(pos, image, ref, length):
    """Largest squared displacement [m^2] of any particle since ``ref`` (z unwrapped)."""
    dm = 0.0
    for i in range(pos.shape[0]):
        ddx = pos[i, 0] - ref[i, 0]
        ddy = pos[i, 1] - ref[i, 1]
        ddz = pos[i, 2] + image[i] * length - ref[i, 2]
        d2 = ddx * ddx + ddy * ddy + ddz * ddz
        if d2 > dm:
            dm = d2
    return dm
