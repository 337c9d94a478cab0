"""Inputs of one Monte Carlo run (:class:`MonteCarloParams`), validated once on construction.

Symbols and units as in :mod:`rotdisp.geometry`: fill [1] (Eq. 4), beta and gamma [degree]
(Eqs. 3, 6), sigma [1] (the collisional constant of Section 2), R [m], n [rev/s], times [s];
the mixing models, the axial step Delta z = c0 + c1 (w1 + w2) + sigma (w1 + w2) xi [m] and the time
in the flowing layer t_s = t0 + slope (w1 + w2) + kappa sigma (w1 + w2) xi + noise eta [s] as in
:mod:`rotdisp.montecarlo`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotdisp import geometry, paper
from rotdisp.montecarlo.landing import VARIABLE as LANDING_VARIABLE
from rotdisp.points.grid import time_grid
from rotdisp.validation import INT64_MAX, check_at_most, check_fields, param

#: the mixing models (:mod:`rotdisp.montecarlo`); the kernel knows them by their index here
MIXING = ("perfect", "none", "partial", "tabulated")
#: the starts of a run (:mod:`rotdisp.montecarlo`): uniform over the bed, or the landing table's stationary state
START = ("bed", "stationary", "renewal")
#: chunks the kernel splits the particles into; fixed so results do not depend on the thread count
N_CHUNKS = 64
#: the paper's collisional dispersion constant (Section 2, Fig. 4): :data:`rotdisp.paper.SIGMA`
SIGMA_PAPER = paper.SIGMA
#: largest output grid accepted: the kernel keeps N_CHUNKS (64) x 5 float64 sums per output
#: time, 2.56 kB, so 1e6 output times are 2.6 GB
MAX_OUTPUT_TIMES = 1_000_000
#: longest run in revolutions t_end n: the kernel's float64 time t += T(w), T ~ 1/(2n), keeps
#: each increment to ulp(t) / T ~ 2e9 * 1.1e-16 ~ 2e-7 of itself up to here
MAX_REVOLUTIONS = 1e9
#: largest radius: the kernel's R^2 and W^2 = 2 R h - h^2 stay finite floats [m]
MAX_RADIUS = 1e150
#: largest time in the flowing layer t0 [s] and its slope [s/m]: far beyond any drum (a DEM's
#: avalanche lasts ~1 s), small enough that t + t_s stays a float of the run's precision
MAX_TRANSIT_S = 1e6
MAX_TRANSIT_SLOPE = 1e6
#: largest offset c0 of the axial step [m] and its slope c1 per chord [1]: far beyond any drum's
MAX_STEP_OFFSET = 1e6
MAX_STEP_SLOPE = 1e6


@dataclass(frozen=True)
class MonteCarloParams:
    """Inputs of one Monte Carlo run, validated on construction (ranges: the field declarations;
    cross-field rules: gamma > beta, dt_out <= t_end, the size of the output grid).

    Attributes
    ----------
    fill : float
        fraction of the cross-section occupied by the bed, (0, 0.5] [1]
    beta : float
        inclination of the axis, [0, 90) [degree]
    gamma : float
        dynamic angle of repose, (beta, 90) [degree]
    mixing : str
        "perfect" (Eq. 9), "none" (w2 = w1), "partial" (Eq. 9 with probability mixing_p, else
        w2 = w1) or "tabulated" (w2 / W drawn from the conditional density in landing_table)
    sigma : float
        collisional dispersion constant, >= 0 [1]
    particles : int
        number of particles N, >= 1
    seed : int
        random seed, [0, 2^63)
    t_end : float
        last output time, > 0 [s]
    dt_out : float
        output interval, (0, t_end] [s]
    radius : float
        cylinder radius R, > 0 [m]
    rps : float
        rotation speed n, > 0 [rev/s]
    mixing_p : float or None
        probability p that the landing point is redrawn, [0, 1]; required by and only for "partial"
    landing_table : str or None
        NetCDF file with ``landing_density(w1_frac, w2_frac)``; required by and only for "tabulated"
    transit_t0 : float
        time in the flowing layer at w1 + w2 = 0 [s]
    transit_slope : float
        growth of the time in the layer with w1 + w2 [s/m]; may be negative (a DEM's faster long
        passages). t_s itself may be negative (a cycle shorter than its rigid arc: the DEM's cycles);
        it is floored at -min(T(w1), T(w2)) / 2 (:func:`rotdisp.montecarlo.kernel.floored`)
    landing_variable : str
        the table's variable in landing_table (mixing tabulated)
    start : str
        "bed" (uniform over the bed's cross-section: the paper's, and the stationary state of perfect,
        partial and no mixing), "stationary" (on the rigid arcs in the landing table's stationary state) or
        "renewal" (the landing table's equilibrium renewal state: a particle anywhere in its cycle, the
        flowing layer included); the last two only with mixing tabulated (:mod:`rotdisp.montecarlo`)
    step_offset : float
        c0 of the axial step Delta z = c0 + c1 (w1 + w2) + sigma (w1 + w2) xi [m]; 0 is Eq. 7
    step_slope : float or None
        c1 of the axial step [1]; None is tan alpha of Eq. 6 (Eq. 7)
    transit_kappa : float
        coupling kappa of the time in the layer to the collisional step: t_s gains kappa sigma (w1 + w2) xi
        (a step longer than its mean takes longer) [s/m]
    transit_noise : float
        standard deviation of an independent normal term of t_s, >= 0 [s]
    step_width : float
        the axial step is made at a uniform rate over this time, centred on the middle of t_s, >= 0 [s];
        0 is the step made at once at the middle (a step starts no earlier than the particle's previous
        one ended)
    """

    fill: float = param(
        help="fraction of the cross-section filled by the bed", lo=0.0, lo_open=True, hi=geometry.FILL_MAX
    )
    beta: float = param(help="inclination of the cylinder axis", unit="degree", lo=0.0, hi=90.0, hi_open=True)
    gamma: float = param(
        help="dynamic angle of repose, > beta", unit="degree", lo=0.0, lo_open=True, hi=90.0, hi_open=True
    )
    mixing: str = param(
        help="avalanche mixing: perfect (w2 drawn from Eq. 9), none (w2 = w1), partial (redrawn with "
        "probability --mixing-p) or tabulated (w2/W drawn from --landing-table)",
        kind=str,
        choices=MIXING,
    )
    sigma: float = param(
        help=f"collisional dispersion: std of the extra axial step per unit (w1 + w2); paper {SIGMA_PAPER}", lo=0.0
    )
    particles: int = param(help="number of particles N", kind=int, lo=1, hi=INT64_MAX)
    seed: int = param(help="random seed (same seed, same numbers)", kind=int, lo=0, hi=INT64_MAX)
    t_end: float = param(help="last output time", unit="s", lo=0.0, lo_open=True)
    dt_out: float = param(help="output interval, <= t_end", unit="s", lo=0.0, lo_open=True)
    radius: float = param(paper.RADIUS, help="cylinder radius R", unit="m", lo=0.0, lo_open=True, hi=MAX_RADIUS)
    rps: float = param(
        paper.RPS, help="rotation speed n, e.g. 1/12", unit="rev/s", lo=0.0, lo_open=True, default_text="1/12"
    )
    mixing_p: float | None = param(
        None,
        help="mixing partial: probability that the landing point is redrawn from Eq. 9 (1 perfect, 0 none)",
        lo=0.0,
        hi=1.0,
        nullable=True,
        none_text="unset; required by mixing partial",
    )
    landing_table: str | None = param(
        None,
        help="mixing tabulated: NetCDF file with landing_density(w1_frac, w2_frac), the conditional "
        "density of w2/W given w1/W (a DEM point file has it)",
        kind=str,
        nullable=True,
        none_text="unset; required by mixing tabulated",
    )
    transit_t0: float = param(
        0.0,
        help="time in the flowing layer t_s = t0 + slope (w1 + w2): t0 (t_s < 0: a cycle shorter than its "
        "rigid arc; t_s is floored at -min(T(w1), T(w2)) / 2)",
        unit="s",
        lo=-MAX_TRANSIT_S,
        hi=MAX_TRANSIT_S,
    )
    transit_slope: float = param(
        0.0,
        help="time in the flowing layer t_s = t0 + slope (w1 + w2): slope",
        unit="s/m",
        lo=-MAX_TRANSIT_SLOPE,
        hi=MAX_TRANSIT_SLOPE,
    )
    landing_variable: str = param(
        LANDING_VARIABLE,
        help="mixing tabulated: the table's variable in landing_table (a DEM point file has landing_density, "
        "from its passages, and cycle_landing_density, from its cycles through the bed)",
        kind=str,
    )
    start: str = param(
        "bed",
        help="the particles' start: bed (uniform over the bed's cross-section), stationary (mixing tabulated: "
        "on the rigid arcs in the landing table's stationary law, a uniform phase) or renewal (mixing tabulated: "
        "anywhere in a cycle drawn by its length, the flowing layer included)",
        kind=str,
        choices=START,
    )
    step_offset: float = param(
        0.0,
        help="axial step Delta z = c0 + c1 (w1 + w2) + sigma (w1 + w2) xi: c0 (0: Eq. 7)",
        unit="m",
        lo=-MAX_STEP_OFFSET,
        hi=MAX_STEP_OFFSET,
    )
    step_slope: float | None = param(
        None,
        help="axial step Delta z = c0 + c1 (w1 + w2) + sigma (w1 + w2) xi: c1",
        lo=-MAX_STEP_SLOPE,
        hi=MAX_STEP_SLOPE,
        nullable=True,
        none_text="unset: tan alpha of Eq. 6",
    )
    transit_kappa: float = param(
        0.0,
        help="time in the flowing layer: t_s gains kappa sigma (w1 + w2) xi, the collisional step's share",
        unit="s/m",
        lo=-MAX_TRANSIT_SLOPE,
        hi=MAX_TRANSIT_SLOPE,
    )
    transit_noise: float = param(
        0.0,
        help="time in the flowing layer: standard deviation of an independent normal term of t_s",
        unit="s",
        lo=0.0,
        hi=MAX_TRANSIT_S,
    )
    step_width: float = param(
        0.0,
        help="the axial step made at a uniform rate over this time, centred on the middle of t_s (0: at once)",
        unit="s",
        lo=0.0,
        hi=MAX_TRANSIT_S,
    )

    def __post_init__(self):
        check_fields(self)
        geometry.tan_alpha(self.beta, self.gamma)  # gamma > beta
        check_at_most("dt_out", self.dt_out, "t_end", self.t_end, "s")
        ratio = self.t_end / self.dt_out
        if not ratio < MAX_OUTPUT_TIMES:
            raise ValueError(
                f"t_end / dt_out = {ratio:.3g} output times exceeds the allowed {MAX_OUTPUT_TIMES} "
                f"(t_end = {self.t_end:g} s, dt_out = {self.dt_out:g} s)"
            )
        self._check_mixing()
        if self.t_end * self.rps > MAX_REVOLUTIONS:
            raise ValueError(
                f"t_end * rps = {self.t_end * self.rps:.3g} revolutions exceeds the allowed "
                f"{MAX_REVOLUTIONS:g} (t_end = {self.t_end:g} s, rps = {self.rps:g} rev/s)"
            )

    def _check_mixing(self) -> None:
        """mixing_p with (and only with) partial, landing_table with (and only with) tabulated."""
        for name, model in (("mixing_p", "partial"), ("landing_table", "tabulated")):
            value = getattr(self, name)
            if self.mixing == model and value is None:
                raise ValueError(f"{name} = None is out of range: mixing {model} needs it")
            if self.mixing != model and value is not None:
                raise ValueError(f"{name} = {value!r} is out of range: allowed only with mixing {model}")
        if self.landing_variable != LANDING_VARIABLE and self.mixing != "tabulated":
            raise ValueError(
                f"landing_variable = {self.landing_variable!r} is out of range: allowed only with mixing tabulated"
            )
        if self.start != "bed" and self.mixing != "tabulated":
            raise ValueError(
                f"start = {self.start!r} is out of range: allowed only with mixing tabulated (with {self.mixing} "
                "mixing the start uniform over the bed is already stationary: start = bed)"
            )
        if not self.landing_variable.isidentifier():
            raise ValueError(f"landing_variable = {self.landing_variable!r} is not a NetCDF variable name")
        if self.landing_table is not None and not Path(self.landing_table).is_file():
            raise ValueError(f"landing_table = {self.landing_table!r} is not a file")

    @property
    def n_times(self) -> int:
        """Number of output times t_j = j dt_out <= t_end (tolerating round-off in t_end / dt_out)."""
        return int(math.floor(self.t_end / self.dt_out * (1.0 + 1e-12))) + 1

    @property
    def times(self) -> np.ndarray:
        """The output times t_j = j dt_out [s] (:func:`rotdisp.points.grid.time_grid`)."""
        return time_grid(self.dt_out, self.n_times)

    @property
    def depth(self) -> float:
        """Bed depth h [m] from the fill (Eqs. 4-5)."""
        return geometry.depth_from_fill(self.fill, self.radius)

    @property
    def tan_alpha(self) -> float:
        """tan alpha of Eq. 6 [1]."""
        return geometry.tan_alpha(self.beta, self.gamma)

    @property
    def step(self) -> tuple[float, float, float]:
        """(c0 [m], c1 [1], sigma [1]) of the axial step Delta z = c0 + c1 (w1 + w2) + sigma (w1 + w2) xi."""
        return (self.step_offset, self.tan_alpha if self.step_slope is None else self.step_slope, self.sigma)

    @property
    def timing(self) -> tuple[float, float, float, float, float]:
        """(t0 [s], slope [s/m], kappa [s/m], noise [s], step width [s]): the time in the layer, the step's motion."""
        return (self.transit_t0, self.transit_slope, self.transit_kappa, self.transit_noise, self.step_width)
