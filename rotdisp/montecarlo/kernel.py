"""The compiled event loop of the Monte Carlo model: power sums of z at every output time.

See :mod:`rotdisp.montecarlo` for the model (the mixing models, Eq. 9 and its variants, and the
time in the flowing layer) and the algorithm (difference-array accumulation, one random stream
per particle, a fixed number of chunks). The pieces of one avalanche are small inlined functions
that other event loops can reuse: :func:`initial_position` (a start uniform over the bed),
:func:`stationary_position` (a start in the landing table's stationary law), :func:`start_position` (either),
:func:`renewal_position` (a start in its equilibrium renewal state), :func:`cycle` (the avalanche that ends a
rigid arc: landing point, step and time in the layer), :func:`avalanche` (landing point and axial step),
:func:`landing` (the landing point w2), :func:`layer_time` and :func:`floored` (t_s), :func:`book` and
:func:`ramp` (a step into the difference array, at once or over a time) and :func:`arc_half_angle` (the
rigid-rotation time T(w) = 2 atan2(w, d) / Omega).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rotdisp import (
    geometry,
    kernelcache,  # noqa: F401  (cache invalidation across kernel files; before @njit)
)
from rotdisp.montecarlo.params import MIXING, N_CHUNKS, START, MonteCarloParams
from rotdisp.montecarlo.rng import normal, stream, uniform

#: the mixing models' codes in the kernel: their index in MIXING
MODE_PERFECT, MODE_NONE, MODE_PARTIAL, MODE_TABULATED = (
    MIXING.index(m) for m in ("perfect", "none", "partial", "tabulated")
)
#: the renewal start's code in the kernel: its index in START
START_RENEWAL = START.index("renewal")
#: the landing table passed when the model has none (never read)
NO_TABLE = np.zeros((1, 2))
#: the start table passed for the start uniform over the bed (a stationary start's has n2 + 1 > 1 entries)
BED_START = np.zeros(1)

_ATAN_GRID = np.array([math.atan(k / 8.0) for k in range(9)])  # atan(k/8), k = 0..8
_HALF_PI = 0.5 * math.pi


@njit(cache=True, inline="always", error_model="numpy")
def arc_half_angle(w, d):
    """atan2(w, d) for w, d >= 0 (the half-angle of a particle's arc in the bed), ~1 ulp.

    The rigid-rotation time T(w) needs it once per avalanche and libm's atan2 was 70 % of the
    kernel's run time. y = min(w, d) / max(w, d) in [0, 1] is split as y = c + ..., c = k/8 the
    nearest grid point, and atan(y) = atan(c) + atan(r), r = (y - c) / (1 + y c), |r| <= 1/16, with
    atan(r) summed as its Taylor series to r^13 (truncation below 1e-18 relative). w = d = 0
    (fill 0.5, a particle on the axis) gives pi/2, the half-turn every particle makes there.
    """
    if w > d:
        y = d / w
    elif d > 0.0:
        y = w / d
    else:
        return _HALF_PI
    k = int(8.0 * y + 0.5)
    c = 0.125 * k
    r = (y - c) / (1.0 + y * c)
    r2 = r * r
    series = r * (
        1.0 + r2 * (-1.0 / 3.0 + r2 * (0.2 + r2 * (-1.0 / 7.0 + r2 * (1.0 / 9.0 + r2 * (-1.0 / 11.0 + r2 / 13.0)))))
    )
    a = _ATAN_GRID[k] + series
    return _HALF_PI - a if w > d else a


@njit(cache=True, inline="always", error_model="numpy")
def search_bin(cumulative, u):
    """The bin k with cumulative[k] <= u < cumulative[k + 1] of an ascending table (n + 1,) from 0 to 1,
    u in [0, 1) (bisection; a bin of zero width is never returned)."""
    lo = 0
    hi = cumulative.shape[0] - 1  # invariant: cumulative[lo] <= u < cumulative[hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if cumulative[mid] <= u:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always", error_model="numpy")
def tabulated_landing(s, w1, W, cdf):
    """w2 drawn from the tabulated conditional density of w2/W given w1/W (exact inverse CDF).

    ``cdf[i, k]`` is the cumulative probability of the first k of the n2 uniform w2/W bins in the
    row i of the n1 uniform w1/W bins (``cdf[i, 0] = 0``, ``cdf[i, n2] = 1``); the density is
    constant within a bin, so with u uniform on [0, 1) and C[k] <= u < C[k + 1] the landing point
    is w2 = W (k + (u - C[k]) / (C[k + 1] - C[k])) / n2. A bin of zero probability is never chosen.
    """
    n1 = cdf.shape[0]
    n2 = cdf.shape[1] - 1
    i = min(int(w1 / W * n1), n1 - 1)
    s, u = uniform(s)
    lo = search_bin(cdf[i], u)
    frac = (u - cdf[i, lo]) / (cdf[i, lo + 1] - cdf[i, lo])
    return s, W * (lo + min(frac, 1.0)) / n2


@njit(cache=True, inline="always", error_model="numpy")
def landing(s, w1, W, mode, p_mix, cdf):
    """The landing half-chord w2 of an avalanche from w1, and whether it was redrawn (the mixing
    models of :mod:`rotdisp.montecarlo`): ``mode`` is the index of the model in
    :data:`~rotdisp.montecarlo.params.MIXING`.

    perfect: w2 = W sqrt(u) (Eq. 9); none: w2 = w1 (no draw); partial: with probability p_mix
    redrawn from Eq. 9, else w2 = w1 -- one uniform u decides and draws, u < p_mix and then
    w2 = W sqrt(u / p_mix) (u / p_mix is uniform on [0, 1) given u < p_mix), so p_mix = 1 draws
    exactly the numbers of perfect and p_mix = 0 (no draw) those of none; tabulated:
    :func:`tabulated_landing`.
    """
    if mode == MODE_PERFECT:
        s, u = uniform(s)
        return s, W * math.sqrt(u), True
    if mode == MODE_PARTIAL:
        if p_mix > 0.0:
            s, u = uniform(s)
            if u < p_mix:
                return s, W * math.sqrt(u / p_mix), True
        return s, w1, False
    if mode == MODE_TABULATED:
        s, w2 = tabulated_landing(s, w1, W, cdf)
        return s, w2, True
    return s, w1, False


@njit(cache=True, inline="always", error_model="numpy")
def floored(t_s, shorter_arc):
    """A time in the layer t_s [s] floored at -``shorter_arc`` / 2, the shorter of the rigid arcs T(w1), T(w2)
    halved (:mod:`rotdisp.montecarlo`: it keeps a particle's steps in order; a t_s >= 0 is never changed).

    The floor is taken in a branch, not as ``max(t_s, -shorter_arc / 2)``: the select made the event
    loop's clock wait for T(w2) at every avalanche and the kernel 1.6x slower, also with t_s = 0
    (``benchmarks/mc_throughput.py``, docs/performance.md); the branch gives the same numbers."""
    if t_s < 0.0:
        t_s = max(t_s, -0.5 * shorter_arc)
    return t_s


@njit(cache=True, inline="always", error_model="numpy")
def layer_time(w1, w2, t0, slope, shorter_arc):
    """Time in the flowing layer of an avalanche from w1 to w2: t_s = t0 + slope (w1 + w2) [s], :func:`floored`."""
    return floored(t0 + slope * (w1 + w2), shorter_arc)


@njit(cache=True, inline="always", error_model="numpy")
def initial_position(s, radius, d, W, omega):
    """A particle's start, uniform over the bed's cross-section: (s, w1, t1, T(w1)) from stream state ``s``.

    The point is drawn by rejection from the box of the bed segment {x^2 + q^2 <= R^2, q >= d}
    (q the distance below the axis; the rotation carries the point towards +x); w1 is the
    half-chord of its circle, t1 the time it reaches the surface at A and T(w1) its period.
    """
    depth = radius - d
    r2max = radius * radius
    while True:
        s, ux = uniform(s)
        s, uq = uniform(s)
        x = W * (2.0 * ux - 1.0)
        q = d + depth * uq
        if x * x + q * q <= r2max:
            break
    w1 = math.sqrt(max(x * x + q * q - d * d, 0.0))
    half_arc = arc_half_angle(w1, d)
    return s, w1, (half_arc - math.atan2(x, q)) / omega, 2.0 * half_arc / omega


@njit(cache=True, inline="always", error_model="numpy")
def stationary_position(s, d, W, omega, weights):
    """A particle's start in the landing chain's stationary state (:mod:`rotdisp.montecarlo.landing`,
    :func:`~rotdisp.montecarlo.landing.start_table`): (s, w1, t1, T(w1)) from stream state ``s``.

    A bin k is drawn by the cumulative ``weights`` (n2 + 1,) of pi_k T(w_k+), a w1 uniform in it and
    kept with probability T(w1) / T(w_k+), so w1 has the density pi_k T(w1); the time t1 to the
    take-off at A is uniform on [0, T(w1)) (a uniform phase along the arc).
    """
    n2 = weights.shape[0] - 1
    while True:
        s, u = uniform(s)
        k = search_bin(weights, u)
        s, v = uniform(s)
        w1 = W * (k + v) / n2
        s, a = uniform(s)
        if a * arc_half_angle(W * (k + 1) / n2, d) <= arc_half_angle(w1, d):
            break
    period = 2.0 * arc_half_angle(w1, d) / omega
    s, phase = uniform(s)
    return s, w1, phase * period, period


@njit(cache=True, inline="always", error_model="numpy")
def start_position(s, radius, d, W, omega, weights):
    """:func:`initial_position` where ``weights`` is :data:`BED_START`, else :func:`stationary_position`."""
    if weights.shape[0] > 1:
        return stationary_position(s, d, W, omega, weights)
    return initial_position(s, radius, d, W, omega)


@njit(cache=True, inline="always", error_model="numpy")
def avalanche(s, w1, W, c0, c1, sigma, mode, p_mix, cdf, offset=True):
    """One avalanche from A at w1: (s, w2, dz, extra, moved), the landing point (:func:`landing`), the
    axial step dz = c0 + c1 (w1 + w2) + extra, its collisional part extra = sigma (w1 + w2) xi (Eq. 7
    with c0 = 0, c1 = tan alpha) and whether w2 was redrawn; ``offset`` False (a constant at the call,
    where c0 = 0) leaves out the add of c0 (the same numbers)."""
    s, w2, moved = landing(s, w1, W, mode, p_mix, cdf)
    span = w1 + w2
    dz = c0 + c1 * span if offset else c1 * span
    extra = 0.0
    if sigma > 0.0:
        s, xi = normal(s)
        extra = sigma * span * xi
        dz += extra
    return s, w2, dz, extra, moved


@njit(cache=True, inline="always", error_model="numpy")
def cycle(s, w1, period, d, W, two_over_omega, step, timing, mode, p_mix, cdf, coupled=True):
    """The avalanche that ends a rigid arc of ``period`` [s] at A (w1): (s, w2, dz, t_s, landed), the landing
    point and axial step (:func:`avalanche`, ``step`` = (c0, c1, sigma)), the time in the layer
    t_s = t0 + slope (w1 + w2) + kappa extra + noise eta (``timing`` = (t0, slope, kappa, noise, width);
    eta ~ N(0, 1) drawn only where noise > 0), :func:`floored`, and the landing arc T(w2) [s].

    ``coupled`` False (a constant at the call: the event loop's, where c0 = kappa = noise = 0) leaves out
    those terms altogether: their branches alone made Eq. 7's loop 16-25 % slower (``benchmarks/mc_throughput.py``)."""
    s, w2, dz, extra, moved = avalanche(s, w1, W, step[0], step[1], step[2], mode, p_mix, cdf, coupled)
    landed = two_over_omega * arc_half_angle(w2, d) if moved else period
    t_s = timing[0] + timing[1] * (w1 + w2)
    if coupled:
        if timing[2] != 0.0:
            t_s += timing[2] * extra
        if timing[3] > 0.0:
            s, eta = normal(s)
            t_s += timing[3] * eta
    return s, w2, dz, floored(t_s, min(period, landed)), landed


@njit(cache=True, error_model="numpy")
def renewal_position(s, d, W, omega, law, step, timing, mode, p_mix, cdf, longest):
    """A particle's start in the landing chain's equilibrium renewal state (``start = "renewal"``):
    (s, w1, t, T(w1), w2, dz, t_s, T(w2)), the avalanche in progress from w1 to w2 that took off at t <= 0.

    A cycle (the layer from w1, then the rigid arc of w2) is drawn with the probability pi(w1) P(w2 | w1)
    of its landing points (``law``: the cumulative (n2 + 1,) of pi; w1 uniform in its bin) and kept with
    probability (t_s + T(w2)) / ``longest`` (rejection by its length: the cycle that covers a fixed
    time), and the particle is a time uniform on [0, t_s + T(w2)) past its take-off."""
    n2 = law.shape[0] - 1
    two_over_omega = 2.0 / omega
    while True:
        s, u = uniform(s)
        k = search_bin(law, u)
        s, v = uniform(s)
        w1 = W * (k + v) / n2
        period = two_over_omega * arc_half_angle(w1, d)
        s, w2, dz, t_s, landed = cycle(s, w1, period, d, W, two_over_omega, step, timing, mode, p_mix, cdf)
        s, a = uniform(s)
        if a * longest <= t_s + landed:
            break
    s, u = uniform(s)
    return s, w1, -u * (t_s + landed), period, w2, dz, t_s, landed


@njit(cache=True, inline="always", error_model="numpy")
def book(acc, j, z, zn, dz):
    """Add a particle's move from z to zn (dz = zn - z, as drawn) to bin j of the difference array ``acc``
    (n_times, 5): dz and zn^p - z^p, p = 2..4 (column 4 counts the avalanches: the caller's)."""
    z2 = z * z
    zn2 = zn * zn
    acc[j, 0] += dz
    acc[j, 1] += zn2 - z2
    acc[j, 2] += zn2 * zn - z2 * z
    acc[j, 3] += zn2 * zn2 - z2 * z2


@njit(cache=True, inline="always", error_model="numpy")
def ramp(acc, z, dz, t_a, width, dt_out, n_times):
    """A step dz made at a uniform rate over [t_a, t_a + width] (width > 0), booked at every output time
    it covers, its avalanche counted at the middle; returns the new z. The part before t = 0 is not
    counted (z(0) is the position then), a step over by t = 0 not at all."""
    t_b = t_a + width
    if t_b < 0.0:
        return z
    inv_dt = 1.0 / dt_out
    t_first = max(t_a, 0.0)
    rate = dz / width
    base = z - rate * (t_first - t_a)  # the path through z at t_first
    j = int(math.ceil(t_first * inv_dt))
    z_at = z
    while j < n_times and j * dt_out < t_b:
        z_j = base + rate * (j * dt_out - t_a)
        book(acc, j, z_at, z_j, z_j - z_at)
        z_at = z_j
        j += 1
    z_end = base + dz
    if j < n_times:  # the first output time at or after t_b
        book(acc, j, z_at, z_end, z_end - z_at)
    middle = t_a + 0.5 * width
    if middle >= 0.0:
        jm = int(math.ceil(middle * inv_dt))
        if jm < n_times:
            acc[jm, 4] += 1.0
    return z_end


@njit(cache=True, inline="always", error_model="numpy")
def uses_cycles_model(step, timing):
    """Whether a run uses the cycles' model beyond Eq. 7 with a layer time: an offset c0, a coupling kappa, a
    noise or a step width (:func:`cycle`, :func:`ramp`)."""
    return step[0] != 0.0 or timing[2] != 0.0 or timing[3] > 0.0 or timing[4] > 0.0


@njit(cache=True, error_model="numpy")
def history(acc, s, inputs, full):
    """One particle's history from its stream state ``s``, its moves booked into the difference array ``acc``
    (n_times, 5); ``inputs`` are the RMSD kernel's arguments from ``radius`` on. ``full``: a constant at
    the call, :func:`uses_cycles_model`; False compiles Eq. 7's loop without the cycles' terms
    (:func:`cycle`) and the step width's branch."""
    radius, d, W, step, timing, mode, p_mix, cdf, start_kind, start, longest, omega, dt_out, n_times = inputs
    t_last = (n_times - 1) * dt_out
    inv_dt = 1.0 / dt_out
    two_over_omega = 2.0 / omega
    width = timing[4]
    pending = start_kind == START_RENEWAL
    w2 = dz = t_s = landed = 0.0
    if pending:  # the first avalanche is the one in progress
        s, w1, t, period, w2, dz, t_s, landed = renewal_position(
            s, d, W, omega, start, step, timing, mode, p_mix, cdf, longest
        )
    else:
        s, w1, t, period = start_position(s, radius, d, W, omega, start)
    z = 0.0
    t_free = -np.inf  # when the previous step's motion ended (a step width)
    while True:  # until a step is booked after t_last (with t_s < 0 that may be one taking off later)
        if pending:
            pending = False
        else:
            s, w2, dz, t_s, landed = cycle(s, w1, period, d, W, two_over_omega, step, timing, mode, p_mix, cdf, full)
        if full and width > 0.0:
            t_a = max(t + 0.5 * (t_s - width), t_free)
            if t_a > t_last:
                break
            t_free = t_a + width
            z = ramp(acc, z, dz, t_a, width, dt_out, n_times)
        else:
            t_book = t + 0.5 * t_s
            if t_book > t_last:
                break
            if t_book >= 0.0:  # a step booked before t = 0 (t_s < 0) precedes the observation
                zn = z + dz
                j = min(int(math.ceil(t_book * inv_dt)), n_times - 1)
                book(acc, j, z, zn, dz)
                acc[j, 4] += 1.0
                z = zn
        period = landed
        t += t_s
        t += period
        w1 = w2


@njit(cache=True, parallel=True, error_model="numpy")
def _power_sums(
    n_particles, seed, radius, d, W, step, timing, mode, p_mix, cdf, start_kind, start, longest, omega, dt_out, n_times
):
    """Power sums S_p(t_j) = sum_i z_i(t_j)^p, p = 1..4, and the number of avalanches up to t_j,
    as an (n_times, 5) array.

    An avalanche that leaves the bed at time t is booked at t + t_s / 2, the middle of its time
    t_s in the layer, and the particle rejoins rigid rotation at t + t_s; with t_s = 0 this is
    the instantaneous avalanche (t + 0.0 is t exactly, so the numbers are those of t_s = 0). A
    negative t_s (a cycle shorter than its rigid arc, :func:`floored`) can book a particle's first
    step before t = 0: it is not counted, and z(0) is the position after it. With a step width
    (``timing[4]`` > 0) the step is made over that time instead (:func:`ramp`), centred on the middle
    of t_s and starting no earlier than the previous one ended. ``step``, ``timing``: :func:`cycle`;
    ``start_kind``: the index of the start in :data:`~rotdisp.montecarlo.params.START`, ``start`` its
    table (:func:`start_weights`), ``longest`` the renewal start's bound on a cycle (:func:`longest_cycle`)."""
    acc = np.zeros((N_CHUNKS, n_times, 5))
    full = uses_cycles_model(step, timing)
    for c in prange(N_CHUNKS):
        lo = c * n_particles // N_CHUNKS
        hi = (c + 1) * n_particles // N_CHUNKS
        acc_c = acc[c]
        inputs = (radius, d, W, step, timing, mode, p_mix, cdf, start_kind, start, longest, omega, dt_out, n_times)
        for i in range(lo, hi):
            if full:
                history(acc_c, stream(seed, i), inputs, True)
            else:
                history(acc_c, stream(seed, i), inputs, False)
    out = np.zeros((n_times, 5))
    for c in range(N_CHUNKS):
        out += acc[c]
    for j in range(1, n_times):
        out[j] += out[j - 1]
    return out


def longest_cycle(p: MonteCarloParams, d: float, W: float) -> float:
    """A bound [s] on a cycle t_s + T(w2) for the renewal start's rejection (:func:`renewal_position`): the
    longest arc T(W), the layer time's line at its longest, and six standard deviations of its noise and
    of its share kappa sigma (w1 + w2) xi of the step (a longer draw, probability below 2e-9, is kept
    with probability 1 instead of its length's)."""
    t0, slope, kappa, noise, _ = p.timing
    arc = math.atan2(W, d) / (math.pi * p.rps)
    return arc + max(0.0, t0, t0 + 2.0 * slope * W) + 6.0 * (noise + abs(kappa) * p.sigma * 2.0 * W)


def kernel_inputs(p: MonteCarloParams, cdf: np.ndarray | None) -> tuple:
    """The arguments the event loops share, after ``n_particles, seed``: (radius, d, W, step, timing, mode,
    p_mix, cdf, start_kind, start, longest, omega) of the run ``p`` with the landing table ``cdf``."""
    h = p.depth
    d = p.radius - h
    W = geometry.half_chord(h, p.radius)
    return (
        p.radius,
        d,
        W,
        p.step,
        p.timing,
        MIXING.index(p.mixing),
        0.0 if p.mixing_p is None else p.mixing_p,
        NO_TABLE if cdf is None else np.ascontiguousarray(cdf, dtype=np.float64),
        START.index(p.start),
        start_weights(p.start, cdf, d, W, p.landing_table),
        longest_cycle(p, d, W),
        2.0 * math.pi * p.rps,
    )


def moments(p: MonteCarloParams, cdf: np.ndarray | None = None) -> np.ndarray:
    """Run the kernel for ``p``: power sums S_1..S_4 of z and the avalanche count at every output
    time, shape (n_times, 5). ``cdf``: the landing table of ``mixing = "tabulated"`` as
    :func:`rotdisp.montecarlo.landing.landing_cdf` gives it (read from ``p.landing_table`` if None)."""
    if p.mixing == "tabulated" and cdf is None:
        from rotdisp.montecarlo.landing import read_landing_cdf

        cdf = read_landing_cdf(p.landing_table, p.landing_variable)
    return _power_sums(p.particles, p.seed, *kernel_inputs(p, cdf), p.dt_out, p.n_times)


def start_weights(start: str, cdf: np.ndarray | None, d: float, W: float, source: str | None = None) -> np.ndarray:
    """The table of the start ``start``: :data:`BED_START` for "bed" (:func:`start_position`), the stationary
    start's weights for "stationary" (:func:`rotdisp.montecarlo.landing.start_table`) and the cumulative
    stationary law of the landing points for "renewal" (:func:`renewal_position`), of the landing table ``cdf``."""
    if start == "bed":
        return BED_START
    from rotdisp.montecarlo.landing import renewal_table, start_table

    return (start_table if start == "stationary" else renewal_table)(cdf, d, W, str(source))
