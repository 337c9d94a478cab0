"""Rotating cylinder wall and wall rougheners (paper Section 3, Fig. 6).

Frame (fixed, not rotating): origin on the axis, z along the axis (downhill, the
direction of bulk flow), x horizontal, gravity (0, -g cos beta, +g sin beta). The
cylinder and its rougheners rotate rigidly about +z with Omega = (0, 0, 2 pi n)
(counter-clockwise seen from +z: a wall point at angle theta moves to larger theta;
angles are measured from +x towards +y). A point p of the wall moves with
u = Omega x p = (-Omega p_y, Omega p_x, 0) [m/s]. The wall is at rest before step
``step_rot`` (settling); from then on its angle is phase(t) = phase0 + Omega (t - t_rot)
(:func:`wall_motion`).

Smooth wall: a particle of radius a at distance r from the axis overlaps the cylinder
(radius R) by delta = r + a - R; the normal is radially outwards, the contact point
p = x + (a - delta/2) n. The wall is a body of infinite mass with the particle's own
stiffnesses (pair k_n/2, k_t/2) and the particles' mu, eta_n, eta_t (our choice; the
paper does not say).

Rougheners: ``n_r`` lines of M = L/d_r spheres of diameter d_r, centres on the cylinder
surface (radius R) at angles theta_k = phase + 2 pi k / n_r and axial positions
z_m = (m + 1/2) d_r, m = 0..M-1, periodic with L. They are exact spheres of infinite
mass with the particle law (stiffness k_n of a particle, so pair k_n/2), handled
analytically instead of as particles: for a particle only the two lines nearest to its
angle and the three spheres nearest to its z on each line can be touched, which
:func:`rotdisp.dem.params.DEMParams` guarantees by geometry checks
(R sin(2 pi/n_r) >= a_max + d_r/2 and 1.5 d_r >= a_max + d_r/2). Each particle has
:data:`ROUGH_SLOTS` history slots keyed by the roughener id k M + m.

Both kinds of contact go through :func:`rotdisp.dem.contact.contact` with body j the
rigidly rotating wall: v_j = u(p), omega_j = 0, a_j = 0 (its material velocity at the
contact point carries the whole rotation).

Kernel records: :class:`Cylinder` (geometry and motion of the wall), and the wall's
:class:`~rotdisp.dem.contact.ContactLaw`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)
from rotdisp.dem.contact import contact, damping, particle
from rotdisp.dem.neighbour import nearest_image

#: tangential-history slots per particle for roughener contacts (2 lines x 3 spheres)
ROUGH_SLOTS = 6


class Cylinder(NamedTuple):
    """Geometry and motion of the wall (kernel record; ints and floats as annotated)."""

    radius: float  #: R [m]
    length: float  #: periodic cell length L [m]
    omega: float  #: angular velocity once rotating [rad/s]
    phase0: float  #: angle of roughener line 0 at rotation start [rad]
    step_rot: int  #: first step with the wall rotating [1]
    n_r: int  #: roughener lines [1]
    n_line: int  #: spheres per roughener line, L / d_r [1]
    d_r: float  #: roughener diameter [m]


@njit(cache=True)
def wall_motion(cyl, step, dt):
    """(Omega(t_n), phase(t_n)) [rad/s, rad] of the wall at global step ``step`` (module docstring)."""
    if step >= cyl.step_rot:
        return cyl.omega, cyl.phase0 + cyl.omega * ((step - cyl.step_rot) * dt)
    return 0.0, cyl.phase0


@njit(cache=True, fastmath={"contract"})
def wall_velocity(omega, x, y):
    """Velocity (vx, vy, vz) [m/s] of the rigidly rotating wall at the point (x, y, .): Omega x r."""
    return -omega * y, omega * x, 0.0


@njit(cache=True, fastmath={"contract"})
def roughener_centre(k, m, n_r, d_r, radius, phase):
    """Centre (x, y, z) [m] of sphere m of roughener line k at wall phase ``phase`` [rad]."""
    th = phase + 2.0 * math.pi * k / n_r
    return radius * math.cos(th), radius * math.sin(th), (m + 0.5) * d_r


@njit(cache=True, inline="always", fastmath={"contract"})
def rotate_line(cp, sp, bc, bs):
    """(cos, sin) of a roughener line's angle 2 pi k / n_r + phase from bc, bs = cos, sin of 2 pi k / n_r
    and cp, sp = cos, sin of the phase (the angle sum formulas)."""
    return cp * bc - sp * bs, sp * bc + cp * bs


#: bound [rad] on the error of :func:`fast_atan2` (measured: 2.0e-4 rad), with a margin
ATAN_TOL = 1.0e-3


@njit(cache=True, fastmath={"contract"})
def fast_atan2(y, x):
    """atan2(y, x) [rad] to within 2.0e-4 rad (degree-7 odd polynomial on [0, 1], octant reduction).

    Only picks the candidate roughener lines; contacts themselves use exact distances. The
    coefficients are a least-maximum-error fit of atan(t)/t on [0, 1] by a cubic in t^2 (a
    standard approximation; its bound is checked by tests/test_dem_walls.py).
    """
    ax = abs(x)
    ay = abs(y)
    if ax >= ay:
        t = ay / ax if ax > 0.0 else 0.0
    else:
        t = ax / ay
    t2 = t * t
    p = t * (0.99931656 + t2 * (-0.32228674 + t2 * (0.14903308 - 0.040864 * t2)))
    if ay > ax:
        p = 0.5 * math.pi - p
    if x < 0.0:
        p = math.pi - p
    if y < 0.0:
        p = -p
    return p


@njit(cache=True, fastmath={"contract"})
def wall_contact(dlt, normal, a, x, y, v, w, omega, h, m, law):
    """One contact with the rotating wall or a roughener: body j moves with Omega x p at the contact point p.

    Overlap dlt [m] along the unit ``normal`` (nx, ny, nz) from the particle's centre (x, y) [m] (radius a
    [m]) to the wall; the particle's velocity v and angular velocity w (3-tuples) [m/s, rad/s]; the wall's
    angular velocity omega [rad/s]; the spring history h (h0, h1, h2) [m]. The wall's mass is infinite,
    so m_ij is the particle's mass m [kg]. Returns the force
    (fx, fy, fz) [N] and torque (tx, ty, tz) [N m] on the particle and the updated spring
    history (hx, hy, hz) [m].
    """
    nx, ny, nz = normal
    vx, vy, vz = v
    wx, wy, wz = w
    h0, h1, h2 = h
    lev = a - 0.5 * dlt
    ux, uy, uz = wall_velocity(omega, x + lev * nx, y + lev * ny)
    fx, fy, fz, tx, ty, tz, _, _, _, hx, hy, hz = contact(
        dlt,
        nx,
        ny,
        nz,
        lev,
        0.0,
        vx - ux,
        vy - uy,
        vz - uz,
        wx,
        wy,
        wz,
        0.0,
        0.0,
        0.0,
        h0,
        h1,
        h2,
        damping(m, law.k_n),
        law,
    )
    return fx, fy, fz, tx, ty, tz, hx, hy, hz


@njit(cache=True, inline="always", fastmath={"contract"})
def add6(fx, fy, fz, tx, ty, tz, cfx, cfy, cfz, ctx, cty, ctz):
    """The force and torque sums (fx, fy, fz, tx, ty, tz) with one contact's (cfx, ..., ctz) added [N, N m]."""
    return fx + cfx, fy + cfy, fz + cfz, tx + ctx, ty + cty, tz + ctz


@njit(cache=True)
def drop_roughener_springs(i, rid, rhist):
    """Free every roughener slot of particle i (rid -1, history zero): its contacts have ended."""
    for s in range(ROUGH_SLOTS):
        if rid[i, s] >= 0:
            rid[i, s] = -1
            rhist[i, s, 0] = 0.0
            rhist[i, s, 1] = 0.0
            rhist[i, s, 2] = 0.0


@njit(cache=True, fastmath={"contract"})
def wall_forces(
    x, y, z, vx, vy, vz, wx, wy, wz, a, m, i, whist, rid, rhist, cyl, omega, phase, ccos, csin, law, scratch
):
    """Force and torque (fx, fy, fz, tx, ty, tz) of wall and rougheners on one particle.

    Particle: centre (x, y, z) with z in [0, L) [m], velocity [m/s], angular velocity
    [rad/s], radius a [m], mass m [kg], index i. whist (N, 3) wall spring histories [m];
    rid (N, ROUGH_SLOTS) int64 roughener ids (-1: free) and rhist (N, ROUGH_SLOTS, 3) their
    histories; row i is updated in place (whole arrays and an index: no per-particle array
    views). ``cyl`` a :class:`Cylinder`; the wall's current angular velocity omega [rad/s]
    and phase [rad] (angle of roughener line 0, reduced to [0, 2 pi): the candidate lines are
    the same for any phase + 2 pi m, only found faster), ccos, csin (n_r,) cos and sin of the
    current line angles; ``law`` the wall's :class:`~rotdisp.dem.contact.ContactLaw`;
    ``scratch`` (2 * ROUGH_SLOTS,) float64 work space.
    """
    radius = cyl.radius
    n_r = cyl.n_r
    n_line = cyl.n_line
    d_r = cyl.d_r
    v = (vx, vy, vz)
    w = (wx, wy, wz)
    fx = 0.0
    fy = 0.0
    fz = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    r2 = x * x + y * y
    b = 0.5 * d_r
    reach = radius - a - b
    if n_r == 0 or (reach > 0.0 and r2 <= reach * reach):
        drop_roughener_springs(i, rid, rhist)
    else:
        # candidate spheres: two nearest lines x three nearest spheres
        dth = 2.0 * math.pi / n_r
        # with the phase in [0, 2 pi) (the caller reduces it) u is within a turn of 0 and
        # the line numbers wrap by adding n_r once, without integer division
        u = (fast_atan2(y, x) - phase) / dth
        # lines k0 = floor(u) and k0 + 1 bracket the particle; with the approximate angle
        # (error < ATAN_TOL / dth in u) scan floor(u - tol) .. floor(u + tol) + 1 (2 or 3 lines)
        tol = ATAN_TOL / dth
        k_lo = int(math.floor(u - tol))
        k_hi = int(math.floor(u + tol)) + 1
        mc = int(math.floor(z / d_r))
        ncont = 0
        for kk in range(k_lo, k_hi + 1):
            k = kk
            while k < 0:
                k += n_r
            while k >= n_r:
                k -= n_r
            cxk = radius * ccos[k]
            cyk = radius * csin[k]
            ddx = cxk - x
            ddy = cyk - y
            rxy2 = ddx * ddx + ddy * ddy
            if rxy2 >= (a + b) * (a + b):
                continue
            for dm in range(-1, 2):
                mm = mc + dm
                ddz = (mm + 0.5) * d_r - z
                dist2 = rxy2 + ddz * ddz
                if dist2 >= (a + b) * (a + b):
                    continue
                ident = k * n_line + (mm + n_line if mm < 0 else mm - n_line if mm >= n_line else mm)
                scratch[ncont] = ident
                ncont += 1
        # free slots whose contact ended
        for s in range(ROUGH_SLOTS):
            if rid[i, s] >= 0:
                keep = False
                for q in range(ncont):
                    if scratch[q] == rid[i, s]:
                        keep = True
                        break
                if not keep:
                    rid[i, s] = -1
                    rhist[i, s, 0] = 0.0
                    rhist[i, s, 1] = 0.0
                    rhist[i, s, 2] = 0.0
        for q in range(ncont):
            ident = int(scratch[q])
            slot = -1
            for s in range(ROUGH_SLOTS):
                if rid[i, s] == ident:
                    slot = s
                    break
            if slot < 0:
                for s in range(ROUGH_SLOTS):
                    if rid[i, s] < 0:
                        slot = s
                        rid[i, s] = ident
                        break
            k = ident // n_line
            mm = ident % n_line
            # nearest periodic image of the sphere's z
            zc = (mm + 0.5) * d_r
            ddz = zc - z
            span = n_line * d_r
            ddz = nearest_image(ddz, span)
            ddx = radius * ccos[k] - x
            ddy = radius * csin[k] - y
            dist = math.sqrt(ddx * ddx + ddy * ddy + ddz * ddz)
            dlt = a + b - dist
            inv = 1.0 / dist
            normal = (ddx * inv, ddy * inv, ddz * inv)
            h = (rhist[i, slot, 0], rhist[i, slot, 1], rhist[i, slot, 2])
            cfx, cfy, cfz, ctx, cty, ctz, hx, hy, hz = wall_contact(dlt, normal, a, x, y, v, w, omega, h, m, law)
            rhist[i, slot, 0] = hx
            rhist[i, slot, 1] = hy
            rhist[i, slot, 2] = hz
            fx, fy, fz, tx, ty, tz = add6(fx, fy, fz, tx, ty, tz, cfx, cfy, cfz, ctx, cty, ctz)
    # smooth cylinder
    r = math.sqrt(r2)
    dlt = r + a - radius
    if dlt > 0.0 and r > 0.0:
        inv = 1.0 / r
        normal = (x * inv, y * inv, 0.0)
        h = (whist[i, 0], whist[i, 1], whist[i, 2])
        cfx, cfy, cfz, ctx, cty, ctz, hx, hy, hz = wall_contact(dlt, normal, a, x, y, v, w, omega, h, m, law)
        whist[i, 0] = hx
        whist[i, 1] = hy
        whist[i, 2] = hz
        fx, fy, fz, tx, ty, tz = add6(fx, fy, fz, tx, ty, tz, cfx, cfy, cfz, ctx, cty, ctz)
    else:
        whist[i, 0] = 0.0
        whist[i, 1] = 0.0
        whist[i, 2] = 0.0
    return fx, fy, fz, tx, ty, tz


@njit(cache=True, inline="always", fastmath={"contract"})
def particle_wall(
    x, y, z, vx, vy, vz, wx, wy, wz, a, m, i, whist, rid, rhist, cyl, omega, phase, ccos, csin, law, scratch
):
    """:func:`wall_forces` of a particle within reach of the wall (r > R - a - d_r/2); zero for the others,
    which only drop stale wall and roughener springs (rare writes: the slots are read-only otherwise).

    Arguments as :func:`wall_forces` takes them; returns (fx, fy, fz, tx, ty, tz) [N, N m].
    """
    half_dr = 0.5 * cyl.d_r if cyl.n_r > 0 else 0.0
    reach = cyl.radius - a - half_dr  # inside this radius nothing of the wall is touched
    if reach < 0.0 or x * x + y * y > reach * reach:
        return wall_forces(
            x, y, z, vx, vy, vz, wx, wy, wz, a, m, i, whist, rid, rhist, cyl, omega, phase, ccos, csin, law, scratch
        )
    if whist[i, 0] != 0.0 or whist[i, 1] != 0.0 or whist[i, 2] != 0.0:
        whist[i, 0] = 0.0
        whist[i, 1] = 0.0
        whist[i, 2] = 0.0
    drop_roughener_springs(i, rid, rhist)
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline="always", fastmath={"contract"})
def wall_of_particle(i, pos, vel, omg, radius, mass, whist, rid, rhist, cyl, omega, phase, ccos, csin, law, scratch):
    """:func:`particle_wall` of particle i of the arrays pos, vel, omg (N, 3), radius, mass (N,) [SI]; the
    other arguments as :func:`wall_forces` takes them."""
    x, y, z, vx, vy, vz, wx, wy, wz, a = particle(pos, vel, omg, radius, i)
    return particle_wall(
        x, y, z, vx, vy, vz, wx, wy, wz, a, mass[i], i, whist, rid, rhist, cyl, omega, phase, ccos, csin, law, scratch
    )


def line_angles(n_r: int, phase: float) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of the roughener line angles phase + 2 pi k / n_r (numpy, for callers/tests)."""
    th = phase + 2.0 * np.pi * np.arange(n_r) / max(n_r, 1)
    return np.cos(th), np.sin(th)
