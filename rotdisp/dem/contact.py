"""Scalar contact law of the paper (Section 3, Eqs. 16-17): one contact in, force out.

The same law serves particle-particle, particle-roughener and particle-wall contacts
(as LAMMPS' GRANULAR package does), so wall physics cannot drift from pair physics.

Symbols (SI): ``n`` unit normal from body i towards body j (for the wall: radially
outwards); overlap delta_n = r_i + r_j - |x_j - x_i| > 0 [m]; ``v`` velocity of i relative
to j at the contact point [m/s]; m_ij effective mass (1/m_ij = 1/m_i + 1/m_j, m_j = inf for
walls) [kg]; k_n, k_t pair stiffnesses (1/k_ij = 1/k_i + 1/k_j) [N/m].

Normal force (Eq. 16), magnitude along -n on i, never attractive::

    F_n = max(0, k_n delta_n - 2 eta_n sqrt(m_ij k_n) v_n),   v_n = -(v . n) = -d(delta_n)/dt

(v_n in Eq. 16 is the separation speed, so the dashpot resists approach and separation).

Tangential force (Eq. 17): with v_t = v - (v . n) n and the spring history
delta_t = integral v_t dt, kept in the current tangent plane (each evaluation first
rotates the stored delta_t into the plane normal to n, preserving its length, then adds
v_t dt -- first-order in dt like LAMMPS' ``linear_history``)::

    F_t* = -k_t delta_t - 2 eta_t sqrt(m_ij k_n) v_t
    F_t  = F_t*                              if |F_t*| <= mu k_n delta_n
    F_t  = mu k_n delta_n F_t*/|F_t*|        otherwise (sliding), and then
    delta_t = -(F_t + 2 eta_t sqrt(m_ij k_n) v_t) / k_t

The Coulomb cap uses the elastic normal force mu k_n delta_n exactly as Eq. 17 writes it
(not mu F_n); both dashpots use sqrt(m_ij k_n,ij). The reset of delta_t on sliding keeps
the spring consistent with the capped force (LAMMPS' rule), so a sliding contact that
stops sticking does not spring back.

Force on i: F = -F_n n + F_t; on j: -F. Torques: a_i n x F_t on i and a_j n x F_t on j,
with lever arms a = r - delta_n / 2 (distance from centre to the contact point).
"""
from __future__ import annotations

import math

from numba import njit

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)


@njit(cache=True, fastmath={"contract"})
def contact_force(delta, nx, ny, nz, vx, vy, vz, hx, hy, hz, m_eff, k_n, k_t, eta_n, eta_t, mu, dt):
    """One contact of Eqs. 16-17.

    Parameters: overlap ``delta`` > 0 [m]; unit normal (nx, ny, nz) from i to j [1];
    relative contact velocity (vx, vy, vz) of i with respect to j [m/s]; stored tangential
    history (hx, hy, hz) [m]; m_eff [kg]; k_n, k_t [N/m]; eta_n, eta_t, mu [1]; dt [s].

    Returns (fx, fy, fz, tx, ty, tz, hx, hy, hz): total force on i [N], its tangential part
    F_t [N] (for torques) and the updated history [m].
    """
    damp = 2.0 * math.sqrt(m_eff * k_n)
    vn = vx * nx + vy * ny + vz * nz  # approach speed d(delta)/dt
    fn = k_n * delta + eta_n * damp * vn
    if fn < 0.0:
        fn = 0.0
    # tangential velocity
    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    # rotate history into the current tangent plane, preserving its length
    h2 = hx * hx + hy * hy + hz * hz
    if h2 > 0.0:
        hn = hx * nx + hy * ny + hz * nz
        hx -= hn * nx
        hy -= hn * ny
        hz -= hn * nz
        p2 = hx * hx + hy * hy + hz * hz
        if p2 > 0.0:
            s = math.sqrt(h2 / p2)
            hx *= s
            hy *= s
            hz *= s
    hx += vtx * dt
    hy += vty * dt
    hz += vtz * dt
    ct = eta_t * damp
    tx = -k_t * hx - ct * vtx
    ty = -k_t * hy - ct * vty
    tz = -k_t * hz - ct * vtz
    cap = mu * k_n * delta
    t2 = tx * tx + ty * ty + tz * tz
    if t2 > cap * cap:
        s = cap / math.sqrt(t2)
        tx *= s
        ty *= s
        tz *= s
        hx = -(tx + ct * vtx) / k_t
        hy = -(ty + ct * vty) / k_t
        hz = -(tz + ct * vtz) / k_t
    return (-fn * nx + tx, -fn * ny + ty, -fn * nz + tz, tx, ty, tz, hx, hy, hz)
