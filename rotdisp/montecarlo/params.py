"""Inputs of one Monte Carlo run (:class:`MonteCarloParams`), validated once on construction.

Symbols and units as in :mod:`rotdisp.geometry`: fill [1] (Eq. 4), beta and gamma [degree]
(Eqs. 3, 6), sigma [1] (the collisional constant of Section 2), R [m], n [rev/s], times [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotdisp import geometry, paper
from rotdisp.points.grid import time_grid
from rotdisp.validation import INT64_MAX, check_fields, param

MIXING = ("perfect", "none")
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
        "perfect" (Eq. 9) or "none" (w2 = w1)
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
    """

    fill: float = param(
        help="fraction of the cross-section filled by the bed", lo=0.0, lo_open=True, hi=geometry.FILL_MAX
    )
    beta: float = param(help="inclination of the cylinder axis", unit="degree", lo=0.0, hi=90.0, hi_open=True)
    gamma: float = param(
        help="dynamic angle of repose, > beta", unit="degree", lo=0.0, lo_open=True, hi=90.0, hi_open=True
    )
    mixing: str = param(
        help="avalanche mixing: perfect (w2 drawn from Eq. 9) or none (w2 = w1)", kind=str, choices=MIXING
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

    def __post_init__(self):
        check_fields(self)
        geometry.tan_alpha(self.beta, self.gamma)  # gamma > beta
        if self.dt_out > self.t_end:
            raise ValueError(
                f"dt_out = {self.dt_out!r} s is out of range: allowed (0, t_end] = (0, {self.t_end:g}] [s]"
            )
        ratio = self.t_end / self.dt_out
        if not ratio < MAX_OUTPUT_TIMES:
            raise ValueError(
                f"t_end / dt_out = {ratio:.3g} output times exceeds the allowed {MAX_OUTPUT_TIMES} "
                f"(t_end = {self.t_end:g} s, dt_out = {self.dt_out:g} s)"
            )
        if self.t_end * self.rps > MAX_REVOLUTIONS:
            raise ValueError(
                f"t_end * rps = {self.t_end * self.rps:.3g} revolutions exceeds the allowed "
                f"{MAX_REVOLUTIONS:g} (t_end = {self.t_end:g} s, rps = {self.rps:g} rev/s)"
            )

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
