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

Fill 0.5, partial mixing and a time in the flowing layer
    Partial mixing redraws the landing point from Eq. 9 with probability p (q = 1 - p keeps
    w_k = w_{k-1}), so the landing chain is stationary in L with Var w = v = R^2 / 18 and
    Cov(w_i, w_j) = v q^|i - j|. The spans s_k = w_{k-1} + w_k then have E[s_k^2] =
    2 v (1 + q) + 4 mu^2 (mu = 2R/3) and Cov(s_k, s_{k+n}) = v q^(n-1) (1 + q)^2, n >= 1, so ::

        Var S_m = a^2 [2 v (1 + q) m + 2 v (1 + q)^2 G(m)] + sigma^2 m [2 v (1 + q) + 4 mu^2]
                = a^2 R^2 [(1 + q) m + (1 + q)^2 G(m)] / 9 + sigma^2 R^2 m (17 + q) / 9,
        G(m)    = sum_{n=1}^{m-1} (m - n) q^(n-1) = (m p - 1 + q^m) / p^2   (m (m - 1) / 2 at p = 0)

    which is the perfect-mixing line at p = 1 and the no-mixing line at p = 0. A constant time
    t_s in the layer makes every cycle tau' = tau + t_s long, the k-th avalanche (booked at the
    middle of its passage) coming at u tau + t_s / 2 + (k - 1) tau', so the count m(t) has ::

        P(m >= k) = clip((t - t_s / 2 - (k - 1) tau') / tau, 0, 1),    k >= 1,

    independent of the w's, and with c = 4 a R / 3 (law of total variance) ::

        RMSD(t) = sum_k P(m >= k) [Var S_k - Var S_{k-1}] + c^2 Var m,   <z(t)> = c E[m],
        E m = sum_k P(m >= k),   E m^2 = sum_k (2k - 1) P(m >= k),

    which is the formula above at t_s = 0. At long times RMSD ~ D t with ::

        D = [4 a^2 v (1 + q) / p + sigma^2 (2 v (1 + q) + 4 mu^2)] / tau',   p > 0.

    Without mixing a layer time t_s = t0 + slope (w1 + w2) = t0 + 2 slope w is fixed per
    particle, and the same count law with t_s(w) and tau'(w) = tau + t_s(w), averaged over the
    particles' density 2 w / R^2, gives RMSD = E[4 w^2 (a^2 E[m^2 | w] + sigma^2 E[m | w])] -
    (E[2 a w E[m | w]])^2 (a one-dimensional quadrature, :func:`half_fill_rmsd`).

Fill 0.5, the cycles' model (:mod:`rotdisp.montecarlo`)
    The step line c0 + c1 s_k + sigma s_k xi_k shifts every step by c0: Var S_m keeps a = c1 and the
    mean step is c = c0 + 4 c1 R / 3. A noisy constant layer time t0 + noise eta_k (independent of the
    w's) books the k-th step at a normal of sd noise sqrt(k - 3/4) about u tau + t0 / 2 + (k - 1)(tau + t0),
    so P(m >= k) is the clip above averaged over it (``_noisy_survival``; exact while a step out of
    order or before t = 0 is negligible, t0 >= 6 noise). A step made over w about the middle of a constant
    t0 >= w is the share phi_k = clip((t - b_k) / w + 1/2, 0, 1) of it by t, and the law of total
    variance over the start's phase u gives <z> and RMSD (:func:`half_fill_ramp`).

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
    t,
    beta: float,
    gamma: float,
    mixing: str,
    sigma: float = 0.0,
    radius: float = paper.RADIUS,
    rps: float = paper.RPS,
    *,
    mixing_p: float | None = None,
    transit_t0: float = 0.0,
    transit_slope: float = 0.0,
    transit_noise: float = 0.0,
    step_offset: float = 0.0,
    step_slope: float | None = None,
    step_width: float = 0.0,
):
    """Exact expected RMSD(t) [m^2] of the Monte Carlo model at fill 0.5 (see the module docstring).

    ``mixing``: perfect, none or partial (with ``mixing_p``); the time in the layer t_s =
    ``transit_t0`` [s] + ``transit_slope`` [s/m] (w1 + w2), a slope only without mixing (with
    mixing the count of avalanches depends on the w's and there is no closed form), plus an
    independent normal term of sd ``transit_noise`` [s] (without a slope; transit_t0 >= 6 transit_noise);
    the step c0 + c1 (w1 + w2) + sigma (w1 + w2) xi with c0 = ``step_offset`` [m] and c1 =
    ``step_slope`` (None: tan alpha), made over ``step_width`` [s] (a constant layer time, transit_t0 >=
    step_width: :func:`half_fill_ramp`).
    """
    a, c0, layer = _half_fill_args(
        beta, gamma, mixing, sigma, mixing_p, transit_t0, transit_slope, transit_noise, step_offset, step_slope
    )
    if step_width > 0.0:
        return half_fill_ramp(
            t, a, c0, mixing, sigma, radius, rps, mixing_p, transit_t0, transit_slope, transit_noise, step_width
        )[1]
    if layer:
        return _half_fill_layer(
            t, a, c0, mixing, sigma, radius, rps, mixing_p, transit_t0, transit_slope, transit_noise
        )[1]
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

    c = c0 + 4.0 * a * radius / 3.0
    return (1.0 - f) * var(K) + f * var(K + 1.0) + f * (1.0 - f) * c * c


def half_fill_mean(
    t,
    beta: float,
    gamma: float,
    radius: float = paper.RADIUS,
    rps: float = paper.RPS,
    *,
    transit_t0: float = 0.0,
    transit_slope: float = 0.0,
    transit_noise: float = 0.0,
    step_offset: float = 0.0,
    step_slope: float | None = None,
    step_width: float = 0.0,
):
    """Exact expected mean displacement [m] at fill 0.5: c t / tau (c = c0 + 4 c1 R / 3, the mean step;
    bulk_velocity * t for Eq. 7) without a layer time; c E[m(t)] with a constant one ``transit_t0`` [s]
    (and its noise ``transit_noise`` [s]), for every mixing model; with a ``transit_slope`` [s/m] too,
    the mean without mixing. ``step_offset``, ``step_slope``, ``step_width``: as :func:`half_fill_rmsd`."""
    a, c0, layer = _half_fill_args(
        beta, gamma, "none", 0.0, None, transit_t0, transit_slope, transit_noise, step_offset, step_slope
    )
    if step_width > 0.0:
        return half_fill_ramp(
            t, a, c0, "none", 0.0, radius, rps, None, transit_t0, transit_slope, transit_noise, step_width
        )[0]
    if not layer:
        return (c0 + 4.0 * a * radius / 3.0) * 2.0 * rps * np.asarray(t, dtype=float)
    return _half_fill_layer(t, a, c0, "none", 0.0, radius, rps, None, transit_t0, transit_slope, transit_noise)[0]


#: the closed form with a noisy layer time neglects a step booked before t = 0 or out of order, which needs
#: the noise beyond this many standard deviations (transit_t0 >= NOISE_MARGIN transit_noise: probability < 1e-9)
NOISE_MARGIN = 6.0


def _half_fill_args(beta, gamma, mixing, sigma, mixing_p, transit_t0, transit_slope, noise, step_offset, step_slope):
    """c1 (tan alpha unless ``step_slope``), c0 and whether the general (layer-time) form is needed, after
    checking the inputs."""
    check_choice("mixing", mixing, ("perfect", "none", "partial"))
    check_range("sigma", sigma, 0.0)
    check_range("transit_t0", transit_t0, unit="s")
    check_range("transit_slope", transit_slope, unit="s/m")
    check_range("transit_noise", noise, 0.0, unit="s")
    check_range("step_offset", step_offset, unit="m")
    if (mixing == "partial") != (mixing_p is not None):
        raise ValueError(f"mixing_p = {mixing_p!r}: needed by, and only by, mixing partial (mixing = {mixing!r})")
    if mixing_p is not None:
        check_range("mixing_p", mixing_p, 0.0, 1.0)
    if transit_slope != 0.0 and mixing != "none" and not (mixing == "partial" and mixing_p == 0.0):
        raise ValueError(
            f"transit_slope = {transit_slope!r} s/m: a closed form at fill 0.5 exists only without mixing "
            "(with mixing the avalanche count depends on the landing points)"
        )
    if noise > 0.0 and (transit_slope != 0.0 or transit_t0 < NOISE_MARGIN * noise):
        raise ValueError(
            f"transit_noise = {noise!r} s: the closed form with a noisy layer time needs transit_slope = 0 and "
            f"transit_t0 >= {NOISE_MARGIN:g} transit_noise (got {transit_slope!r} s/m, {transit_t0!r} s)"
        )
    layer = transit_t0 != 0.0 or transit_slope != 0.0 or noise > 0.0 or mixing == "partial"
    a = geometry.tan_alpha(beta, gamma) if step_slope is None else check_range("step_slope", step_slope)
    return a, step_offset, layer


#: nodes of the midpoint rule over the particles' w at fill 0.5 without mixing and with a slope
#: (the integrand is piecewise smooth: error ~ 1 / n^2, below 1e-7 relative)
W_NODES = 4000


def _half_fill_layer(t, a, c0, mixing, sigma, radius, rps, mixing_p, t0, slope, noise=0.0):
    """(mean, RMSD) at fill 0.5 with the partial-mixing variance and the count law of a layer time."""
    t = np.asarray(t, dtype=float)
    tau = 0.5 / rps
    q = 1.0 if mixing == "none" else (0.0 if mixing == "perfect" else 1.0 - mixing_p)
    t0 = max(t0, -0.5 * tau) if slope == 0.0 else t0  # the kernel's floor -min(T(w1), T(w2)) / 2, T = tau here
    if slope != 0.0:  # no mixing: per particle w, t_s = t0 + 2 slope w
        if t0 + min(0.0, 2.0 * slope * radius) < 0.0:
            raise ValueError(
                f"transit_t0 = {t0!r} s, transit_slope = {slope!r} s/m: the closed form with a slope needs "
                f"t_s >= 0 for every chord; allowed transit_t0 >= {-min(0.0, 2.0 * slope * radius):g} s"
            )
        w = (np.arange(W_NODES) + 0.5) / W_NODES * radius
        weight = 2.0 * w / radius**2 * (radius / W_NODES)
        em, em2 = _count_moments(t[..., None], tau, t0 + 2.0 * slope * w)
        s = 2.0 * w
        step = c0 + a * s
        mean = np.sum(weight * step * em, axis=-1)
        second = np.sum(weight * (step * step * em2 + sigma * sigma * s * s * em), axis=-1)
        return mean, np.maximum(second - mean * mean, 0.0)
    k_max = int(np.ceil(np.max(t, initial=0.0) / (tau + t0))) + 4
    k = np.arange(1, k_max + 1, dtype=float)
    if noise > 0.0:
        surv = _noisy_survival(t[..., None], tau, t0, noise, k)
    elif t0 >= 0.0:
        surv = np.clip((t[..., None] - 0.5 * t0 - (k - 1.0) * (tau + t0)) / tau, 0.0, 1.0)  # P(m >= k)
    else:
        surv = _counted_survival(t, tau, t0, k_max)
    var = partial_mixing_variance(np.arange(k_max + 1), a, sigma, q, radius)
    em = surv.sum(axis=-1)
    em2 = (surv * (2.0 * k - 1.0)).sum(axis=-1)
    c = c0 + 4.0 * a * radius / 3.0
    return c * em, (surv * np.diff(var)).sum(axis=-1) + c * c * (em2 - em * em)


#: nodes of the midpoint rule over the start's phase u in :func:`half_fill_ramp` (the integrand is piecewise
#: quadratic in u: error ~ 1 / n^2, below 1e-7 relative)
U_NODES = 4000


def half_fill_ramp(t, a, c0, mixing, sigma, radius, rps, mixing_p, t0, slope, noise, width):
    """(mean, RMSD) at fill 0.5 of steps made at a uniform rate over ``width`` [s] centred on the middle of a
    constant layer time ``t0`` >= ``width`` [s] (so no step is under way at t = 0 and none waits for the one
    before). Given the start's phase u (the k-th step centred on b_k = u tau + t0 / 2 + (k - 1)(tau + t0)),
    the share of step k made by t is phi_k = clip((t - b_k) / width + 1/2, 0, 1), so with the steps' mean c
    and covariance C_kl (partial mixing: c1^2 Cov(s_k, s_l) + sigma^2 E[s^2] delta_kl, module docstring) ::

        <z> = c E_u[sum_k phi_k],   RMSD = E_u[phi^T C phi] + c^2 Var_u[sum_k phi_k]

    (the law of total variance over u, a midpoint rule of :data:`U_NODES` nodes)."""
    check_range("step_width", width, 0.0, lo_open=True, unit="s")
    if slope != 0.0 or noise != 0.0 or t0 < width:
        raise ValueError(
            f"step_width = {width!r} s: the closed form with a step width needs a constant layer time transit_t0 "
            f">= step_width (got transit_t0 = {t0!r} s, transit_slope = {slope!r} s/m, transit_noise = {noise!r} s)"
        )
    t = np.asarray(t, dtype=float)
    tau = 0.5 / rps
    q = 1.0 if mixing == "none" else (0.0 if mixing == "perfect" else 1.0 - mixing_p)
    k_max = int(np.ceil(np.max(t, initial=0.0) / (tau + t0))) + 2
    u = (np.arange(U_NODES) + 0.5) / U_NODES
    centre = u[:, None] * tau + 0.5 * t0 + np.arange(k_max) * (tau + t0)
    phi = np.clip((t[..., None, None] - centre) / width + 0.5, 0.0, 1.0)  # (..., u, k)
    v, mu = radius * radius / 18.0, 2.0 * radius / 3.0
    lag = np.abs(np.subtract.outer(np.arange(k_max), np.arange(k_max)))
    cov_s = np.where(lag == 0, 2.0 * v * (1.0 + q), v * q ** np.maximum(lag - 1, 0) * (1.0 + q) ** 2)
    cov = a * a * cov_s + sigma * sigma * (2.0 * v * (1.0 + q) + 4.0 * mu * mu) * np.eye(k_max)
    made = phi.sum(axis=-1)
    c = c0 + 4.0 * a * radius / 3.0
    spread = np.einsum("...uk,kl,...ul->...u", phi, cov, phi)
    return c * made.mean(axis=-1), spread.mean(axis=-1) + c * c * made.var(axis=-1)


def _noisy_survival(t, tau, t0, noise, k):
    """P(m >= k) with t_s = t0 + noise eta: the k-th step is booked at b_k = u tau + t0 / 2 + (k - 1)(tau + t0)
    + noise (eta_1 + ... + eta_k-1 + eta_k / 2), u uniform on [0, 1), a normal of sd s_k = noise sqrt(k - 3/4)
    about the noiseless time; averaged over u, P(b_k <= t) = (s_k / tau) [Psi(x / s_k) - Psi((x - tau) / s_k)],
    x = t - t0 / 2 - (k - 1)(tau + t0), Psi(y) = y Phi(y) + phi(y) (the integral of the normal CDF Phi)."""
    from scipy.special import ndtr

    def psi(y):
        return y * ndtr(y) + np.exp(-0.5 * y * y) / math.sqrt(2.0 * math.pi)

    s_k = noise * np.sqrt(k - 0.75)
    x = t - 0.5 * t0 - (k - 1.0) * (tau + t0)
    return np.clip(s_k / tau * (psi(x / s_k) - psi((x - tau) / s_k)), 0.0, 1.0)


def _counted_survival(t, tau, t_s, k_max):
    """P(m >= k), k = 1 .. k_max, for the count m of steps booked in [0, t] with a negative constant
    layer time t_s >= -tau / 2 (the kernel's floor at fill 0.5). The k-th step is booked at
    b_k = u tau + t_s / 2 + (k - 1)(tau + t_s), u uniform on [0, 1), and one booked before t = 0 is
    not counted (the kernel's rule). m is a step function of u whose jumps are where some b_k meets
    0 or t: integrated exactly between them."""
    t = np.asarray(t, dtype=float)
    period = tau + t_s
    ks = np.arange(k_max + 2) * period
    out = np.zeros(t.shape + (k_max,))
    for idx, ti in np.ndenumerate(t):
        edges = np.concatenate(((ti - 0.5 * t_s - ks) / tau, (-0.5 * t_s - ks) / tau, (0.0, 1.0)))
        edges = np.unique(np.clip(edges, 0.0, 1.0))
        booked = 0.5 * (edges[1:] + edges[:-1])[:, None] * tau + 0.5 * t_s + ks
        m = ((booked >= 0.0) & (booked <= ti)).sum(axis=1)
        out[idx] = [np.diff(edges)[m >= j].sum() for j in range(1, k_max + 1)]
    return out


def _count_moments(t, tau, t_s):
    """E[m], E[m^2] of the avalanche count at t for cycles tau + t_s booked at u tau + t_s / 2 + ..."""
    t, t_s = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(t_s, dtype=float))
    k_max = int(np.ceil(np.max(t, initial=0.0) / tau)) + 2
    em = np.zeros(t.shape)
    em2 = np.zeros(t.shape)
    for k in range(1, k_max + 1):
        surv = np.clip((t - 0.5 * t_s - (k - 1) * (tau + t_s)) / tau, 0.0, 1.0)
        em += surv
        em2 += (2 * k - 1) * surv
    return em, em2


def partial_mixing_variance(m, a: float, sigma: float, q: float, radius: float = paper.RADIUS):
    """Var S_m [m^2] of the displacement after m avalanches at fill 0.5 with partial mixing,
    q = 1 - p the probability that the landing point is kept (module docstring); G(m) summed
    as positive partial sums (no cancellation at small p)."""
    m = np.asarray(m, dtype=np.int64)
    n = int(np.max(m, initial=0)) + 1
    geometric = np.concatenate(([0.0], np.cumsum(q ** np.arange(n))))  # H(j) = sum_{i<j} q^i
    G = np.concatenate(([0.0], np.cumsum(geometric[:n])))  # G(m) = sum_{j=1}^{m-1} H(j), H(0) = 0
    v, mu = radius * radius / 18.0, 2.0 * radius / 3.0
    mf = m.astype(float)
    geo = 2.0 * v * (1.0 + q) * mf + 2.0 * v * (1.0 + q) ** 2 * G[m]
    return a * a * geo + sigma * sigma * mf * (2.0 * v * (1.0 + q) + 4.0 * mu * mu)


def half_fill_partial_slope(
    beta: float,
    gamma: float,
    mixing_p: float,
    sigma: float = 0.0,
    transit_t0: float = 0.0,
    radius: float = paper.RADIUS,
    rps: float = paper.RPS,
) -> float:
    """Long-time growth rate D = lim RMSD / t [m^2/s] at fill 0.5 with partial mixing (p > 0) and a
    constant time ``transit_t0`` [s] in the layer (module docstring)."""
    check_range("mixing_p", mixing_p, 0.0, 1.0, lo_open=True)
    check_range("transit_t0", transit_t0, unit="s")
    a = geometry.tan_alpha(beta, gamma)
    q = 1.0 - mixing_p
    v, mu = radius * radius / 18.0, 2.0 * radius / 3.0
    tau = 0.5 / rps + max(transit_t0, -0.25 / rps)  # the cycle, with the kernel's floor of t_s at -tau / 2
    return (4.0 * a * a * v * (1.0 + q) / mixing_p + sigma * sigma * (2.0 * v * (1.0 + q) + 4.0 * mu * mu)) / tau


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
