"""DEM parameters (paper Table 1) and the figures derived from them.

Table 1 of the paper, in SI units (``beta`` in degrees, as the paper quotes it):

=====================  =========  =======================  ==========================
quantity               symbol     value                    field
=====================  =========  =======================  ==========================
particle diameter      d          3.0e-3 m                 ``d``
size distribution      --         +-5 % (uniform)          ``size_spread`` = 0.05
particle density       rho        2500 kg/m^3              ``rho``
normal stiffness       k_n        2000 N/m (per particle)  ``k_n``
tangential stiffness   k_t        1000 N/m (per particle)  ``k_t``
normal damping         eta_n      0.22                     ``eta_n``
tangential damping     eta_t      0.2                      ``eta_t``
friction coefficient   mu         0.7                      ``mu``
gravity                g          9.81 m/s^2               ``g``
inclination            beta       7.5 degree               ``beta``
cylinder radius        R          0.05 m                   ``radius``
periodic cell length   L          0.21 m                   ``length``
rotation speed         n          1/12 rev/s               ``rps``
particle number        N_p        15360 (fill 0.26),       ``n_particles`` (None: from
                                  31460 (fill 0.5)         ``fill``, see below)
time step              dt         1.0e-5 s                 ``dt``
=====================  =========  =======================  ==========================

Pair constants follow the paper's mixing rules (Section 3): 1/k_ij = 1/k_i + 1/k_j
for k_n and k_t, 1/m_ij = 1/m_i + 1/m_j. With k_n = 2000 N/m per particle the pair
stiffness is 1000 N/m.

Binary collision of the linear spring-dashpot without attraction (Eq. 16)
--------------------------------------------------------------------------
With omega_0 = sqrt(k_n,ij / m_ij) and the damping ratio eta_n (Eq. 16 writes the
dashpot as 2 eta_n sqrt(m_ij k_n,ij), so eta_n *is* the damping ratio), the overlap of a
head-on collision with approach speed v0 is
delta(t) = v0/omega_d exp(-eta_n omega_0 t) sin(omega_d t), omega_d = omega_0 sqrt(1 - eta_n^2).
Because Eq. 16 clips the force at zero (no attraction), contact ends when
k delta + c d(delta)/dt reaches zero, before the overlap does (Schwager & Poeschel,
Granular Matter 9, 465 (2007))::

    t_col = (pi - arctan(2 eta sqrt(1 - eta^2) / (1 - 2 eta^2))) / omega_d   (eta < 1/sqrt 2)
    e     = -d(delta)/dt(t_col) / v0
          = exp(-eta omega_0 t_col) * [(eta/sqrt(1-eta^2)) sin(omega_d t_col) - cos(omega_d t_col)]

(:func:`collision_time`, :func:`restitution`). The paper's criterion dt <= t_col/30 is
checked for the *smallest* particle pair of the size distribution (shortest collision),
so a step that passes is safe for every pair; the reported ``t_col`` attribute is the one
of two nominal particles.

Particle number from the fill
-----------------------------
The paper gives N_p only for fill 0.26 and 0.5 at R = 0.05 m, L = 0.21 m, d = 3 mm.
We use the number of particles per unit bed volume of those runs,
nu(f) = N_p / (f pi R0^2 L0), linearly interpolated in f between the two runs and held
constant outside [0.26, 0.5], scaled by (d0/d)^3 for other diameters:
N = round(nu(f) (d0/d)^3 f pi R^2 L). For fill 0.26 this is round(15360 L/0.21).
``n_particles`` overrides it.

Representable derived quantities
--------------------------------
Finite inputs can give quantities the kernels cannot compute with (k_t = 1e300 N/m gives the pair
stiffness k_t k_t / (2 k_t) = inf, and the run crashed). :func:`derived_quantities` lists every
one that reaches a kernel -- pair stiffnesses, masses and moments of inertia, damping
coefficients, collision times, spring forces and accelerations at the largest overlap d_max, the
Coulomb limit, the weight, the wall speed -- and :func:`check_derived` refuses, on construction,
any outside [1/REPRESENTABLE, REPRESENTABLE], naming the fields it comes from.

What the paper leaves open (our choices)
----------------------------------------
- Smooth wall: the same contact law as particle pairs, the wall acting as a body of
  infinite mass with the particle's own k_n, k_t (pair stiffness k_n/2, k_t/2) and the
  same mu, eta_n, eta_t.
- Rougheners: spheres of diameter ``roughener_diameter`` (3 mm), infinite mass, same k_n,
  k_t, mu as the particles; ``n_rougheners`` lines of L/d_r touching spheres, so L must be a
  multiple of d_r.
- Initial bed: random non-overlapping insertion, settling for ``settle`` seconds with the
  cylinder at rest, then ``warmup`` seconds of rotation before the first frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from rotdisp import paper
from rotdisp.validation import check_fields, count, non_negative, param, positive

#: Table 1 (:mod:`rotdisp.paper`): particle numbers of the paper's runs, and the drum they were run in
PAPER_RUNS = paper.PARTICLE_NUMBERS
PAPER_RADIUS = paper.RADIUS  # m
PAPER_LENGTH = paper.LENGTH  # m
PAPER_DIAMETER = paper.DIAMETER  # m
#: the paper's step criterion dt <= t_col / 30 (Section 3)
STEPS_PER_COLLISION = paper.STEPS_PER_COLLISION
#: most particles a state may hold: neighbour indices are int32 (every other count is int64)
MAX_PARTICLES = 2**31 - 1
#: most steps of a run: the wall angle is computed from step * dt, exact up to 2^53
MAX_STEPS = 2**53
#: fills for which the particle number follows from the fill (module docstring), and the fills of a sweep's
#: DEM grid (rotdisp.dem.sweep), where the fill is the point's axis [1]
FILL_RANGE = (0.01, 0.6)
#: what a frame may record (the field ``record``): the values per particle each stores
RECORDS = ("positions", "velocities")
RECORD_VALUES = {"positions": 3, "velocities": 6}
#: the eta range where the clipped dashpot's closed forms hold (module docstring)
ETA_MAX = 1.0 / math.sqrt(2.0)
#: bound on the magnitude of every derived quantity that reaches a kernel, and 1 / the bound on the
#: smallest: the kernels square forces, overlaps and springs (|F_t|^2, |delta_t|^2) and sum them over
#: contacts, so a quantity q must keep q^2 (and sums of many) finite and normal: sqrt(float max) is
#: 1.3e154, sqrt(smallest normal float) 1.5e-154; 1e150 leaves room for 10^4 terms
REPRESENTABLE = 1e150


@dataclass(frozen=True)
class DEMParams:
    """Inputs of one DEM run; defaults are Table 1 of the paper (SI, ``beta`` in degrees).

    Validated on construction; every error names the field, its value and the allowed range
    (ranges: the field declarations; cross-field rules: ``__post_init__``).
    """

    fill: float = param(
        0.26,
        help="requested fraction of the cross-section filled by the bed",
        lo=0.0,
        hi=1.0,
        lo_open=True,
        hi_open=True,
    )
    beta: float = param(
        paper.BETA,
        help="inclination of the cylinder axis to the horizontal",
        unit="degree",
        lo=-90.0,
        hi=90.0,
        lo_open=True,
        hi_open=True,
    )
    rps: float = param(paper.RPS, help="rotation speed n, e.g. 1/12", unit="rev/s", lo=0.0, default_text="1/12")
    radius: float = positive(paper.RADIUS, "cylinder radius R, > 5 d", "m")
    length: float = positive(paper.LENGTH, "periodic cell length L, a multiple of the roughener diameter", "m")
    n_particles: int | None = param(
        None,
        help="number of particles (paper: 15360 at fill 0.26, 31460 at fill 0.5, L = 0.21 m)",
        kind=int,
        lo=1,
        hi=MAX_PARTICLES,
        nullable=True,
        none_text="from fill and L",
    )
    d: float = positive(paper.DIAMETER, "nominal particle diameter", "m")
    size_spread: float = param(
        paper.SIZE_SPREAD, help="half width of the uniform size distribution, relative", lo=0.0, hi=0.5, hi_open=True
    )
    rho: float = positive(paper.DENSITY, "particle density", "kg/m^3")
    k_n: float = positive(paper.K_N, "normal spring stiffness per particle (pair: half)", "N/m")
    k_t: float = positive(paper.K_T, "tangential spring stiffness per particle (pair: half)", "N/m")
    eta_n: float = param(
        paper.ETA_N, help="normal damping factor", lo=0.0, hi=ETA_MAX, hi_open=True, hi_text="1/sqrt(2)"
    )
    eta_t: float = param(
        paper.ETA_T, help="tangential damping factor", lo=0.0, hi=ETA_MAX, hi_open=True, hi_text="1/sqrt(2)"
    )
    mu: float = non_negative(paper.MU, "coefficient of friction", "1")
    g: float = non_negative(paper.G, "gravitational acceleration", "m/s^2")
    dt: float = positive(paper.DT, "time step, <= t_col/30", "s")
    settle: float = non_negative(1.0, "settling time with the cylinder at rest, before rotation", "s")
    warmup: float = non_negative(paper.WARMUP, "rotation before the first frame (paper 40), a multiple of dt_out", "s")
    duration: float = non_negative(
        paper.RECORD, "recorded time after the warm-up (paper 900), a multiple of dt_out", "s"
    )
    dt_out: float = positive(0.1, "output interval, a multiple of dt", "s")
    record: str = param(
        "positions",
        help="what each frame holds: positions (x, y, unwrapped z), or velocities (the positions and "
        "vx, vy, vz, which the flowing-layer analysis needs; rotdisp.dem.passages)",
        kind=str,
        choices=RECORDS,
    )
    seed: int = count(0, "random seed of sizes and insertion (same seed, same numbers)", lo=0)
    n_rougheners: int = param(
        paper.N_ROUGHENERS, help="number of roughener lines on the wall", kind=int, lo=0, hi=MAX_PARTICLES
    )
    roughener_diameter: float = positive(paper.ROUGHENER_DIAMETER, "diameter of the roughener spheres", "m")
    skin: float = positive(3.0e-4, "Verlet skin of the neighbour list (numerics only), <= d", "m")
    roughener_phase0: float = param(0.0, help="angle of roughener line 0 at rotation start", unit="rad")

    def __post_init__(self) -> None:
        check_fields(self)

        def check(name: str, ok: bool, allowed: str) -> None:
            if not ok:
                raise ValueError(f"{name} = {getattr(self, name)!r} is out of range: allowed {allowed}")

        check("radius", self.radius > 5.0 * self.d, f"radius > 5 d = {5 * self.d:g} m")
        try:
            limit = min_collision_time(self) / STEPS_PER_COLLISION
        except (OverflowError, ZeroDivisionError):
            limit = math.nan
        if not 0.0 < limit < math.inf:
            raise ValueError(
                f"d = {self.d!r} m, size_spread = {self.size_spread!r}, rho = {self.rho!r} kg/m^3 and "
                f"k_n = {self.k_n!r} N/m give no finite collision time t_col (outside the float range)"
            )
        if self.dt > limit:
            raise ValueError(
                f"dt = {self.dt!r} is out of range: allowed dt <= t_col/{STEPS_PER_COLLISION} = "
                f"{limit:.4g} s (t_col of the smallest particle pair, paper Section 3)"
            )
        check("skin", self.skin <= self.d, f"0 < skin <= d = {self.d:g} m")
        ratio = self.length / self.roughener_diameter
        check(
            "length",
            abs(ratio - round(ratio)) < 1e-9 * max(1.0, ratio) and round(ratio) >= 1,
            f"a multiple of roughener_diameter = {self.roughener_diameter:g} m "
            "(the roughener lines are L / d_r touching spheres)",
        )
        check(
            "length",
            self.length >= 3.0 * self.cutoff,
            f"length >= 3 (d_max + skin) = {3.0 * self.cutoff:g} m (three neighbour cells along the axis)",
        )
        if self.n_rougheners:
            a_b = 0.5 * (self.d_max + self.roughener_diameter)  # particle + roughener radius
            check(
                "n_rougheners",
                self.n_rougheners >= 2
                and self.radius * math.sin(min(2.0 * math.pi / self.n_rougheners, 0.5 * math.pi)) >= a_b,
                f"0, or >= 2 with R sin(2 pi / n_rougheners) >= (d_max + d_r)/2 = {a_b:g} m "
                "(a particle touches at most the two nearest lines)",
            )
            check(
                "roughener_diameter",
                1.5 * self.roughener_diameter >= a_b and self.rougheners_per_line >= 3,
                "1.5 d_r >= (d_max + d_r)/2 and L/d_r >= 3 (a particle touches at most three spheres of a line)",
            )
        q = self.dt_out / self.dt
        check("dt_out", abs(q - round(q)) < 1e-6 and round(q) >= 1, f"a multiple of dt = {self.dt:g} s")
        for name in ("warmup", "duration"):
            q = getattr(self, name) / self.dt_out
            check(name, abs(q - round(q)) < 1e-6, f"a multiple of dt_out = {self.dt_out:g} s")
        steps = (self.settle + self.warmup + self.duration) / self.dt
        if not steps <= MAX_STEPS:
            raise ValueError(
                f"duration = {self.duration!r} s with settle = {self.settle!r} s, warmup = "
                f"{self.warmup!r} s and dt = {self.dt!r} s is {steps:.3g} steps, more than the allowed "
                "2^53"
            )
        if self.n_particles is None:
            if not FILL_RANGE[0] <= self.fill <= FILL_RANGE[1]:
                raise ValueError(
                    f"fill = {self.fill!r} is out of range: allowed {FILL_RANGE[0]} <= fill <= "
                    f"{FILL_RANGE[1]} when n_particles is not given"
                )
            n = _bed_count(self.fill, self.radius, self.length, self.d)
            if not n <= MAX_PARTICLES:
                raise ValueError(
                    f"radius = {self.radius!r} m with length = {self.length!r} m, d = {self.d!r} m and "
                    f"fill = {self.fill!r} gives {n:.3g} particles, more than the allowed "
                    f"{MAX_PARTICLES}"
                )
        check_derived(self)

    # ---- derived quantities -------------------------------------------------------------
    @property
    def d_max(self) -> float:
        """Largest particle diameter [m]."""
        return self.d * (1.0 + self.size_spread)

    @property
    def cutoff(self) -> float:
        """Neighbour-list cut-off d_max + skin [m]."""
        return self.d_max + self.skin

    @property
    def omega(self) -> float:
        """Angular velocity of the cylinder, Omega = 2 pi n [rad/s] (about +z)."""
        return 2.0 * math.pi * self.rps

    @property
    def gravity(self) -> tuple[float, float, float]:
        """Gravity in the cylinder frame, (0, -g cos beta, +g sin beta) [m/s^2]."""
        b = math.radians(self.beta)
        return (0.0, -self.g * math.cos(b), self.g * math.sin(b))

    @property
    def k_n_pair(self) -> float:
        """Pair normal stiffness 1/k = 1/k_i + 1/k_j for two particles (also wall, roughener) [N/m]."""
        return mix(self.k_n, self.k_n)

    @property
    def k_t_pair(self) -> float:
        """Pair tangential stiffness [N/m]."""
        return mix(self.k_t, self.k_t)

    @property
    def rougheners_per_line(self) -> int:
        """Spheres per roughener line, L / d_r [1]."""
        return int(round(self.length / self.roughener_diameter))

    def particle_number(self) -> int:
        """N_p: ``n_particles`` if given, else from the fill (module docstring) [1]."""
        if self.n_particles is not None:
            return self.n_particles
        return particle_number(self.fill, self.radius, self.length, self.d)


def mix(k_i: float, k_j: float) -> float:
    """Series combination 1/k_ij = 1/k_i + 1/k_j (paper Section 3), also for masses."""
    return k_i * k_j / (k_i + k_j)


def sphere_mass(d: float, rho: float) -> float:
    """Mass of a sphere of diameter d [m] and density rho [kg/m^3], in kg."""
    return rho * math.pi * d**3 / 6.0


def collision_time_of(m_eff: float, k: float, eta: float) -> float:
    """Duration [s] of a head-on collision under Eq. 16 (force clipped at zero), module docstring."""
    w0 = math.sqrt(k / m_eff)
    wd = w0 * math.sqrt(1.0 - eta * eta)
    return (math.pi - math.atan2(2.0 * eta * math.sqrt(1.0 - eta * eta), 1.0 - 2.0 * eta * eta)) / wd


def restitution_of(eta: float) -> float:
    """Normal coefficient of restitution [1] of Eq. 16 with damping factor eta (module docstring)."""
    s = math.sqrt(1.0 - eta * eta)
    phase = math.pi - math.atan2(2.0 * eta * s, 1.0 - 2.0 * eta * eta)  # omega_d t_col
    return math.exp(-eta * phase / s) * (eta / s * math.sin(phase) - math.cos(phase))


def collision_time(p: DEMParams) -> float:
    """t_col [s] of two nominal particles (diameter d) under Eq. 16."""
    m = sphere_mass(p.d, p.rho)
    return collision_time_of(mix(m, m), p.k_n_pair, p.eta_n)


def min_collision_time(p: DEMParams) -> float:
    """t_col [s] of the shortest collision: two particles of the smallest diameter d (1 - spread)."""
    m = sphere_mass(p.d * (1.0 - p.size_spread), p.rho)
    return collision_time_of(mix(m, m), p.k_n_pair, p.eta_n)


def derived_quantities(p: DEMParams) -> dict[str, tuple[float, str, tuple[str, ...]]]:
    """Every quantity the kernels get from ``p`` beyond its fields, at the extremes of the size
    distribution: name -> (value, unit, the fields it comes from). All must be positive and within
    [1/REPRESENTABLE, REPRESENTABLE] (:func:`check_derived`); those of mu, g and rps only when these
    are not zero."""
    d_min, d_max = p.d * (1.0 - p.size_spread), p.d_max
    m_min, m_max = sphere_mass(d_min, p.rho), sphere_mass(d_max, p.rho)
    mass = ("d", "size_spread", "rho")
    out: dict[str, tuple[float, str, tuple[str, ...]]] = {}

    def add(name: str, f: Callable[[], float], unit: str, fields: tuple[str, ...]) -> None:
        try:
            value = float(f())
        except (OverflowError, ZeroDivisionError, ValueError):
            value = math.inf
        out[name] = (value, unit, fields)

    add("k_n_pair", lambda: p.k_n_pair, "N/m", ("k_n",))
    add("k_t_pair", lambda: p.k_t_pair, "N/m", ("k_t",))
    add("smallest particle mass", lambda: m_min, "kg", mass)
    add("largest particle mass", lambda: m_max, "kg", mass)
    add("smallest moment of inertia m d^2/10", lambda: m_min * d_min * d_min / 10.0, "kg m^2", mass)
    add("largest moment of inertia m d^2/10", lambda: m_max * d_max * d_max / 10.0, "kg m^2", mass)
    for what, m in (("smallest", mix(m_min, m_min)), ("largest", m_max)):  # pair, and particle-wall (m_j = inf)
        add(
            f"damping coefficient 2 sqrt(m k_n,ij) of the {what} contact mass",
            lambda m=m: 2.0 * math.sqrt(m * p.k_n_pair),
            "kg/s",
            mass + ("k_n",),
        )
    add("collision time t_col of the smallest pair", lambda: min_collision_time(p), "s", mass + ("k_n", "eta_n"))
    add(
        "collision time t_col of the largest particle at the wall",
        lambda: collision_time_of(m_max, p.k_n_pair, p.eta_n),
        "s",
        mass + ("k_n", "eta_n"),
    )
    for k, name in ((p.k_n_pair, "k_n"), (p.k_t_pair, "k_t")):  # the springs at an overlap of d_max
        add(f"{name} force at the largest overlap d_max", lambda k=k: k * d_max, "N", (name, "d", "size_spread"))
        add(
            f"{name} acceleration of the smallest particle at the largest overlap",
            lambda k=k: k * d_max / m_min,
            "m/s^2",
            (name,) + mass,
        )
    # quantities that may be zero (no friction, no gravity, a drum at rest) are checked when they are not
    if p.mu:
        add("Coulomb limit mu k_n,ij d_max", lambda: p.mu * p.k_n_pair * d_max, "N", ("mu", "k_n", "d"))
    if p.g:
        add("weight of the largest particle", lambda: m_max * p.g, "N", mass + ("g",))
    if p.rps:
        add("wall speed Omega R", lambda: p.omega * p.radius, "m/s", ("rps", "radius"))
    return out


def check_derived(p: DEMParams) -> None:
    """``ValueError`` naming the fields and the first derived quantity (:func:`derived_quantities`) that
    is not a positive float within [1/REPRESENTABLE, REPRESENTABLE] (the kernels could not compute with it)."""
    for name, (value, unit, fields) in derived_quantities(p).items():
        if not 1.0 / REPRESENTABLE <= value <= REPRESENTABLE:
            given = ", ".join(f"{f} = {getattr(p, f)!r}" for f in fields)
            verb = "gives" if len(fields) == 1 else "give"
            raise ValueError(
                f"{given} {verb} {name} = {value:.4g} {unit}, outside the range the kernels compute "
                f"with: allowed values whose derived quantities lie in [{1 / REPRESENTABLE:g}, "
                f"{REPRESENTABLE:g}]"
            )


#: memory of a run beside its particles: interpreter, numpy, numba and the compiled kernels [bytes]
RUN_BASE_BYTES = 500e6
#: bytes of state per particle (positions, velocities, AB3 histories, neighbour rows, spring histories,
#: the force loop's work space; rotdisp.dem.state: about 1 kB at the initial row capacity, grown on need)
STATE_BYTES_PER_PARTICLE = 4096
#: bytes per site of the insertion lattice (its x, y grids, the inside mask, the sites and their sort)
INSERTION_BYTES_PER_SITE = 64


def run_memory_bytes(p: DEMParams, checkpoint_interval: float) -> float:
    """Memory of a run [bytes]: :data:`RUN_BASE_BYTES`, the state, the frames buffered between checkpoints
    (x, y, z, and vx, vy, vz with ``record`` velocities, float32 per particle and frame; at most the
    record's duration/dt_out + 1) and the insertion's lattice (at its finest spacing, d_max)."""
    n = p.particle_number()
    frames = min(math.ceil(checkpoint_interval / p.dt_out) + 1, round(p.duration / p.dt_out) + 1)
    lattice = (2.0 * (p.radius / p.d_max + 1.0) + 1.0) ** 2 * max(1.0, p.length / p.d_max)
    return (
        RUN_BASE_BYTES
        + n * (STATE_BYTES_PER_PARTICLE + 4.0 * RECORD_VALUES[p.record] * frames)
        + INSERTION_BYTES_PER_SITE * lattice
    )


def restitution(p: DEMParams) -> float:
    """Normal coefficient of restitution of a binary collision [1] (independent of mass, Eq. 16)."""
    return restitution_of(p.eta_n)


def _bed_count(fill: float, radius: float, length: float, d: float) -> float:
    """nu(f) (d0/d)^3 f pi R^2 L, unrounded (module docstring)."""
    (f1, n1), (f2, n2) = sorted(PAPER_RUNS.items())
    area0 = math.pi * PAPER_RADIUS**2 * PAPER_LENGTH
    nu1, nu2 = n1 / (f1 * area0), n2 / (f2 * area0)
    w = min(1.0, max(0.0, (fill - f1) / (f2 - f1)))
    nu = (1.0 - w) * nu1 + w * nu2
    s = PAPER_DIAMETER / d
    return nu * s * s * s * fill * math.pi * radius * radius * length


def particle_number(fill: float, radius: float, length: float, d: float) -> int:
    """Particles for a bed of the given fill (module docstring: the paper's bed density, by area)."""
    return max(1, int(round(_bed_count(fill, radius, length, d))))
