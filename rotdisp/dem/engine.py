"""DEM state and time stepping of the rotating drum (paper Section 3).

Layers (each uses only those above it): :mod:`~rotdisp.dem.params` (Table 1),
:mod:`~rotdisp.dem.contact` (Eqs. 16-17), :mod:`~rotdisp.dem.neighbour` (Verlet list),
:mod:`~rotdisp.dem.walls` (cylinder, rougheners), :mod:`~rotdisp.dem.forces`,
:mod:`~rotdisp.dem.integrate` (AB3), this module (state, bed construction, step loop),
:mod:`~rotdisp.dem.simulate` (phases, output, checkpoints, progress).

One step n -> n+1: (1) rebuild the neighbour list if some particle moved more than
skin/2 since the last build (spring histories carried over); (2) forces at t_n with the
wall at angle phase(t_n) and angular velocity Omega(t_n); (3) AB3 update, periodic wrap.
The wall is at rest for steps < ``step_rot`` (settling) and rotates with
Omega = 2 pi n about +z from then on: phase(t) = phase0 + Omega (t - t_rot).

Coordinates and sign conventions: see :mod:`rotdisp.dem.walls` (z downhill along the
axis, x horizontal, gravity (0, -g cos beta, g sin beta), rotation counter-clockwise
seen from +z).

:class:`DEMState` holds everything a step needs, so a checkpoint of it restarts a run
bit for bit. Memory is O(N).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)
from rotdisp.dem.forces import compute_forces
from rotdisp.dem.integrate import N_CHUNKS, integrate, max_displacement2
from rotdisp.dem.neighbour import build, spatial_order, transfer_history
from rotdisp.dem.params import DEMParams
from rotdisp.dem.walls import ROUGH_SLOTS

#: initial neighbour-row capacity (half list); grown by the driver on overflow
INITIAL_CAPACITY = 16
#: renumber particles in spatial order at every SORT_EVERY-th neighbour-list build
SORT_EVERY = 20
#: status codes of :func:`run_block`
OK, OVERFLOW = 0, 1


@dataclass
class DEMState:
    """Complete dynamic state of N spheres (SI units); arrays are C-contiguous.

    pos, vel, omg (N, 3): centre [m] (z in [0, L)), velocity [m/s], angular velocity
    [rad/s]; image (N,) int64 periodic images (unwrapped z = z + image L); diameter, mass,
    inertia (N,) [m, kg, kg m^2]; hv, ha, hal (N, 2, 3) AB3 history of v, a, alpha at steps
    n-1, n-2; nbr (N, cap) int32, nn (N,) int32 half Verlet list; phist (N, cap, 3) pair
    spring histories [m]; ref (N, 3) unwrapped positions at the last build [m]; whist (N, 3)
    wall spring histories; rid (N, ROUGH_SLOTS) int64 roughener ids (-1 free), rhist
    (N, ROUGH_SLOTS, 3); fbuf (N_CHUNKS, N, 6) force/torque buffers (zero between steps);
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
    fbuf: np.ndarray
    pid: np.ndarray
    step: int = 0
    n_builds: int = 0

    @property
    def n(self) -> int:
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


def make_state(pos, diameter, rho, vel=None, omg=None, capacity=INITIAL_CAPACITY) -> DEMState:
    """A state at rest (unless vel/omg given) with no neighbour list yet (built on the first step)."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    n = pos.shape[0]
    diameter = np.ascontiguousarray(diameter, dtype=np.float64)
    mass = rho * np.pi * diameter**3 / 6.0
    z = lambda *shape: np.zeros(shape, np.float64)  # noqa: E731
    return DEMState(
        pos=pos,
        vel=z(n, 3) if vel is None else np.ascontiguousarray(vel, dtype=np.float64).copy(),
        omg=z(n, 3) if omg is None else np.ascontiguousarray(omg, dtype=np.float64).copy(),
        image=np.zeros(n, np.int64), diameter=diameter, mass=mass, inertia=mass * diameter**2 / 10.0,
        hv=z(n, 2, 3), ha=z(n, 2, 3), hal=z(n, 2, 3),
        nbr=np.zeros((n, capacity), np.int32), nn=np.zeros(n, np.int32), phist=z(n, capacity, 3),
        ref=np.full((n, 3), 1e30), whist=z(n, 3), rid=np.full((n, ROUGH_SLOTS), -1, np.int64),
        rhist=z(n, ROUGH_SLOTS, 3), fbuf=z(N_CHUNKS, n, 6), pid=np.arange(n, dtype=np.int64),
    )


@dataclass(frozen=True)
class Drum:
    """Kernel constants of one drum (built from :class:`DEMParams` by :func:`drum_of`)."""

    length: float  #: L [m]
    radius: float  #: R [m]
    omega: float  #: wall angular velocity once rotating [rad/s]
    phase0: float  #: angle of roughener line 0 at rotation start [rad]
    n_r: int  #: roughener lines
    n_line: int  #: spheres per line
    d_r: float  #: roughener diameter [m]
    gravity: tuple  #: (gx, gy, gz) [m/s^2]
    kn_pp: float  #: pair normal stiffness particle-particle [N/m]
    kt_pp: float
    kn_pw: float  #: pair normal stiffness particle-wall and particle-roughener [N/m]
    kt_pw: float
    eta_n: float
    eta_t: float
    mu: float
    dt: float  #: [s]
    skin: float  #: [m]
    step_rot: int  #: first step with the wall rotating


def drum_of(p: DEMParams, step_rot: int = 0) -> Drum:
    """Kernel constants from parameters; wall and rougheners use the particle's k_n, k_t (walls.py)."""
    return Drum(length=p.length, radius=p.radius, omega=p.omega, phase0=p.roughener_phase0,
                n_r=p.n_rougheners, n_line=p.rougheners_per_line, d_r=p.roughener_diameter,
                gravity=p.gravity, kn_pp=p.k_n_pair, kt_pp=p.k_t_pair, kn_pw=p.k_n_pair, kt_pw=p.k_t_pair,
                eta_n=p.eta_n, eta_t=p.eta_t, mu=p.mu, dt=p.dt, skin=p.skin, step_rot=step_rot)


@njit(cache=True)
def _rebuild(pos, radius, image, skin, length, nbr, nn, phist, ref):
    nbr2 = np.empty_like(nbr)  # build and transfer_history write slots k < nn2[i] only
    nn2 = np.empty_like(nn)
    need = build(pos, radius, skin, length, nbr2, nn2)
    if need > nbr.shape[1]:
        return need
    phist2 = np.empty_like(phist)
    transfer_history(nbr, nn, phist, nbr2, nn2, phist2)
    _commit(pos, image, length, nbr, nn, phist, ref, nbr2, nn2, phist2)
    return need


@njit(cache=True, parallel=True)
def _commit(pos, image, length, nbr, nn, phist, ref, nbr2, nn2, phist2):
    """Copy the new list's used slots into the state; slots past a row's end stay zero (clean checkpoints).

    Invariant (kept by every writer of the list): nbr[i, k] = 0 and phist[i, k] = 0 for
    k >= nn[i], so only the old rows' used slots need clearing.
    """
    for i in prange(pos.shape[0]):
        m = nn2[i]
        for k in range(m):
            nbr[i, k] = nbr2[i, k]
            phist[i, k, 0] = phist2[i, k, 0]
            phist[i, k, 1] = phist2[i, k, 1]
            phist[i, k, 2] = phist2[i, k, 2]
        for k in range(m, nn[i]):
            nbr[i, k] = 0
            phist[i, k, 0] = 0.0
            phist[i, k, 1] = 0.0
            phist[i, k, 2] = 0.0
        nn[i] = m
        ref[i, 0] = pos[i, 0]
        ref[i, 1] = pos[i, 1]
        ref[i, 2] = pos[i, 2] + image[i] * length


@njit(cache=True)
def _permute(a, order):
    tmp = a.copy()
    for k in range(order.shape[0]):
        a[k] = tmp[order[k]]


@njit(cache=True)
def _reorder(order, pos, vel, omg, image, diameter, mass, inertia, radius, inv_mass, inv_inertia, hv, ha, hal,
             nbr, nn, phist, ref, whist, rid, rhist, pid):
    """Renumber particles: new particle k is old particle order[k] (every array, list remapped)."""
    n = order.shape[0]
    inv = np.empty(n, np.int64)
    for k in range(n):
        inv[order[k]] = k
    for a in (pos, vel, omg, ref, whist):
        _permute(a, order)
    for a in (diameter, mass, inertia, radius, inv_mass, inv_inertia):
        _permute(a, order)
    for a in (hv, ha, hal, rhist, phist):
        _permute(a, order)
    _permute(image, order)
    _permute(rid, order)
    _permute(pid, order)
    _permute(nbr, order)
    _permute(nn, order)
    for k in range(n):
        for q in range(nn[k]):
            nbr[k, q] = inv[nbr[k, q]]


@njit(cache=True)
def run_block(pos, vel, omg, image, diameter, inertia, pid, radius, mass, inv_mass, inv_inertia, hv, ha, hal, nbr,
              nn, phist, ref, whist, rid, rhist, fbuf, step0, builds0, nsteps, step_rot, length, wall_radius,
              omega, phase0,
              n_r, n_line, d_r, base_cos, base_sin, gx, gy, gz, kn_pp, kt_pp, kn_pw, kt_pw,
              eta_n, eta_t, mu, dt, skin):
    """Advance ``nsteps`` steps from global step ``step0``; returns (steps done, status, builds).

    status OVERFLOW: a neighbour row needed more room than ``nbr.shape[1]``; the state is
    the one after the returned number of steps with its previous (valid) list, and the
    caller must enlarge the rows and call again. Before every SORT_EVERY-th build (counted
    from ``builds0``, the builds so far) the particles are renumbered in spatial order.
    """
    lim2 = (0.5 * skin) ** 2
    d2 = max_displacement2(pos, image, ref, length)
    builds = 0
    for s in range(nsteps):
        step = step0 + s
        if d2 > lim2:
            if (builds0 + builds) % SORT_EVERY == 0:
                order = spatial_order(pos, length, 2.0 * radius.max() + skin)
                _reorder(order, pos, vel, omg, image, diameter, mass, inertia, radius, inv_mass, inv_inertia,
                         hv, ha, hal, nbr, nn, phist, ref, whist, rid, rhist, pid)
            need = _rebuild(pos, radius, image, skin, length, nbr, nn, phist, ref)
            if need > nbr.shape[1]:
                return s, OVERFLOW, builds
            builds += 1
        if step >= step_rot:
            w = omega
            phase = phase0 + omega * ((step - step_rot) * dt)
        else:
            w = 0.0
            phase = phase0
        compute_forces(pos, vel, omg, radius, mass, nbr, nn, phist, whist, rid, rhist, fbuf, length, wall_radius,
                       w, phase, n_r, n_line, d_r, base_cos, base_sin, kn_pp, kt_pp, kn_pw, kt_pw,
                       eta_n, eta_t, mu, dt)
        order = min(step + 1, 3)
        d2 = integrate(pos, vel, omg, hv, ha, hal, fbuf, inv_mass, inv_inertia, gx, gy, gz, dt, order,
                       length, image, ref)
    return nsteps, OK, builds


def advance(state: DEMState, drum: Drum, nsteps: int) -> None:
    """Advance ``state`` by ``nsteps`` steps, growing the neighbour rows on overflow."""
    radius = 0.5 * state.diameter
    inv_mass = 1.0 / state.mass
    inv_inertia = 1.0 / state.inertia
    k = np.arange(max(drum.n_r, 1))
    base_cos = np.cos(2.0 * np.pi * k / max(drum.n_r, 1))
    base_sin = np.sin(2.0 * np.pi * k / max(drum.n_r, 1))
    gx, gy, gz = (float(v) for v in drum.gravity)
    left = int(nsteps)
    while left > 0:
        done, status, builds = run_block(
            state.pos, state.vel, state.omg, state.image, state.diameter, state.inertia, state.pid, radius,
            state.mass, inv_mass, inv_inertia, state.hv, state.ha, state.hal, state.nbr, state.nn, state.phist,
            state.ref, state.whist, state.rid, state.rhist, state.fbuf, state.step, state.n_builds, left,
            drum.step_rot, drum.length, drum.radius, drum.omega,
            drum.phase0, drum.n_r, drum.n_line, drum.d_r, base_cos, base_sin, gx, gy, gz, drum.kn_pp, drum.kt_pp,
            drum.kn_pw, drum.kt_pw, drum.eta_n, drum.eta_t, drum.mu, drum.dt, drum.skin)
        state.step += int(done)
        state.n_builds += int(builds)
        left -= int(done)
        if status == OVERFLOW:
            grow_capacity(state, int(state.nbr.shape[1] * 1.5) + 4)


def grow_capacity(state: DEMState, capacity: int) -> None:
    """Enlarge the neighbour rows to ``capacity``, keeping the list and its histories."""
    n, cap = state.nbr.shape
    nbr = np.zeros((n, capacity), np.int32)
    phist = np.zeros((n, capacity, 3))
    nbr[:, :cap] = state.nbr
    phist[:, :cap] = state.phist
    state.nbr, state.phist = nbr, phist


def rebuild_now(state: DEMState, drum: Drum) -> None:
    """Rebuild the neighbour list at once (histories carried over), e.g. to test the transfer."""
    while True:
        need = _rebuild(state.pos, 0.5 * state.diameter, state.image, drum.skin, drum.length, state.nbr, state.nn,
                        state.phist, state.ref)
        if need <= state.nbr.shape[1]:
            state.n_builds += 1
            return
        grow_capacity(state, int(need) + 4)


# ---- initial bed --------------------------------------------------------------------------
def insert_bed(p: DEMParams, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random non-overlapping insertion: positions (N, 3) [m] and diameters (N,) [m].

    Diameters are uniform in d (1 +- size_spread). Candidate sites form a cubic lattice of
    spacing s >= d_max inside the drum, clear of the wall and the rougheners; the N lowest
    sites (ties broken at random) are taken and every sphere is displaced at random by up
    to (s - d_i)/2 per coordinate, so no two spheres overlap. The spacing is the largest of
    1.25 d_max, 1.25 d_max / 1.02, ... that offers N sites; if even s = d_max does not,
    ValueError. Particle indices are shuffled (load balance of the index chunks).
    """
    n = p.particle_number()
    diam = p.d * (1.0 + p.size_spread * rng.uniform(-1.0, 1.0, n))
    wall = p.radius - (p.roughener_diameter / 2.0 if p.n_rougheners else 0.0)  # innermost wall point
    s = 1.25 * p.d_max
    while True:
        # a site at distance r_s holds sphere i inside if r_s + (s - d_i)/sqrt(2) + d_i/2 <= wall,
        # implied by r_s <= wall - s/sqrt(2) because d_i <= s
        r_site = wall - s / math.sqrt(2.0)
        nz = int(p.length / s)
        sz = p.length / nz
        m = int(r_site / s) + 1
        g = (np.arange(-m, m + 1)) * s
        gx, gy = np.meshgrid(g, g, indexing="ij")
        inside = gx**2 + gy**2 <= r_site**2
        nsite = int(inside.sum()) * nz
        if nsite >= n or s <= p.d_max:
            break
        s = max(p.d_max, s / 1.02)
    if nsite < n:
        raise ValueError(f"n_particles = {n} is out of range: at most {nsite} spheres fit the drum at insertion "
                         f"(radius {p.radius} m, length {p.length} m, d_max {p.d_max:.4g} m); lower fill or n_particles")
    cx, cy = gx[inside], gy[inside]
    sites = np.stack([np.repeat(cx, nz), np.repeat(cy, nz), np.tile((np.arange(nz) + 0.5) * sz, cx.size)], axis=1)
    key = np.lexsort((rng.random(len(sites)), sites[:, 1]))
    pos = sites[key[:n]]
    amp = 0.5 * (s - diam)[:, None]
    pos = pos + amp * rng.uniform(-1.0, 1.0, (n, 3))
    pos[:, 2] %= p.length
    perm = rng.permutation(n)
    return np.ascontiguousarray(pos[perm]), np.ascontiguousarray(diam[perm])


def kinetic_energy(state: DEMState) -> float:
    """Translational plus rotational kinetic energy [J]."""
    return float(0.5 * (state.mass * (state.vel**2).sum(1)).sum() + 0.5 * (state.inertia * (state.omg**2).sum(1)).sum())


def bed_figures(x: np.ndarray, y: np.ndarray, n_particles: int, radius: float, length: float,
                beta_deg: float, bin_size: float) -> tuple[float, float, float]:
    """Rough bed figures of one frame: (fill, psi [degree], gamma [degree]).

    fill = N / (nu pi R^2 L): nu, the number density in the bed interior, is the median count
    of the square bins (edge ``bin_size``) whose 3x3 neighbourhood is occupied, per bin
    volume; the looser packing at the wall makes this a slight underestimate. psi: for a
    flat surface the bed centroid lies on the chord's perpendicular through the axis, so
    psi = atan2(x_c, -y_c) (surface angle in the cross-section), and gamma from Eq. 3,
    cos gamma = cos psi cos beta.
    """
    nb = int(np.ceil(2 * radius / bin_size))
    h, _, _ = np.histogram2d(x, y, bins=nb, range=[[-radius, radius], [-radius, radius]])
    occ = h > 0
    pad = np.pad(occ, 1)
    interior = np.ones_like(occ)
    for a in range(3):
        for b in range(3):
            interior &= pad[a:a + nb, b:b + nb]
    if interior.sum() == 0:
        fill = float("nan")
    else:
        nu = np.median(h[interior]) / (bin_size**2 * length)
        fill = n_particles / (nu * math.pi * radius**2 * length)
    psi = math.degrees(math.atan2(float(np.mean(x)), -float(np.mean(y))))
    cg = math.cos(math.radians(psi)) * math.cos(math.radians(beta_deg))
    gamma = math.degrees(math.acos(max(-1.0, min(1.0, cg))))
    return fill, psi, gamma
