"""Dynamic state of the DEM: N spheres with their histories, and the renumbering kernel.

Symbols and units (SI): x (pos) centre [m], z in [0, L) with periodic image count
(image) so that z + image L is the unwrapped axial position; v (vel) [m/s]; omega (omg)
[rad/s]; d (diameter) [m]; m = rho pi d^3 / 6 [kg]; I = m d^2 / 10 [kg m^2] (solid sphere).
The third-order Adams-Bashforth integrator (:mod:`rotdisp.dem.integrate`) keeps v, a and
alpha of the two previous steps; the contact law (:mod:`rotdisp.dem.contact`, Eq. 17)
keeps one tangential spring delta_t [m] per pair, per wall contact and per roughener
contact.

:class:`DEMState` holds everything a step needs, so a checkpoint of it restarts a run
bit for bit. Memory is O(N): the state takes 500 + 28 cap bytes per particle for a
neighbour-row capacity ``cap`` (16 at first, grown on overflow); the step loop's work space
adds about 24 + 54 (1 + h) bytes (the force windows, h their overlap: about one axial slab
per chunk, ~1 in the paper's drum; :mod:`rotdisp.dem.forces`), a list rebuild briefly
28 cap + 30 more (``benchmarks/dem_scaling.py`` measures it).

The compiled step loop takes the arrays as one :class:`KernelArrays` record (a
namedtuple of arrays, with the derived radius, 1/m and 1/I) built by
:meth:`DEMState.kernel_arrays`; :func:`renumber` permutes every per-particle array of it.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)
from rotdisp.dem.params import MAX_PARTICLES
from rotdisp.dem.walls import ROUGH_SLOTS

#: initial neighbour-row capacity (half list); grown by the driver on overflow
INITIAL_CAPACITY = 16


@dataclass
class DEMState:
    """Complete dynamic state of N spheres (SI units); arrays are C-contiguous.

    pos, vel, omg (N, 3): centre [m] (z in [0, L)), velocity [m/s], angular velocity
    [rad/s]; image (N,) int64 periodic images (unwrapped z = z + image L); diameter, mass,
    inertia (N,) [m, kg, kg m^2]; hv, ha, hal (N, 2, 3) AB3 history of v, a, alpha at steps
    n-1, n-2; nbr (N, cap) int32, nn (N,) int32 half Verlet list; phist (N, cap, 3) pair
    spring histories [m]; ref (N, 3) unwrapped positions at the last build [m]; whist (N, 3)
    wall spring histories; rid (N, ROUGH_SLOTS) int64 roughener ids (-1 free), rhist
    (N, ROUGH_SLOTS, 3);
    pid (N,) int64 particle identity (the engine renumbers particles in space-filling order
    every SORT_EVERY builds; row k is particle pid[k], see :meth:`by_id`); step: steps taken
    since t = 0; n_builds: neighbour-list builds.
    """

    pos: np.ndarray
    vel: np.ndarray
    omg: np.ndarray
    image: np.ndarray
    diameter: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    hv: np.ndarray
    ha: np.ndarray
    hal: np.ndarray
    nbr: np.ndarray
    nn: np.ndarray
    phist: np.ndarray
    ref: np.ndarray
    whist: np.ndarray
    rid: np.ndarray
    rhist: np.ndarray
    pid: np.ndarray
    step: int = 0
    n_builds: int = 0

    @property
    def n(self) -> int:
        """Number of particles N."""
        return self.pos.shape[0]

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array field by name (for checkpoints)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}

    def by_id(self, a: np.ndarray) -> np.ndarray:
        """Per-particle array ``a`` (rows in engine order) reordered by particle identity."""
        out = np.empty_like(a)
        out[self.pid] = a
        return out

    def z_unwrapped(self, length: float) -> np.ndarray:
        """True axial positions z + image L [m]."""
        return self.pos[:, 2] + self.image * length

    def kernel_arrays(self) -> KernelArrays:
        """The arrays as the step loop takes them (shared, not copied), plus radius, 1/m, 1/I."""
        return KernelArrays(
            **self.arrays(), radius=0.5 * self.diameter, inv_mass=1.0 / self.mass, inv_inertia=1.0 / self.inertia
        )


#: Every :class:`DEMState` array (same names and units) and the derived per-particle
#: radius = d/2 [m], inv_mass = 1/m [1/kg], inv_inertia = 1/I [1/(kg m^2)]
KernelArrays = namedtuple(
    "KernelArrays", [f.name for f in fields(DEMState) if f.type == "np.ndarray"] + ["radius", "inv_mass", "inv_inertia"]
)


def make_state(pos, diameter, rho, vel=None, omg=None, capacity=INITIAL_CAPACITY) -> DEMState:
    """A state at rest (unless vel/omg given) with no neighbour list yet (built on the first step)."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    n = pos.shape[0]
    if n > MAX_PARTICLES:
        raise ValueError(f"n = {n} particles is out of range: at most {MAX_PARTICLES} (int32 neighbour indices)")
    diameter = np.ascontiguousarray(diameter, dtype=np.float64)
    mass = rho * np.pi * diameter**3 / 6.0
    z = lambda *shape: np.zeros(shape, np.float64)  # noqa: E731
    return DEMState(
        pos=pos,
        vel=z(n, 3) if vel is None else np.ascontiguousarray(vel, dtype=np.float64).copy(),
        omg=z(n, 3) if omg is None else np.ascontiguousarray(omg, dtype=np.float64).copy(),
        image=np.zeros(n, np.int64),
        diameter=diameter,
        mass=mass,
        inertia=mass * diameter**2 / 10.0,
        hv=z(n, 2, 3),
        ha=z(n, 2, 3),
        hal=z(n, 2, 3),
        nbr=np.zeros((n, capacity), np.int32),
        nn=np.zeros(n, np.int32),
        phist=z(n, capacity, 3),
        ref=np.full((n, 3), 1e30),
        whist=z(n, 3),
        rid=np.full((n, ROUGH_SLOTS), -1, np.int64),
        rhist=z(n, ROUGH_SLOTS, 3),
        pid=np.arange(n, dtype=np.int64),
    )


def grow_capacity(state: DEMState, capacity: int) -> None:
    """Enlarge the neighbour rows to ``capacity``, keeping the list and its histories."""
    n, cap = state.nbr.shape
    nbr = np.zeros((n, capacity), np.int32)
    phist = np.zeros((n, capacity, 3))
    nbr[:, :cap] = state.nbr
    phist[:, :cap] = state.phist
    state.nbr, state.phist = nbr, phist


@njit(cache=True)
def _permute(a, order):
    tmp = a.copy()
    for k in range(order.shape[0]):
        a[k] = tmp[order[k]]


@njit(cache=True)
def renumber(order, s):
    """Renumber particles of the :class:`KernelArrays` ``s``: new particle k is old particle order[k].

    Every per-particle array is permuted in place and the neighbour list remapped.
    """
    n = order.shape[0]
    inv = np.empty(n, np.int64)
    for k in range(n):
        inv[order[k]] = k
    for a in (s.pos, s.vel, s.omg, s.ref, s.whist):
        _permute(a, order)
    for a in (s.diameter, s.mass, s.inertia, s.radius, s.inv_mass, s.inv_inertia):
        _permute(a, order)
    for a in (s.hv, s.ha, s.hal, s.rhist, s.phist):
        _permute(a, order)
    _permute(s.image, order)
    _permute(s.rid, order)
    _permute(s.pid, order)
    nbr = s.nbr
    nn = s.nn
    _permute(nbr, order)
    _permute(nn, order)
    for k in range(n):
        for q in range(nn[k]):
            nbr[k, q] = inv[nbr[k, q]]
