r"""A kiln: the bed depth along it for a feed rate (the Kramers-Croockewit, or Saeman, equation),
and the inputs of its residence-time run (:class:`ResidenceParams`, run by :mod:`rotdisp.montecarlo.rtd`).

Symbols (the paper's, Eqs. 3-11; SI units): z [m] the axial position, positive in the direction
of bulk flow (the paper's Fig. 2, left to right; the sign of Eq. 7's Delta z), from the feed end
z = 0 to the discharge end z = L; h(z) [m] the bed depth (Eq. 5); W(h) = sqrt(2 R h - h^2) [m]
the half-chord of the free surface (Eq. 9's R^2 - d^2 = W^2, d = R - h); R [m] the radius;
n [rev/s] the rotation speed; beta [degree] the inclination of the kiln's axis (Eq. 3); gamma
[degree] the dynamic angle of repose; alpha the angle of the avalanche path to the cross-section
(Eq. 6: tan alpha = sin beta / sqrt(sin^2 gamma - sin^2 beta); it is *not* the kiln slope);
Q [m^3/s] the volumetric feed rate (bulk volume, the bed's own packing).

Kramers and Croockewit (1952), after Saeman (1951), in these symbols ::

    Q = (4/3) pi n W(h)^3 [ tan alpha - cot gamma dh/dz ]                                   (KC)

i.e. the flux through the free surface (Eq. 8, Omega w per unit chord) times the mean axial step
of an avalanche on a surface tilted axially by the kiln (tan alpha) and by the bed's own slope
dh/dz (a bed that gets shallower downstream, dh/dz < 0, runs faster). Kramers and Croockewit
write the first term as tan beta / sin gamma, the small-inclination form of Eq. 6 (3 % below it at
beta = 7.5, gamma = 28); ``drive="kramers"`` uses theirs, the default ``"paper"`` Eq. 6, so that at
uniform depth (dh/dz = 0) the velocity Q / (fill pi R^2) is exactly the bulk velocity of the Monte
Carlo model, :func:`rotdisp.montecarlo.theory.bulk_velocity` = 4 n a W^3 / (3 fill R^2). Solved for
the depth ::

    dh/dz = tan gamma [ tan alpha - 3 Q / (4 pi n W(h)^3) ]                                 [1]

integrated from the discharge end upstream (the stable direction) from the depth h(L) = h_L set
there by the discharge (a dam, or the lip of the kiln); far upstream h tends to the uniform depth
h_u of W(h_u)^3 = 3 Q / (4 pi n tan alpha). The hold-up is H = int_0^L A(h) dz [m^3] with
A = fill(h) pi R^2 (Eq. 4), and the mean residence time t_bar = H / Q [s].
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from rotdisp import geometry, paper
from rotdisp.montecarlo import theory
from rotdisp.montecarlo.landing import VARIABLE as LANDING_VARIABLE
from rotdisp.montecarlo.params import MonteCarloParams
from rotdisp.validation import check_at_most, check_fields, check_int, check_range, param

DRIVES = ("paper", "kramers")
#: largest number of kiln lengths of one residence-time run (its kernel keeps N x K exit times)
MAX_LENGTHS = 64
#: largest number of bins of the RTD histogram
MAX_BINS = 100_000


@dataclass(frozen=True)
class KilnParams:
    """Inputs of :func:`bed_profile`, validated on construction (ranges: the field declarations;
    the feed rate must be below what a half-full bed carries, (4/3) pi n R^3 tan alpha)."""

    feed_rate: float = param(help="volumetric feed rate Q (bulk volume)", unit="m3/s", lo=0.0, lo_open=True)
    length: float = param(help="kiln length L, feed end to discharge end", unit="m", lo=0.0, lo_open=True)
    beta: float = param(help="inclination of the kiln axis", unit="degree", lo=0.0, lo_open=True, hi=90.0, hi_open=True)
    gamma: float = param(
        help="dynamic angle of repose, > beta", unit="degree", lo=0.0, lo_open=True, hi=90.0, hi_open=True
    )
    discharge_depth: float = param(
        help="bed depth h_L at the discharge end (0 < h_L <= R)", unit="m", lo=0.0, lo_open=True
    )
    radius: float = param(paper.RADIUS, help="kiln radius R", unit="m", lo=0.0, lo_open=True)
    rps: float = param(
        paper.RPS, help="rotation speed n, e.g. 1/12", unit="rev/s", lo=0.0, lo_open=True, default_text="1/12"
    )
    drive: str = param(
        "paper",
        help="axial drive of the avalanche: paper (tan alpha, Eq. 6) or kramers (tan beta / sin gamma)",
        kind=str,
        choices=DRIVES,
    )
    points: int = param(201, help="points of the profile from z = 0 to L", kind=int, lo=2, hi=1_000_000)

    def __post_init__(self):
        check_fields(self)
        geometry.tan_alpha(self.beta, self.gamma)  # gamma > beta
        check_at_most("discharge_depth", self.discharge_depth, "R", self.radius, "m")
        q_max = capacity(self)
        if self.feed_rate > q_max * (1.0 + 1e-12):  # round-off of a half-full bed's own rate
            raise ValueError(
                f"feed_rate = {self.feed_rate!r} m3/s is out of range: allowed (0, {q_max:.6g}] [m3/s], what a "
                "half-full bed carries at uniform depth, (4/3) pi n R^3 tan alpha"
            )

    @property
    def drive_slope(self) -> float:
        """The first term of (KC) [1]: tan alpha (Eq. 6), or tan beta / sin gamma for ``drive="kramers"``."""
        if self.drive == "kramers":
            return math.tan(math.radians(self.beta)) / math.sin(math.radians(self.gamma))
        return geometry.tan_alpha(self.beta, self.gamma)


def capacity(p: KilnParams) -> float:
    """Feed rate [m^3/s] a half-full bed (W = R) carries at uniform depth: (4/3) pi n R^3 x the drive."""
    return 4.0 / 3.0 * math.pi * p.rps * p.radius**3 * p.drive_slope


def uniform_depth(p: KilnParams) -> float:
    """The depth h_u [m] at which (KC) gives dh/dz = 0: W(h_u)^3 = 3 Q / (4 pi n x the drive)."""
    W = (3.0 * p.feed_rate / (4.0 * math.pi * p.rps * p.drive_slope)) ** (1.0 / 3.0)
    return p.radius - math.sqrt(max(p.radius**2 - W * W, 0.0))


def depth_slope(h, p: KilnParams):
    """dh/dz [1] of (KC) at depth ``h`` [m] (module docstring)."""
    W2 = np.maximum(2.0 * p.radius * np.asarray(h, dtype=float) - np.asarray(h, dtype=float) ** 2, 1e-300)
    return math.tan(math.radians(p.gamma)) * (p.drive_slope - 3.0 * p.feed_rate / (4.0 * math.pi * p.rps * W2**1.5))


def bed_profile(p: KilnParams) -> dict[str, np.ndarray | float]:
    """The bed along the kiln from (KC): ``z`` [m] (0 .. L, ``points`` values), ``depth`` h [m],
    ``fill`` [1], ``velocity`` Q / A(h) [m/s]; and the scalars ``uniform_depth`` [m], ``holdup``
    [m^3] and ``mean_residence`` H / Q [s]. Integrated upstream from h(L) = discharge_depth by an
    adaptive Runge-Kutta method (scipy's RK45, relative tolerance 1e-10)."""
    from scipy.integrate import solve_ivp

    z = np.linspace(0.0, p.length, p.points)
    sol = solve_ivp(
        lambda _z, h: depth_slope(h, p),
        (p.length, 0.0),
        [p.discharge_depth],
        t_eval=z[::-1],
        rtol=1e-10,
        atol=1e-12 * p.radius,
    )
    if not sol.success:
        raise ValueError(f"the depth profile could not be integrated: {sol.message}")
    h = np.clip(sol.y[0][::-1], 0.0, p.radius)
    fill = np.array([geometry.fill_from_depth(float(x), p.radius) for x in h])
    area = fill * math.pi * p.radius**2
    holdup = float(np.trapezoid(area, z))
    return {
        "z": z,
        "depth": h,
        "fill": fill,
        "velocity": p.feed_rate / area,
        "uniform_depth": uniform_depth(p),
        "holdup": holdup,
        "mean_residence": holdup / p.feed_rate,
    }


@dataclass(frozen=True)
class ResidenceParams:
    """Inputs of one residence-time run (:mod:`rotdisp.montecarlo.rtd`): a Monte Carlo point and the kilns.

    Attributes
    ----------
    fill, beta, gamma, mixing, sigma, particles, seed, radius, rps, mixing_p, landing_table
        as :class:`~rotdisp.montecarlo.params.MonteCarloParams`, validated by it (its ranges, its
        rules for the mixing models: ``mixing_p`` with and only with partial, ``landing_table``
        with and only with tabulated)
    landing_variable, transit_t0, transit_slope, start, step_offset, step_slope, transit_kappa, transit_noise,
    step_width
        as :class:`~rotdisp.montecarlo.params.MonteCarloParams`: the landing table's variable, the
        time in the flowing layer t_s = t0 + slope (w1 + w2) (+ kappa sigma (w1 + w2) xi + noise eta), the
        particles' start, the axial step c0 + c1 (w1 + w2) + sigma (w1 + w2) xi and the time it is made over
    lengths : tuple of float
        kiln lengths L_k [m], ascending, each > 0, at most :data:`MAX_LENGTHS`
    theta_max : float
        end of the RTD grid in theta = t / t_p, > 1 [1]; also the run's end,
        t_max = theta_max max(L_k) / v [s]
    theta_bins : int
        bins of the RTD histogram on [0, theta_max], in [1, :data:`MAX_BINS`]: with perfect mixing
        Pe is 1e3 to 1e5 (sigma_theta = sqrt(2 / Pe) down to 0.005), so the bins must be narrow
        (default run: 0.001)
    """

    fill: float
    beta: float
    gamma: float
    mixing: str
    sigma: float
    particles: int
    seed: int
    lengths: tuple[float, ...]
    theta_max: float
    theta_bins: int
    radius: float = paper.RADIUS
    rps: float = paper.RPS
    mixing_p: float | None = None
    landing_table: str | None = None
    transit_t0: float = 0.0
    transit_slope: float = 0.0
    landing_variable: str = LANDING_VARIABLE
    start: str = "bed"
    step_offset: float = 0.0
    step_slope: float | None = None
    transit_kappa: float = 0.0
    transit_noise: float = 0.0
    step_width: float = 0.0

    def __post_init__(self):
        lengths = tuple(float(x) for x in self.lengths)
        if not 1 <= len(lengths) <= MAX_LENGTHS:
            raise ValueError(f"lengths = {list(self.lengths)!r}: allowed 1 to {MAX_LENGTHS} kiln lengths [m]")
        for x in lengths:
            check_range("lengths", x, 0.0, lo_open=True, unit="m")
        if list(lengths) != sorted(set(lengths)):
            raise ValueError(f"lengths = {list(self.lengths)!r} must be ascending without repeats [m]")
        object.__setattr__(self, "lengths", lengths)
        # a kiln is inclined: a horizontal drum has no bulk transport (no plug-flow time, no exit)
        check_range("beta", self.beta, 0.0, 90.0, lo_open=True, hi_open=True, unit="degree")
        check_range("theta_max", self.theta_max, 1.0, lo_open=True)
        check_int("theta_bins", self.theta_bins, 1, MAX_BINS)
        self.mc_params()  # every shared field in its range, gamma > beta, t_max within the model's limit

    @property
    def velocity(self) -> float:
        """Bulk axial velocity v [m/s] of the instantaneous avalanche
        (:func:`rotdisp.montecarlo.theory.bulk_velocity`; a time in the layer makes the bed slower)."""
        return theory.bulk_velocity(self.fill, self.beta, self.gamma, self.radius, self.rps)

    @property
    def t_max(self) -> float:
        """End of the run [s]: theta_max times the plug-flow time of the longest kiln."""
        return self.theta_max * self.lengths[-1] / self.velocity

    def mc_params(self) -> MonteCarloParams:
        """The Monte Carlo run of the same point up to t_max (validates the shared fields)."""
        fields = {k: v for k, v in asdict(self).items() if k not in ("lengths", "theta_max", "theta_bins")}
        t_max = self.theta_max * self.lengths[-1] / self.velocity
        return MonteCarloParams(**fields, t_end=t_max, dt_out=t_max)
