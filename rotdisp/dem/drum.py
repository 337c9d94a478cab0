"""Kernel constants of one drum: the named records the compiled step loop takes.

:func:`drum_of` turns :class:`~rotdisp.dem.params.DEMParams` (paper Table 1) into a
:class:`Drum`, a namedtuple of records that numba passes by value:

- ``wall`` -- :class:`~rotdisp.dem.walls.Cylinder`: radius R [m], cell length L [m],
  Omega = 2 pi n [rad/s] from step ``step_rot`` on, roughener layout (n_r lines of
  L/d_r spheres of diameter d_r [m]) and phase0 [rad];
- ``pair``, ``wall_law`` -- :class:`~rotdisp.dem.contact.ContactLaw` (Eqs. 16-17) of
  particle-particle and of particle-wall/roughener contacts: pair stiffnesses from the
  mixing rule 1/k_ij = 1/k_i + 1/k_j; the wall and rougheners use the particle's own
  k_n, k_t (so the same pair k_n/2, k_t/2 as two particles), mu, eta_n, eta_t;
- ``gravity`` (0, -g cos beta, g sin beta) [m/s^2], time step ``dt`` [s], Verlet ``skin`` [m];
- ``chunk`` -- particles per work chunk of the force loop (:mod:`rotdisp.dem.forces`): the
  parallel decomposition, a function of N and this number only, never of the thread count.
  Results depend on it bitwise (summation order), so a run keeps it fixed.
"""

from __future__ import annotations

from typing import NamedTuple

from rotdisp.dem.contact import ContactLaw, contact_law
from rotdisp.dem.forces import CHUNK
from rotdisp.dem.params import DEMParams
from rotdisp.dem.walls import Cylinder


class Drum(NamedTuple):
    """Everything constant of one run that the kernels read (module docstring)."""

    wall: Cylinder  #: geometry and motion of the wall
    pair: ContactLaw  #: particle-particle contacts
    wall_law: ContactLaw  #: particle-wall and particle-roughener contacts
    gravity: tuple  #: (gx, gy, gz) [m/s^2]
    dt: float  #: time step [s]
    skin: float  #: Verlet skin [m]
    chunk: int  #: particles per work chunk [1]


def drum_of(p: DEMParams, step_rot: int = 0, chunk: int = CHUNK) -> Drum:
    """Kernel records from parameters; the wall rotates from global step ``step_rot`` on."""
    wall = Cylinder(
        radius=float(p.radius),
        length=float(p.length),
        omega=float(p.omega),
        phase0=float(p.roughener_phase0),
        step_rot=int(step_rot),
        n_r=int(p.n_rougheners),
        n_line=int(p.rougheners_per_line),
        d_r=float(p.roughener_diameter),
    )
    law = contact_law(p.k_n_pair, p.k_t_pair, p.eta_n, p.eta_t, p.mu, p.dt)
    if not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk = {chunk!r} is out of range: allowed an integer >= 1 [particles]")
    return Drum(
        wall=wall,
        pair=law,
        wall_law=law,
        gravity=tuple(float(g) for g in p.gravity),
        dt=float(p.dt),
        skin=float(p.skin),
        chunk=chunk,
    )
