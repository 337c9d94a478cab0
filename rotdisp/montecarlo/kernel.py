"""The compiled event loop of the Monte Carlo model: power sums of z at every output time.

See :mod:`rotdisp.montecarlo` for the model and the algorithm (difference-array accumulation,
one random stream per particle, a fixed number of chunks).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rotdisp import (
    geometry,
    kernelcache,  # noqa: F401  (cache invalidation across kernel files; before @njit)
)
from rotdisp.montecarlo.params import N_CHUNKS, MonteCarloParams
from rotdisp.montecarlo.rng import normal, stream, uniform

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
def avalanche(s, w1, W, tan_a, sigma, perfect):
    """One avalanche from A at w1: (s, w2, dz), the landing point (Eq. 9 or w2 = w1) and the axial
    step (Eq. 7 plus the collisional term sigma (w1 + w2) xi)."""
    if perfect:
        s, u = uniform(s)
        w2 = W * math.sqrt(u)
    else:
        w2 = w1
    span = w1 + w2
    dz = tan_a * span
    if sigma > 0.0:
        s, xi = normal(s)
        dz += sigma * span * xi
    return s, w2, dz


@njit(cache=True, parallel=True, error_model="numpy")
def _power_sums(n_particles, seed, radius, d, W, tan_a, sigma, perfect, omega, dt_out, n_times):
    """Power sums S_p(t_j) = sum_i z_i(t_j)^p, p = 1..4, and the number of avalanches up to t_j,
    as an (n_times, 5) array."""
    acc = np.zeros((N_CHUNKS, n_times, 5))
    t_last = (n_times - 1) * dt_out
    inv_dt = 1.0 / dt_out
    two_over_omega = 2.0 / omega
    for c in prange(N_CHUNKS):
        lo = c * n_particles // N_CHUNKS
        hi = (c + 1) * n_particles // N_CHUNKS
        for i in range(lo, hi):
            s, w1, t, period = initial_position(stream(seed, i), radius, d, W, omega)
            z = 0.0
            while t <= t_last:
                s, w2, dz = avalanche(s, w1, W, tan_a, sigma, perfect)
                zn = z + dz
                j = min(int(math.ceil(t * inv_dt)), n_times - 1)
                z2 = z * z
                zn2 = zn * zn
                acc[c, j, 0] += dz
                acc[c, j, 1] += zn2 - z2
                acc[c, j, 2] += zn2 * zn - z2 * z
                acc[c, j, 3] += zn2 * zn2 - z2 * z2
                acc[c, j, 4] += 1.0
                z = zn
                if perfect:
                    period = two_over_omega * arc_half_angle(w2, d)
                t += period
                w1 = w2
    out = np.zeros((n_times, 5))
    for c in range(N_CHUNKS):
        out += acc[c]
    for j in range(1, n_times):
        out[j] += out[j - 1]
    return out


def moments(p: MonteCarloParams) -> np.ndarray:
    """Run the kernel for ``p``: power sums S_1..S_4 of z and the avalanche count at every output
    time, shape (n_times, 5)."""
    h = p.depth
    d = p.radius - h
    W = geometry.half_chord(h, p.radius)
    return _power_sums(
        p.particles,
        p.seed,
        p.radius,
        d,
        W,
        p.tan_alpha,
        p.sigma,
        p.mixing == "perfect",
        2.0 * math.pi * p.rps,
        p.dt_out,
        p.n_times,
    )
