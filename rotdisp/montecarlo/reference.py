"""An independent implementation of the Monte Carlo model: a plain vectorised numpy event loop.

It is the statistical cross-check of :mod:`rotdisp.montecarlo.kernel` in the tests and the
baseline of ``benchmarks/mc_throughput.py``.
"""

from __future__ import annotations

import math

import numpy as np

from rotdisp import geometry
from rotdisp.montecarlo.params import MonteCarloParams


def power_sums_numpy(p: MonteCarloParams) -> np.ndarray:
    """The same event-driven model as :func:`~rotdisp.montecarlo.kernel.moments`, as a plain vectorised numpy loop.

    One iteration advances every particle still inside the time window by one avalanche. It uses
    numpy's PCG64 generator instead of the per-particle streams, so it is an independent
    implementation (tests compare the two statistically) and the baseline of
    ``benchmarks/mc_throughput.py``. Mixing perfect, none and partial, with the time in the layer (its
    noise and coupling kappa) and the step line; not tabulated, a step width or a renewal start (``ValueError``).
    """
    if p.mixing == "tabulated":
        raise ValueError("mixing = 'tabulated' is not one of the reference's perfect, none, partial")
    if p.step_width > 0.0:
        raise ValueError(f"step_width = {p.step_width!r} s: the reference makes every step at once")
    rng = np.random.default_rng(p.seed)
    n, R = p.particles, p.radius
    h = p.depth
    d, W = R - h, geometry.half_chord(h, R)
    omega = 2.0 * math.pi * p.rps
    x, q = np.empty(n), np.empty(n)
    todo = np.arange(n)
    while todo.size:  # rejection sampling of the bed segment, as in the kernel
        xs, qs = W * (2.0 * rng.random(todo.size) - 1.0), d + h * rng.random(todo.size)
        ok = xs**2 + qs**2 <= R * R
        x[todo[ok]], q[todo[ok]] = xs[ok], qs[ok]
        todo = todo[~ok]
    w1 = np.sqrt(np.maximum(x**2 + q**2 - d * d, 0.0))
    t = (np.arctan2(w1, d) - np.arctan2(x, q)) / omega
    z = np.zeros(n)
    sums = np.zeros((p.n_times, 5))
    t_last = (p.n_times - 1) * p.dt_out
    # the earliest a step can be booked after its take-off t: t + min(t_s) / 2 (t_s < 0: a short cycle)
    # (the floor -T / 2 >= -pi / (2 Omega) where a noise or kappa makes t_s unbounded below)
    low = p.transit_t0 + min(0.0, p.transit_slope) * 2.0 * W
    if p.transit_noise > 0.0 or (p.transit_kappa != 0.0 and p.sigma > 0.0):
        low = -math.inf
    early = 0.5 * max(min(0.0, low), -0.5 * math.pi / omega)
    live = np.flatnonzero(t + early <= t_last)
    while live.size:
        wa = w1[live]
        if p.mixing == "perfect":
            wb = W * np.sqrt(rng.random(live.size))
        elif p.mixing == "partial":
            wb = np.where(rng.random(live.size) < p.mixing_p, W * np.sqrt(rng.random(live.size)), wa)
        else:
            wb = wa
        span = wa + wb
        c0, c1, sigma = p.step
        extra = sigma * span * rng.standard_normal(live.size) if sigma > 0.0 else np.zeros(live.size)
        dz = c0 + c1 * span + extra
        arc_a, arc_b = 2.0 * np.arctan2(wa, d) / omega, 2.0 * np.arctan2(wb, d) / omega
        t_s = p.transit_t0 + p.transit_slope * span + p.transit_kappa * extra
        if p.transit_noise > 0.0:
            t_s = t_s + p.transit_noise * rng.standard_normal(live.size)
        t_s = np.maximum(t_s, -0.5 * np.minimum(arc_a, arc_b))
        booked = t[live] + 0.5 * t_s <= t_last  # the step at the middle of the passage
        live, wa, wb, dz, t_s, arc_b = live[booked], wa[booked], wb[booked], dz[booked], t_s[booked], arc_b[booked]
        seen = t[live] + 0.5 * t_s >= 0.0  # a step booked before t = 0 (t_s < 0) is not counted
        z0 = z[live]
        z1 = np.where(seen, z0 + dz, z0)
        j = np.minimum(np.ceil(np.maximum(t[live] + 0.5 * t_s, 0.0) / p.dt_out).astype(np.int64), p.n_times - 1)
        for k in range(4):
            sums[:, k] += np.bincount(j, weights=z1 ** (k + 1) - z0 ** (k + 1), minlength=p.n_times)
        sums[:, 4] += np.bincount(j, weights=seen.astype(np.float64), minlength=p.n_times)
        z[live], w1[live] = z1, wb
        t[live] += t_s + arc_b
        live = live[t[live] + early <= t_last]
    return np.cumsum(sums, axis=0)
