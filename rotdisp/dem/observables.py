"""Observables of a DEM state or frame: kinetic energy, rough bed figures, the bed's rotation with the wall.

Symbols (SI unless noted): m, I mass [kg] and moment of inertia [kg m^2]; v, omega
[m/s, rad/s]; x, y cross-section coordinates of the particle centres [m] (frame of
:mod:`rotdisp.dem.walls`); R, L cylinder radius and cell length [m]; fill [1];
psi surface angle in a cross-section and gamma angle of repose [degree], related by
Eq. 3 of the paper (evaluated by :func:`rotdisp.geometry.gamma_from_psi`, the one home
of Eqs. 3-5); beta inclination of the axis [degree]. The kinetic energy::

    E_kin = sum_i (m_i |v_i|^2 + I_i |omega_i|^2) / 2                 [J]

The rotation ratio of the particles at radii r in [r_min, r_max) (the wall turns at Omega [rad/s],
its velocity Omega x r = (-Omega y, Omega x, 0), :func:`rotdisp.dem.walls.wall_velocity`)::

    s = < (x v_y - y v_x) / r^2 > / Omega                            [1]

the mean over particle-frames of a particle's angular velocity about the axis: 1 where the bed turns
with the wall (rolling or cascading regime), below 1 where it slips (the slipping and slumping
regimes of a smooth wall), 0 for a bed at rest.

Numpy only (no kernels).
"""

from __future__ import annotations

import math

import numpy as np

from rotdisp import geometry
from rotdisp.dem.state import DEMState


def kinetic_energy(state: DEMState) -> float:
    """Translational plus rotational kinetic energy [J]."""
    return float(0.5 * (state.mass * (state.vel**2).sum(1)).sum() + 0.5 * (state.inertia * (state.omg**2).sum(1)).sum())


def bed_figures(
    x: np.ndarray, y: np.ndarray, n_particles: int, radius: float, length: float, beta_deg: float, bin_size: float
) -> tuple[float, float, float]:
    """Rough bed figures of one frame: (fill, psi [degree], gamma [degree]).

    fill = N / (nu pi R^2 L): nu, the number density in the bed interior, is the median count
    of the square bins (edge ``bin_size``) whose 3x3 neighbourhood is occupied, per bin
    volume; the looser packing at the wall makes this a slight underestimate. psi: for a
    flat surface the bed centroid lies on the chord's perpendicular through the axis, so
    psi = atan2(x_c, -y_c) (surface angle in the cross-section), and gamma from Eq. 3,
    cos gamma = cos psi cos beta, even in psi and beta (a bed tilted the other way, or an
    axis inclined the other way, has the same steepest slope); gamma is NaN when
    |psi| >= 90 degree (the centroid is not below the axis: no bed surface).
    """
    nb = int(np.ceil(2 * radius / bin_size))
    h, _, _ = np.histogram2d(x, y, bins=nb, range=[[-radius, radius], [-radius, radius]])
    occ = h > 0
    pad = np.pad(occ, 1)
    interior = np.ones_like(occ)
    for a in range(3):
        for b in range(3):
            interior &= pad[a : a + nb, b : b + nb]
    if interior.sum() == 0:
        fill = float("nan")
    else:
        nu = np.median(h[interior]) / (bin_size**2 * length)
        fill = n_particles / (nu * math.pi * radius**2 * length)
    psi = math.degrees(math.atan2(float(np.mean(x)), -float(np.mean(y))))
    gamma = geometry.gamma_from_psi(abs(beta_deg), abs(psi)) if abs(psi) < 90.0 else float("nan")
    return fill, psi, float(gamma)


def rotation_ratio(
    x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray, omega: float, r_min: float, r_max: float
) -> float:
    """The rotation ratio s (module docstring) of the particle-frames at radii r in [r_min, r_max) [m],
    from centres x, y [m] and velocities vx, vy [m/s] (arrays of one shape, e.g. (frames, N)); omega the
    wall's angular velocity [rad/s] (non-zero). NaN if no particle-frame lies in the range."""
    if not omega:
        raise ValueError(f"omega = {omega!r} is out of range: allowed a non-zero angular velocity [rad/s]")
    if not 0.0 <= r_min < r_max:
        raise ValueError(f"r_min, r_max = {r_min!r}, {r_max!r} are out of range: allowed 0 <= r_min < r_max [m]")
    x, y, vx, vy = (np.asarray(a, np.float64) for a in (x, y, vx, vy))
    r2 = x * x + y * y
    inside = (r2 >= r_min * r_min) & (r2 < r_max * r_max) & (r2 > 0.0)
    if not inside.any():
        return float("nan")
    w = (x[inside] * vy[inside] - y[inside] * vx[inside]) / r2[inside]
    return float(w.mean() / omega)
