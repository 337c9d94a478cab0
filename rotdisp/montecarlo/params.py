"""Inputs of one Monte Carlo run (:class:`MonteCarloParams`), validated once on construction.

Symbols and units as in :mod:`rotdisp.geometry`: fill [1] (Eq. 4), beta and gamma [degree]
(Eqs. 3, 6), sigma [1] (the collisional constant of Section 2), R [m], n [rev/s], times [s].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotdisp import geometry
from rotdisp.validation import check_choice, check_int, check_range

MIXING = ("perfect", "none")
#: the paper's collisional dispersion constant (Section 2, Fig. 4)
SIGMA_PAPER = 0.055
#: largest output grid accepted (memory N_CHUNKS * 4 * 8 bytes per output time)
MAX_OUTPUT_TIMES = 10_000_000


@dataclass(frozen=True)
class MonteCarloParams:
    """Inputs of one Monte Carlo run, validated on construction.

    Attributes
    ----------
    fill : float        fraction of the cross-section occupied by the bed, (0, 0.5] [1]
    beta : float        inclination of the axis, [0, 90) [degree]
    gamma : float       dynamic angle of repose, (beta, 90) [degree]
    mixing : str        "perfect" (Eq. 9) or "none" (w2 = w1)
    sigma : float       collisional dispersion constant, >= 0 [1]
    particles : int     number of particles N, >= 1
    seed : int          random seed, [0, 2^63)
    t_end : float       last output time, > 0 [s]
    dt_out : float      output interval, (0, t_end] [s]
    radius : float      cylinder radius R, > 0 [m]
    rps : float         rotation speed n, > 0 [rev/s]
    """

    fill: float
    beta: float
    gamma: float
    mixing: str
    sigma: float
    particles: int
    seed: int
    t_end: float
    dt_out: float
    radius: float = 0.05
    rps: float = 1.0 / 12.0

    def __post_init__(self):
        geometry.check_fill(self.fill)
        geometry.tan_alpha(self.beta, self.gamma)  # validates beta, gamma and gamma > beta
        check_choice("mixing", self.mixing, MIXING)
        check_range("sigma", self.sigma, 0.0)
        check_int("particles", self.particles, 1)
        check_int("seed", self.seed, 0, 2**63 - 1)
        check_range("t_end", self.t_end, 0.0, lo_open=True, unit="s")
        check_range("dt_out", self.dt_out, 0.0, self.t_end, lo_open=True, unit="s")
        check_range("radius", self.radius, 0.0, lo_open=True, unit="m")
        check_range("rps", self.rps, 0.0, lo_open=True, unit="1/s")
        if self.n_times > MAX_OUTPUT_TIMES:
            raise ValueError(f"t_end / dt_out = {self.t_end / self.dt_out:.3g} output times exceeds "
                             f"the allowed {MAX_OUTPUT_TIMES}")

    @property
    def n_times(self) -> int:
        """Number of output times t_j = j dt_out <= t_end (tolerating round-off in t_end / dt_out)."""
        return int(math.floor(self.t_end / self.dt_out * (1.0 + 1e-12))) + 1

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_times) * self.dt_out

    @property
    def depth(self) -> float:
        return geometry.depth_from_fill(self.fill, self.radius)

    @property
    def tan_alpha(self) -> float:
        return geometry.tan_alpha(self.beta, self.gamma)
