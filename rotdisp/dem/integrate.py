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
image counter is incremented (z >= L) or decremented (z < 0; a z above -ulp(L)/2, where
z + L rounds to L, goes to 0.0 without an image), so the unwrapped position z + image L is
the true axial displacement. The kernel also returns the sum of the two largest
displacements since the last neighbour-list build, d_1 + d_2 [m]: no pair's distance has
changed by more (|d(x_j - x_i)| <= |dx_i| + |dx_j| <= d_1 + d_2), so the Verlet list stays
valid while d_1 + d_2 < skin, which is never stricter than the classical 2 d_1 < skin (in a
rolling bed many particles move about equally fast, so it saved few builds: 69-78 steps per
build before and after on the benchmark beds, docs/performance.md).

Forces: the force and torque on particle i are the sums of the chunk windows of the
force buffer that cover it (:mod:`rotdisp.dem.forces`), added in ascending chunk order
and cleared, so results are bitwise the same for any thread count; the particle loop
runs over the same chunks, in parallel.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)


@njit(cache=True)
def ab_coefficients(order):
    """Adams-Bashforth weights (c0, c1, c2) of f_n, f_{n-1}, f_{n-2} for order 1, 2 or 3."""
    if order <= 1:
        return 1.0, 0.0, 0.0
    if order == 2:
        return 1.5, -0.5, 0.0
    return 23.0 / 12.0, -16.0 / 12.0, 5.0 / 12.0


@njit(cache=True, inline="always", fastmath={"contract"})
def ab_update(y, f0, f1, f2, c0, c1, c2, h):
    """One Adams-Bashforth update y + h (c0 f0 + c1 f1 + c2 f2) of one component (module docstring)."""
    return y + h * (c0 * f0 + c1 * f1 + c2 * f2)


@njit(cache=True, inline="always")
def wrap_axial(z, length):
    """(z', dk): z wrapped into [0, L) and the change of its image counter (module docstring) [m, 1]."""
    if z >= length:
        return z - length, 1
    if z < 0.0:
        zw = z + length
        if zw < length:
            return zw, -1
        return 0.0, 0  # -ulp(L)/2 < z < 0: z + L rounds to L, and 0.0 is z within rounding
    return z, 0


@njit(cache=True, inline="always", fastmath={"contract"})
def advance_particle(pos, vel, omg, hv, ha, hal, image, i, force, im, ii, gravity, coeffs, h, length):
    """The AB update of particle i with this step's ``force`` (fx, fy, fz, tx, ty, tz) [N, N m].

    Arrays as :func:`ab3_step` takes them (row i updated in place); im = 1/m [1/kg], ii = 1/I
    [1/(kg m^2)], ``gravity`` (gx, gy, gz) [m/s^2], ``coeffs`` the :func:`ab_coefficients` (c0, c1,
    c2), h = dt [s], ``length`` L [m]: x, v, omega advanced, the histories shifted, z wrapped into
    [0, L).
    """
    fx, fy, fz, tx, ty, tz = force
    c0, c1, c2 = coeffs
    gx, gy, gz = gravity
    acc = (fx * im + gx, fy * im + gy, fz * im + gz)
    alp = (tx * ii, ty * ii, tz * ii)
    for k in range(3):
        v = vel[i, k]
        pos[i, k] = ab_update(pos[i, k], v, hv[i, 0, k], hv[i, 1, k], c0, c1, c2, h)
        hv[i, 1, k] = hv[i, 0, k]
        hv[i, 0, k] = v
        a = acc[k]
        vel[i, k] = ab_update(v, a, ha[i, 0, k], ha[i, 1, k], c0, c1, c2, h)
        ha[i, 1, k] = ha[i, 0, k]
        ha[i, 0, k] = a
        al = alp[k]
        omg[i, k] = ab_update(omg[i, k], al, hal[i, 0, k], hal[i, 1, k], c0, c1, c2, h)
        hal[i, 1, k] = hal[i, 0, k]
        hal[i, 0, k] = al
    pos[i, 2], dk = wrap_axial(pos[i, 2], length)
    image[i] += dk


@njit(cache=True, inline="always")
def _displacement2(pos, image, ref, length, i):
    """Squared displacement [m^2] of particle i since ``ref`` (z unwrapped)."""
    ddx = pos[i, 0] - ref[i, 0]
    ddy = pos[i, 1] - ref[i, 1]
    ddz = pos[i, 2] + image[i] * length - ref[i, 2]
    return ddx * ddx + ddy * ddy + ddz * ddz


@njit(cache=True, inline="always")
def _take(buf, row, fx, fy, fz, tx, ty, tz):
    """Add buffer row ``row`` to the sums and clear it."""
    fx += buf[row, 0]
    fy += buf[row, 1]
    fz += buf[row, 2]
    tx += buf[row, 3]
    ty += buf[row, 4]
    tz += buf[row, 5]
    for k in range(6):
        buf[row, k] = 0.0
    return fx, fy, fz, tx, ty, tz


@njit(cache=True, inline="always")
def _top2(m1, m2, d):
    """The two largest of (m1 >= m2) and d."""
    if d > m1:
        return d, m1
    return m1, max(m2, d)


@njit(cache=True)
def _bound(m1, m2):
    """Sum of the two largest displacements d_1 + d_2 [m] from the per-chunk largest squares m1, m2 (chunks,)."""
    d1 = 0.0
    d2 = 0.0
    for c in range(m1.shape[0]):
        d1, d2 = _top2(d1, d2, m1[c])
        d1, d2 = _top2(d1, d2, m2[c])
    return np.sqrt(d1) + np.sqrt(d2)


@njit(cache=True)
def integrate(s, drum, win, buf, order):
    """:func:`ab3_step` of the :class:`~rotdisp.dem.state.KernelArrays` ``s`` in the
    :class:`~rotdisp.dem.drum.Drum` ``drum`` (gravity, dt, the cell length); returns d_1 + d_2 [m].

    ``win``, ``buf``, ``order`` as :func:`ab3_step` takes them.
    """
    return ab3_step(
        s.pos,
        s.vel,
        s.omg,
        s.hv,
        s.ha,
        s.hal,
        win,
        buf,
        s.inv_mass,
        s.inv_inertia,
        drum.gravity,
        drum.dt,
        order,
        drum.wall.length,
        s.image,
        s.ref,
    )


@njit(cache=True, parallel=True, fastmath={"contract"})
def ab3_step(pos, vel, omg, hv, ha, hal, win, buf, inv_mass, inv_inertia, gravity, dt, order, length, image, ref):
    """Advance every particle by one step; returns d_1 + d_2 [m], the two largest displacements since ``ref``.

    pos, vel, omg (N, 3) [m, m/s, rad/s] are advanced in place; hv, ha, hal (N, 2, 3) hold
    v, a, alpha of the two previous steps (index 0: n-1, 1: n-2) and are shifted; ``win``
    the chunks and their :class:`~rotdisp.dem.forces.Windows`, buf the windows' force [N]
    and torque [N m] sums of this step, cleared here; inv_mass [1/kg], inv_inertia
    [1/(kg m^2)] (N,); ``gravity`` (gx, gy, gz) [m/s^2]; dt [s]; ``order`` 1, 2 or 3
    (start-up); image (N,) int64 periodic image counters; ref (N, 3) positions (z unwrapped)
    at the last neighbour-list build [m].
    """
    coeffs = ab_coefficients(order)
    lo = win.lo
    nch = lo.shape[0] - 1
    m1 = np.zeros(nch)  # per chunk: the two largest squared displacements
    m2 = np.zeros(nch)
    # chunk c integrates the rows whose forces it computed (they stay in its thread's cache)
    for c in prange(nch):
        d1 = 0.0  # this chunk's two largest squared displacements
        d2 = 0.0
        for i in range(lo[c], lo[c + 1]):
            fx = fy = fz = tx = ty = tz = 0.0
            for b in range(win.cfirst[c], c + 1):
                if i < win.wend[b]:
                    fx, fy, fz, tx, ty, tz = _take(buf, win.woff[b] - lo[b] + i, fx, fy, fz, tx, ty, tz)
            for t in range(nch):
                b = win.tails[t]
                if b < 0 or b > c:
                    break
                if i >= win.tlo[b]:
                    fx, fy, fz, tx, ty, tz = _take(buf, win.toff[b] - win.tlo[b] + i, fx, fy, fz, tx, ty, tz)
            f = (fx, fy, fz, tx, ty, tz)
            advance_particle(
                pos, vel, omg, hv, ha, hal, image, i, f, inv_mass[i], inv_inertia[i], gravity, coeffs, dt, length
            )
            d1, d2 = _top2(d1, d2, _displacement2(pos, image, ref, length, i))
        m1[c] = d1
        m2[c] = d2
    return _bound(m1, m2)


@njit(cache=True)
def max_displacement(pos, image, ref, length):
    """d_1 + d_2 [m], the sum of the two largest displacements of particles since ``ref`` (z unwrapped)."""
    d1 = 0.0
    d2 = 0.0
    for i in range(pos.shape[0]):
        d1, d2 = _top2(d1, d2, _displacement2(pos, image, ref, length, i))
    return np.sqrt(d1) + np.sqrt(d2)
