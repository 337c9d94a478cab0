r"""Closed forms for the Monte Carlo model: the crude model, fill 0.5, bulk transport, long times.

Symbols as in :mod:`rotdisp.geometry`; a = tan alpha (Eq. 6), Omega = 2 pi n, d = R - h,
W = sqrt(2Rh - h^2), T(w) = atan2(w, d) / (pi n), and averages E_L[.] over the landing density
p(w) = 2 w / W^2 on [0, W] (Eq. 9).

Crude model (Eqs. 13-14)
    All particles move by delta once in every period tau, at a time uniform within the period::

        <z> = (t/tau) delta,   RMSD = (f - f^2) delta^2,   f = frac(t / tau).

Bulk transport (after Saeman 1951)
    Rigid rotation carries material through the free surface at the rate Omega w per unit chord
    length at w (Eq. 8): the volume flux through either half of the surface per unit axial length
    is Omega W^2 / 2. Weighting the step a (w1 + w2) of Eq. 7 with that flux at A and with Eq. 9
    at B (both have mean 2W/3) gives the axial volume flux (2/3) Omega a W^3, hence the mean
    axial velocity of the bed of cross-section A_bed = fill pi R^2 ::

        v = 2 Omega a W^3 / (3 A_bed) = 4 n a W^3 / (3 fill R^2)                 [m/s]

    (for no mixing the same follows from averaging 2 a w / T(w) over the particles, whose density
    in w is proportional to w T(w)). The initial state, particles uniform over the bed, is
    stationary in the cross-section for both hypotheses, so <z(t)> = v t at all times.

Fill 0.5 (d = 0, W = R, T(w) = tau = 1/(2n) for every w)
    The first avalanche comes at u tau, u ~ U(0, 1), independent of the initial w (density 2w/R^2,
    the same as Eq. 9). With t = (K + f) tau the number of avalanches m is K + 1 with probability
    f and K otherwise, and the displacement after m avalanches is ::

        S_m = sum_k (w_{k-1} + w_k)(a + sigma xi_k).

    Using E w = 2R/3, E w^2 = R^2/2 and the one-step correlation of consecutive spans, ::

        perfect mixing:  Var S_m = R^2 [(2m - 1) a^2 + 17 m sigma^2] / 9   (m >= 1)
        no mixing:       Var S_m = R^2 [2 m^2 a^2 / 9 + 2 m sigma^2]      (w_k = w)

    and Var S_0 = 0. Mixing over m (law of total variance), with c = E[S_1] = 4 a R / 3, ::

        RMSD(t) = (1 - f) Var S_K + f Var S_{K+1} + f (1 - f) c^2,   <z(t)> = c t / tau.

    The geometric (a^2) and collisional (sigma^2) parts are additive, and RMSD / (a^2 R^2) at
    sigma = 0 depends on t n only (Eq. 12).

Long times, general fill
    Perfect mixing (Markov renewal-reward CLT): with cycle reward Y_k = Delta_k - v T(w_{k-1}),
    a 1-dependent stationary sequence, RMSD(t) ~ D t with ::

        D = (E[Y_k^2] + 2 E[Y_k Y_{k+1}]) / E_L[T].

    No mixing: a particle at w moves at v(w) = 2 a w / T(w) forever, so RMSD(t) ~ t^2 Var[v(w)],
    the variance taken over the particles (density proportional to w T(w) on [0, W]).

Long kilns (perfect mixing)
    The first passage of z(t) through L (:mod:`rotdisp.montecarlo.rtd`) of a renewal-reward
    process with mean rate v and variance rate D has mean L / v + O(1) and variance
    D L / v^3 + O(1) (the renewal CLT inverted), which the axial dispersion model's
    2 D_ax L / v^3 matches with ::

        D_ax = D / 2,   Pe = v L / D_ax = 2 v L / D                                  [m^2/s], [1]

    (RMSD = 2 D_ax t is Fick's law; D is the slope of RMSD(t) above).
"""

from __future__ import annotations

import math

import numpy as np

from rotdisp import geometry, paper
from rotdisp.validation import check_choice, check_range


def crude_mean(t, tau: float, delta: float):
    """Eq. 13: mean displacement [m] of the crude model, (t / tau) delta."""
    return np.asarray(t, dtype=float) / tau * delta


def crude_rmsd(t, tau: float, delta: float):
    """Eq. 14: RMSD [m^2] of the crude model, (f - f^2) delta^2 with f = frac(t / tau).

    For 0 < t < tau this is Eq. 14 itself; beyond, the same avalanche repeats every period
    ("if this behaviour continued"), so RMSD vanishes at integer t / tau.
    """
    check_range("tau", tau, 0.0, lo_open=True, unit="s")
    f = np.mod(np.asarray(t, dtype=float) / tau, 1.0)
    return (f - f * f) * delta * delta


def bulk_velocity(
    fill: float, beta: float, gamma: float, radius: float = paper.RADIUS, rps: float = paper.RPS
) -> float:
    """Long-time mean axial velocity of the bed [m/s]: v = 4 n a W^3 / (3 fill R^2)."""
    h = geometry.depth_from_fill(fill, radius)
    W = geometry.half_chord(h, radius)
    return 4.0 * rps * geometry.tan_alpha(beta, gamma) * W**3 / (3.0 * fill * radius**2)


def avalanche_rate(fill: float, radius: float = paper.RADIUS, rps: float = paper.RPS) -> float:
    """Mean number of avalanches per particle per second [1/s]: n W^2 / (fill R^2).

    The surface flux Omega W^2 / 2 (per unit axial length) divided by the bed area fill pi R^2;
    1 / tau = 2 n at fill 0.5.
    """
    h = geometry.depth_from_fill(fill, radius)
    return rps * geometry.half_chord(h, radius) ** 2 / (fill * radius**2)


def half_fill_rmsd(
    t, beta: float, gamma: float, mixing: str, sigma: float = 0.0, radius: float = paper.RADIUS, rps: float = paper.RPS
):
    """Exact expected RMSD(t) [m^2] of the Monte Carlo model at fill 0.5 (see the module docstring)."""
    check_choice("mixing", mixing, ("perfect", "none"))
    check_range("sigma", sigma, 0.0)
    a = geometry.tan_alpha(beta, gamma)
    x = np.asarray(t, dtype=float) * 2.0 * rps  # t / tau, tau = 1 / (2 n)
    K = np.floor(x)
    f = x - K
    R2 = radius * radius

    def var(m):
        if mixing == "perfect":
            v = R2 * ((2.0 * m - 1.0) * a * a + 17.0 * m * sigma * sigma) / 9.0
        else:
            v = R2 * (2.0 * m * m * a * a / 9.0 + 2.0 * m * sigma * sigma)
        return np.where(m >= 1, v, 0.0)

    c = 4.0 * a * radius / 3.0
    return (1.0 - f) * var(K) + f * var(K + 1.0) + f * (1.0 - f) * c * c


def half_fill_mean(t, beta: float, gamma: float, radius: float = paper.RADIUS, rps: float = paper.RPS):
    """Exact expected mean displacement [m] at fill 0.5: (4 a R / 3) t / tau = bulk_velocity * t."""
    return bulk_velocity(0.5, beta, gamma, radius, rps) * np.asarray(t, dtype=float)


def _landing_moments(fill, radius, rps):
    """W, d and E_L[w^k T^j] for the landing density 2w/W^2 on [0, W], as a function."""
    h = geometry.depth_from_fill(fill, radius)
    d = radius - h
    W = geometry.half_chord(h, radius)

    # here, not at the top: scipy.integrate takes ~0.35 s to import (measured with -X importtime),
    # and the workflow's planning imports this module for avalanche_rate at every parse
    from scipy.integrate import quad

    def E(k, j):
        def f(w):
            return w**k * (math.atan2(w, d) / (math.pi * rps)) ** j * 2.0 * w / W**2

        return quad(f, 0.0, W, epsabs=0.0, epsrel=1e-12, limit=200)[0]

    return W, d, E


def perfect_mixing_slope(
    fill: float, beta: float, gamma: float, sigma: float = 0.0, radius: float = paper.RADIUS, rps: float = paper.RPS
) -> float:
    """Long-time growth rate D = lim RMSD(t) / t [m^2/s] for perfect mixing (renewal-reward CLT)."""
    check_range("sigma", sigma, 0.0)
    a = geometry.tan_alpha(beta, gamma)
    _, _, E = _landing_moments(fill, radius, rps)
    m1, m2, ET, ET2, EwT = E(1, 0), E(2, 0), E(0, 1), E(0, 2), E(1, 1)
    v = 2.0 * a * m1 / ET
    span2 = 2.0 * m2 + 2.0 * m1 * m1  # E[(w + w')^2]
    EY2 = span2 * (a * a + sigma * sigma) - 2.0 * v * a * (EwT + m1 * ET) + v * v * ET2
    EYY = a * a * (3.0 * m1 * m1 + m2) - a * v * (m1 * ET + EwT) - 2.0 * a * v * ET * m1 + v * v * ET * ET
    return (EY2 + 2.0 * EYY) / ET


def no_mixing_curvature(
    fill: float, beta: float, gamma: float, radius: float = paper.RADIUS, rps: float = paper.RPS
) -> float:
    """Long-time coefficient c2 = lim RMSD(t) / t^2 [m^2/s^2] without mixing: Var of 2 a w / T(w)."""
    a = geometry.tan_alpha(beta, gamma)
    _W, _d, E = _landing_moments(fill, radius, rps)
    # particle density in w is proportional to w T(w) = (W^2 / 2) T(w) p_L(w)
    norm = E(0, 1)
    mean_v = 2.0 * a * E(1, 0) / norm  # E_p[v] = int v w T / int w T
    mean_v2 = 4.0 * a * a * E(2, -1) / norm
    return mean_v2 - mean_v * mean_v


def long_kiln_dispersion(
    fill: float, beta: float, gamma: float, sigma: float = 0.0, radius: float = paper.RADIUS, rps: float = paper.RPS
) -> float:
    """Axial dispersion coefficient D_ax = D / 2 [m^2/s] of a long kiln with perfect mixing (module
    docstring, "Long kilns"): the limit of the RTD's fitted D_ax as the kiln length grows."""
    return 0.5 * perfect_mixing_slope(fill, beta, gamma, sigma, radius, rps)
