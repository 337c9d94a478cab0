r"""Event-driven Monte Carlo model of axial dispersion in rolling mode (paper Section 2).

Model
-----
A bed of uniform depth h fills the fraction ``fill`` of the cross-section of a cylinder of
radius R inclined at beta and rotating at n rev/s (symbols and units: :mod:`rotdisp.geometry`).
Each of N point particles alternates between

1. rigid-body rotation on its circle of radius r = sqrt(d^2 + w^2) about the axis, at
   constant axial position, for the time T(w) = atan2(w, d) / (pi n) it takes to sweep the
   arc of that circle inside the bed (d = R - h); and
2. an instantaneous avalanche from A (distance w1 = w from the surface centre line, on the
   rising side) down the line of steepest descent to B (w2, on the falling side), which moves
   it axially by

       Delta z = (w1 + w2) (tan alpha + sigma xi),     xi ~ N(0, 1)          (Eq. 7 + collisional term)

   with tan alpha from Eq. 6 and sigma the collisional dispersion constant (paper: 0.055;
   0 switches it off). The landing point is drawn from

       perfect mixing:  p(w2) = 2 w2 / W^2 on [0, W], independent of w1     (Eq. 9, W = sqrt(2Rh - h^2))
       no mixing:       w2 = w1.

Initially the particles are uniform over the bed cross-section at z = 0, so a particle on the
circle of half-chord w first reaches the surface after a time uniform on [0, T(w)].

Outputs on the grid t_j = j dt_out, j = 0 .. M (t_M <= t_end), with z(t) right-continuous
(an avalanche at t_j counts at t_j):

       mean_dz(t) = <z(t) - z(0)>,
       rmsd(t)    = <(z(t) - z(0))^2> - <z(t) - z(0)>^2                        (Eq. 2)

plus their sampling standard errors, sqrt(rmsd / N) and sqrt((m4 - rmsd^2) / N) with m4 the
fourth central moment, and the mean number of avalanches per particle.

Algorithm
---------
No time stepping: each particle's avalanche times and displacements are generated exactly, one
event after another. Every avalanche at time t_k changes the particle's z from z to z' and
adds z'^p - z^p (p = 1..4), and 1 to the count, in bin ceil(t_k / dt_out) of a difference
array; a cumulative sum over the bins at the end gives the power sums at every output time. Cost
O(avalanches + output times), memory O(N + output times) (no N x T array). Particles are
processed in a fixed number of chunks in parallel, each with its own difference array, and each
particle draws from its own random stream (:mod:`rotdisp.rng`), so a seed gives the same numbers
for any number of threads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)
from rotdisp import geometry
from rotdisp.io import provenance
from rotdisp.rng import normal, stream, uniform
from rotdisp.validation import check_choice, check_int, check_range

MIXING = ("perfect", "none")
#: the paper's collisional dispersion constant (Section 2, Fig. 4)
SIGMA_PAPER = 0.055
#: chunks the particles are split into; fixed so results do not depend on the thread count
N_CHUNKS = 64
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
    series = r * (1.0 + r2 * (-1.0 / 3.0 + r2 * (0.2 + r2 * (-1.0 / 7.0 + r2 * (1.0 / 9.0 + r2 * (
        -1.0 / 11.0 + r2 / 13.0))))))
    a = _ATAN_GRID[k] + series
    return _HALF_PI - a if w > d else a


@njit(cache=True, parallel=True, error_model="numpy")
def _power_sums(n_particles, seed, radius, d, W, tan_a, sigma, perfect, omega, dt_out, n_times):
    """Power sums S_p(t_j) = sum_i z_i(t_j)^p, p = 1..4, and the number of avalanches up to t_j,
    as an (n_times, 5) array."""
    acc = np.zeros((N_CHUNKS, n_times, 5))
    t_last = (n_times - 1) * dt_out
    inv_dt = 1.0 / dt_out
    two_over_omega = 2.0 / omega
    depth = radius - d
    r2max = radius * radius
    for c in prange(N_CHUNKS):
        lo = c * n_particles // N_CHUNKS
        hi = (c + 1) * n_particles // N_CHUNKS
        for i in range(lo, hi):
            s = stream(seed, i)
            # uniform point of the bed segment {x^2 + q^2 <= R^2, q >= d} by rejection from its box;
            # q = distance below the axis, the rotation carries the point towards +x
            while True:
                s, ux = uniform(s)
                s, uq = uniform(s)
                x = W * (2.0 * ux - 1.0)
                q = d + depth * uq
                if x * x + q * q <= r2max:
                    break
            w1 = math.sqrt(max(x * x + q * q - d * d, 0.0))
            half_arc = arc_half_angle(w1, d)
            t = (half_arc - math.atan2(x, q)) / omega  # time to reach the surface at A
            period = 2.0 * half_arc / omega            # T(w1); constant without mixing
            z = 0.0
            while t <= t_last:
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
    return _power_sums(p.particles, p.seed, p.radius, d, W, p.tan_alpha, p.sigma, p.mixing == "perfect",
                       2.0 * math.pi * p.rps, p.dt_out, p.n_times)


def summarise(sums: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Mean, RMSD (Eq. 2), their sampling standard errors and the mean avalanche count per particle
    from the power sums and counts of ``n`` samples."""
    m1, m2, m3, m4, count = (sums[:, k] / n for k in range(5))
    var = np.maximum(m2 - m1 * m1, 0.0)
    mu4 = m4 - 4.0 * m1 * m3 + 6.0 * m1 * m1 * m2 - 3.0 * m1**4  # fourth central moment
    return {
        "mean_dz": m1,
        "rmsd": var,
        "mean_dz_se": np.sqrt(var / n),
        "rmsd_se": np.sqrt(np.maximum(mu4 - var * var, 0.0) / n),
        "avalanches": count,
    }


VARIABLES = {
    "rmsd": ("m2", "mean square axial displacement relative to the mean displacement (RMSD, Eq. 2)"),
    "mean_dz": ("m", "mean axial displacement <z(t) - z(0)>, positive in the direction of bulk flow"),
    "rmsd_se": ("m2", "sampling standard error of rmsd, sqrt((mu4 - rmsd^2) / N)"),
    "mean_dz_se": ("m", "sampling standard error of mean_dz, sqrt(rmsd / N)"),
    "avalanches": ("1", "mean number of avalanches per particle since t = 0"),
}


def simulate(fill: float, beta: float, gamma: float, mixing: str, sigma: float, particles: int,
             seed: int, t_end: float, dt_out: float, radius: float = 0.05,
             rps: float = 1.0 / 12.0) -> xr.Dataset:
    """Run the Monte Carlo model and return RMSD(t) and the mean displacement as an xarray Dataset.

    Parameters are those of :class:`MonteCarloParams` (angles in degrees, SI otherwise). The
    Dataset has data variables ``rmsd`` [m^2], ``mean_dz`` [m] and their standard errors on
    coordinate ``t`` [s], auxiliary coordinate ``tn`` (revolutions), and the inputs, ``tan_alpha``,
    the bed depth and the Froude number as attributes. Warns when the Froude number is outside
    the rolling-mode range.
    """
    p = MonteCarloParams(fill, beta, gamma, mixing, sigma, particles, seed, t_end, dt_out, radius, rps)
    return to_dataset(p, summarise(moments(p), p.particles))


def to_dataset(p: MonteCarloParams, fields: dict[str, np.ndarray]) -> xr.Dataset:
    """Label the outputs of a run of ``p`` with coordinates, units and provenance."""
    t = p.times
    coords = {
        "t": ("t", t, {"units": "s", "long_name": "time since the start", "standard_name": "time"}),
        "tn": ("t", t * p.rps, {"units": "1", "long_name": "number of revolutions t n"}),
    }
    data = {name: ("t", fields[name], {"units": u, "long_name": ln}) for name, (u, ln) in VARIABLES.items()}
    h = p.depth
    attrs = provenance(
        p, model="montecarlo", title="rotdisp Monte Carlo model of axial dispersion (rolling mode)",
        tan_alpha=p.tan_alpha, depth=h, half_chord=geometry.half_chord(h, p.radius),
        froude=geometry.froude(p.rps, p.radius, warn=True),
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)


def power_sums_numpy(p: MonteCarloParams) -> np.ndarray:
    """The same event-driven model as :func:`moments`, written as a plain vectorised numpy loop.

    One iteration advances every particle still inside the time window by one avalanche. It uses
    numpy's PCG64 generator instead of the per-particle streams, so it is an independent
    implementation (tests compare the two statistically) and the baseline of
    ``benchmarks/mc_throughput.py``.
    """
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
    live = np.flatnonzero(t <= t_last)
    while live.size:
        wa = w1[live]
        wb = W * np.sqrt(rng.random(live.size)) if p.mixing == "perfect" else wa
        span = wa + wb
        dz = p.tan_alpha * span
        if p.sigma > 0.0:
            dz = dz + p.sigma * span * rng.standard_normal(live.size)
        z0 = z[live]
        z1 = z0 + dz
        j = np.minimum(np.ceil(t[live] / p.dt_out).astype(np.int64), p.n_times - 1)
        for k in range(4):
            sums[:, k] += np.bincount(j, weights=z1 ** (k + 1) - z0 ** (k + 1), minlength=p.n_times)
        sums[:, 4] += np.bincount(j, minlength=p.n_times)
        z[live], w1[live] = z1, wb
        t[live] += 2.0 * np.arctan2(wb, d) / omega
        live = live[t[live] <= t_last]
    return np.cumsum(sums, axis=0)
