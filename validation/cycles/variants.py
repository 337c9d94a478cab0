"""The measured Monte Carlo's event loop with the variants the exploratory scripts of this folder try (issue 18).

One loop for stationary_start.py, step_law.py and coupling.py: rotdisp.montecarlo.kernel's pieces (the landing
table, the layer time's line and floor, the starts, the random streams) with

- the start: 0 uniform over the bed, 1 the package's stationary start, 2 the equilibrium renewal start (a cycle
  drawn with probability pi(w1) P(w2 | w1) (t_s + T(w2)), a uniform time in it since its take-off);
- the step c0 + c1 L + sigma L xi (Eq. 7: c0 = 0, c1 = tan alpha);
- the layer time t0 + slope L + kappa sigma L xi (+ noise eta, an independent N(0, 1) drawn only where
  noise > 0), floored at -min(T(w1), T(w2)) / 2 as in the package;
- ``ramp``: a step of t_s > 0 moved through the layer at a uniform rate (z at every output time inside the
  avalanche interpolated, the part after t = 0 counted) instead of booked at the middle of t_s;
- ``width`` > 0: the step moved at a uniform rate over ``width`` seconds centred on the middle of t_s instead
  (the DEM's own axial motion within a cycle, measured in validation/long_record/step_shape.py).

Returns RMSD(t) = <z^2> - <z>^2 at the output times [m^2] and the mean displacement [m].
"""

import math

import numpy as np
from numba import njit, prange

from rotdisp.montecarlo.kernel import (
    MODE_TABULATED,
    arc_half_angle,
    initial_position,
    landing,
    layer_time,
    search_bin,
    stationary_position,
)
from rotdisp.montecarlo.params import N_CHUNKS
from rotdisp.montecarlo.rng import normal, stream, uniform


@njit
def _bin(s, table):
    """A bin k drawn by the cumulative ``table`` (n + 1,), and a uniform v within it."""
    s, u = uniform(s)
    k = search_bin(table, u)
    s, v = uniform(s)
    return s, k, v


@njit
def _start_renewal(s, d, W, omega, cdf, stationary, t0, slope, longest):
    n = stationary.shape[0] - 1
    while True:
        s, k, v = _bin(s, stationary)
        w1 = W * (k + v) / n
        s, w2, _ = landing(s, w1, W, MODE_TABULATED, 0.0, cdf)
        t1 = 2.0 * arc_half_angle(w1, d) / omega
        t2 = 2.0 * arc_half_angle(w2, d) / omega
        t_s = layer_time(w1, w2, t0, slope, min(t1, t2))
        s, a = uniform(s)
        if a * longest <= t_s + t2:
            break
    s, u = uniform(s)
    return s, w1, w2, -u * (t_s + t2), t1


@njit
def _book(acc, z, z_new, t_j, dt_out, n_times):
    """Add the change of z and z^2 at time t_j to the bin of its output time."""
    j = min(int(math.ceil(t_j / dt_out)), n_times - 1)
    acc[j, 0] += z_new - z
    acc[j, 1] += z_new * z_new - z * z


@njit
def _ramp(acc, z, dz, t_a, t_s, dt_out, n_times):
    """A step moved through the layer at a uniform rate from t_a to t_a + t_s (the part after t = 0):
    z at every output time inside, then z + dz; returns the new z (z itself for a ramp before t = 0)."""
    t_b = t_a + t_s
    if t_b < 0.0:
        return z
    t_first = max(t_a, 0.0)
    j = int(math.ceil(t_first / dt_out))
    z_at = z
    base = z - dz * (t_first - t_a) / t_s
    while j < n_times and j * dt_out < t_b:
        z_j = base + dz * (j * dt_out - t_a) / t_s
        _book(acc, z_at, z_j, j * dt_out, dt_out, n_times)
        z_at = z_j
        j += 1
    if t_b <= (n_times - 1) * dt_out:
        _book(acc, z_at, base + dz, t_b, dt_out, n_times)
    return base + dz


@njit(parallel=True)
def _sums(
    n, seed, radius, d, W, cdf, start, weighted, stationary, longest,
    c0, c1, sigma, t0, slope, kappa, noise, ramp, width, omega, dt_out, n_times,
):  # fmt: skip
    acc = np.zeros((N_CHUNKS, n_times, 2))
    t_last = (n_times - 1) * dt_out
    for c in prange(N_CHUNKS):
        for i in range(c * n // N_CHUNKS, (c + 1) * n // N_CHUNKS):
            s = stream(seed, i)
            w_next = -1.0
            if start == 1:
                s, w1, t, period = stationary_position(s, d, W, omega, weighted)
            elif start == 2:
                s, w1, w_next, t, period = _start_renewal(s, d, W, omega, cdf, stationary, t0, slope, longest)
            else:
                s, w1, t, period = initial_position(s, radius, d, W, omega)
            z = 0.0
            while True:
                s, w2, _ = landing(s, w1, W, MODE_TABULATED, 0.0, cdf)
                s, xi = normal(s)
                if w_next >= 0.0:  # the renewal start's avalanche in progress lands where it was drawn
                    w2 = w_next
                    s, xi = normal(s)
                    w_next = -1.0
                span = w1 + w2
                extra = sigma * span * xi
                dz = c0 + c1 * span + extra
                landed = 2.0 * arc_half_angle(w2, d) / omega
                t_s = t0 + slope * span + kappa * extra
                if noise > 0.0:
                    s, eta = normal(s)
                    t_s += noise * eta
                t_s = max(t_s, -0.5 * min(period, landed))
                if width > 0.0:
                    t_a = t + 0.5 * (t_s - width)
                    if t_a > t_last:
                        break
                    z = _ramp(acc[c], z, dz, t_a, width, dt_out, n_times)
                elif ramp and t_s > 0.0:
                    if t > t_last:
                        break
                    z = _ramp(acc[c], z, dz, t, t_s, dt_out, n_times)
                else:
                    t_book = t + 0.5 * t_s
                    if t_book > t_last:
                        break
                    if t_book >= 0.0:
                        _book(acc[c], z, z + dz, t_book, dt_out, n_times)
                        z = z + dz
                period = landed
                t += t_s + period
                w1 = w2
    out = acc.sum(axis=0)
    for j in range(1, n_times):
        out[j] += out[j - 1]
    return out / n


def rmsd(point: dict, n: int, seed: int, n_times: int, cdf, *, start=1, c0=0.0, c1=None, sigma=None, kappa=0.0,
         noise=0.0, ramp=False, width=0.0):  # fmt: skip
    """RMSD(t) [m^2] and the mean displacement [m] of the measured Monte Carlo point ``point`` (a point file's
    attributes) with the variants above; c1 and sigma default to the point's tan alpha and sigma."""
    from rotdisp.montecarlo.landing import start_table, stationary_law

    R = point["radius"]
    d, W = R - point["depth"], point["half_chord"]
    omega = 2.0 * math.pi * point["rps"]
    t0, slope = point["transit_t0"], point["transit_slope"]
    pi = stationary_law(cdf)
    longest = 2.0 * math.pi / omega + max(0.0, t0 + 2.0 * slope * W)
    s1, s2 = _sums(
        n, seed, R, d, W, cdf, start, start_table(cdf, d, W), np.r_[0.0, np.cumsum(pi)], longest,
        c0, point["tan_alpha"] if c1 is None else c1, point["sigma"] if sigma is None else sigma,
        t0, slope, kappa, noise, ramp, width, omega, point["dt_out"], n_times,
    ).T  # fmt: skip
    return s2 - s1 * s1, s1
