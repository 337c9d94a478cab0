"""One contact model for every contact (paper Section 3, Eqs. 16-17): kinematics, law, torques.

Particle-particle, particle-roughener and particle-wall contacts all go through
:func:`contact` (as LAMMPS' GRANULAR ``granular_model.cpp`` serves pairs and walls), so
wall physics cannot drift from pair physics. Two layers:

- :func:`contact_force` -- the law itself: scalars in, scalars out, no allocation (the
  shape a CUDA device function needs);
- :func:`contact` -- the contact-point kinematics around it (relative velocity including
  rotation) and the torques on both bodies.

Symbols (SI): body i (a particle) touches body j (particle, roughener sphere or wall);
``n`` unit normal from i towards j (for the wall: radially outwards); overlap
delta_n = r_i + r_j - |x_j - x_i| > 0 [m]; lever arms a_i, a_j: distances from the
centres to the contact point, a = r - delta_n / 2 [m] (a_j = 0 for the wall);
v_i, omega_i velocity [m/s] and angular velocity [rad/s]; for body j either its centre
velocity v_j and omega_j (particles) or the velocity u_j of its material at the contact
point with omega_j = 0, a_j = 0 (walls and rougheners, rigidly rotating); m_ij effective
mass (1/m_ij = 1/m_i + 1/m_j, m_j = inf for walls) [kg]; k_n, k_t pair stiffnesses
(1/k_ij = 1/k_i + 1/k_j) [N/m]; eta_n, eta_t damping factors [1]; mu friction
coefficient [1]; dt time step [s].

Kinematics: velocity of i relative to j at the contact point::

    v = (v_i - v_j) + (a_i omega_i + a_j omega_j) x n,   v_t = v - (v . n) n

Normal force (Eq. 16), magnitude along -n on i, never attractive::

    F_n = max(0, k_n delta_n - 2 eta_n sqrt(m_ij k_n) v_n),   v_n = -(v . n) = -d(delta_n)/dt

(v_n in Eq. 16 is the separation speed, so the dashpot resists approach and separation).

Tangential force (Eq. 17): with the spring history delta_t = integral v_t dt, kept in
the current tangent plane (each evaluation first rotates the stored delta_t into the
plane normal to n, preserving its length, then adds v_t dt -- first-order in dt like
LAMMPS' ``linear_history``)::

    F_t* = -k_t delta_t - 2 eta_t sqrt(m_ij k_n) v_t
    F_t  = F_t*                              if |F_t*| <= mu k_n delta_n
    F_t  = mu k_n delta_n F_t*/|F_t*|        otherwise (sliding), and then
    delta_t = -(F_t + 2 eta_t sqrt(m_ij k_n) v_t) / k_t

The Coulomb cap uses the elastic normal force mu k_n delta_n exactly as Eq. 17 writes it
(not mu F_n); both dashpots use sqrt(m_ij k_n,ij). The reset of delta_t on sliding keeps
the spring consistent with the capped force (LAMMPS' rule), so a sliding contact that
stops sticking does not spring back.

Force on i: F = -F_n n + F_t [N]; on j: -F. Torques [N m]: a_i n x F_t on i and
a_j n x F_t on j.

Parameters travel as a :class:`ContactLaw` record (a namedtuple of floats: numba passes
it by value, so named fields cost nothing against positional scalars). The dashpots'
common factor c = 2 sqrt(m_ij k_n,ij) [kg/s] (:func:`damping`) is an argument of the law, computed
by its caller for each touching pair (:func:`rotdisp.dem.forces.pair_contact`, the wall contacts).
(Computing it once per listed pair at each list build and reading it from an (N, cap) array was
measured 2-3 % slower on 2026-12-18: the array's reads cost more than the division and square root.)
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)


class ContactLaw(NamedTuple):
    """Parameters of Eqs. 16-17 for one kind of contact (all floats; see :func:`contact_law`)."""

    k_n: float  #: pair normal stiffness k_n,ij [N/m]
    k_t: float  #: pair tangential stiffness k_t,ij [N/m]
    eta_n: float  #: normal damping factor [1]
    eta_t: float  #: tangential damping factor [1]
    mu: float  #: coefficient of friction [1]
    dt: float  #: time step: the spring history grows by v_t dt per evaluation [s]


def contact_law(k_n: float, k_t: float, eta_n: float, eta_t: float, mu: float, dt: float) -> ContactLaw:
    """A :class:`ContactLaw` with every field a Python float (one compiled specialisation)."""
    return ContactLaw(float(k_n), float(k_t), float(eta_n), float(eta_t), float(mu), float(dt))


@njit(cache=True, inline="always")
def particle(pos, vel, omg, radius, i):
    """Particle i of the arrays pos, vel, omg (N, 3), radius (N,) as the tuple (x, y, z, vx, vy, vz,
    wx, wy, wz, r) that the contacts take (:func:`rotdisp.dem.forces.pair_contact`,
    :func:`rotdisp.dem.walls.wall_of_particle`) [m, m/s, rad/s, m]."""
    return (
        pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2], omg[i, 0], omg[i, 1], omg[i, 2],
        radius[i],
    )  # fmt: skip


@njit(cache=True, fastmath={"contract"})
def damping(m_eff, k_n):
    """The dashpots' factor 2 sqrt(m_ij k_n,ij) [kg/s] of Eqs. 16-17 (m_eff [kg], k_n [N/m])."""
    return 2.0 * math.sqrt(m_eff * k_n)


@njit(cache=True, fastmath={"contract"})
def contact_force(delta, nx, ny, nz, vx, vy, vz, hx, hy, hz, damp, law):
    """The law of one contact, Eqs. 16-17.

    Parameters: overlap ``delta`` > 0 [m]; unit normal (nx, ny, nz) from i to j [1];
    relative contact velocity (vx, vy, vz) of i with respect to j [m/s]; stored tangential
    history (hx, hy, hz) [m]; ``damp`` = :func:`damping` (m_eff, k_n) [kg/s]; ``law`` a
    :class:`ContactLaw`.

    Returns (fx, fy, fz, tx, ty, tz, hx, hy, hz): total force on i [N], its tangential part
    F_t [N] (for torques) and the updated history [m].
    """
    k_n = law.k_n
    k_t = law.k_t
    vn = vx * nx + vy * ny + vz * nz  # approach speed d(delta)/dt
    fn = k_n * delta + law.eta_n * damp * vn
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
    dt = law.dt
    hx += vtx * dt
    hy += vty * dt
    hz += vtz * dt
    ct = law.eta_t * damp
    tx = -k_t * hx - ct * vtx
    ty = -k_t * hy - ct * vty
    tz = -k_t * hz - ct * vtz
    cap = law.mu * k_n * delta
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


@njit(cache=True, fastmath={"contract"})
def contact(delta, nx, ny, nz, a_i, a_j, dvx, dvy, dvz, wix, wiy, wiz, wjx, wjy, wjz, hx, hy, hz, damp, law):
    """Kinematics, law and torques of one contact (module docstring).

    Parameters: overlap ``delta`` [m]; unit normal n from i to j; lever arms a_i, a_j [m];
    (dvx, dvy, dvz) = v_i - v_j [m/s] (v_j: centre velocity of particle j, or the wall's
    velocity at the contact point with omega_j = 0, a_j = 0); omega_i, omega_j [rad/s];
    spring history (hx, hy, hz) [m]; ``damp`` = :func:`damping` (m_eff, k_n) [kg/s]; ``law`` a
    :class:`ContactLaw`.

    Returns (fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, hx, hy, hz): force on i [N] (on j:
    minus it), torques on i and on j [N m], the updated spring history [m].
    """
    sx = a_i * wix + a_j * wjx
    sy = a_i * wiy + a_j * wjy
    sz = a_i * wiz + a_j * wjz
    vx = dvx + (sy * nz - sz * ny)
    vy = dvy + (sz * nx - sx * nz)
    vz = dvz + (sx * ny - sy * nx)
    fx, fy, fz, tx, ty, tz, hx, hy, hz = contact_force(delta, nx, ny, nz, vx, vy, vz, hx, hy, hz, damp, law)
    # n x F_t
    qx = ny * tz - nz * ty
    qy = nz * tx - nx * tz
    qz = nx * ty - ny * tx
    return fx, fy, fz, a_i * qx, a_i * qy, a_i * qz, a_j * qx, a_j * qy, a_j * qz, hx, hy, hz
