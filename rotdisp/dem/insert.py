"""Initial bed of the drum: random non-overlapping insertion (paper Section 3: the bed is
inserted, then settles under gravity with the cylinder at rest).

Symbols (SI): d nominal diameter, d_max = d (1 + size_spread) [m]; R cylinder radius,
L cell length [m]; d_r roughener diameter [m]; s lattice spacing of the candidate sites
[m]; N_p particle number (:meth:`~rotdisp.dem.params.DEMParams.particle_number`).
Numpy only (no kernels).
"""

from __future__ import annotations

import math

import numpy as np

from rotdisp.dem.params import DEMParams


def _spacings(p: DEMParams):
    """The lattice spacings :func:`insert_bed` tries, largest first: 1.25 d_max, then / 1.02 down to d_max."""
    s = 1.25 * p.d_max
    while True:
        yield s
        if s <= p.d_max:
            return
        s = max(p.d_max, s / 1.02)


def _wall(p: DEMParams) -> float:
    """Innermost wall point [m]: the wall, or the rougheners' inner side."""
    return p.radius - (p.roughener_diameter / 2.0 if p.n_rougheners else 0.0)


def _axial_sites(p: DEMParams, s: float) -> tuple[int, float]:
    """Sites along the axis at spacing ``s`` and their spacing sz = L / nz."""
    nz = int(p.length / s)
    return nz, p.length / nz


def insertion_capacity(p: DEMParams) -> int:
    """The most spheres :func:`insert_bed` can place for ``p``: its largest site count over the spacings
    it tries (it refuses ``n_particles`` above this). Counted column by column, without building the
    lattice, exactly as ``insert_bed`` decides (x^2 + y^2 <= r^2 in floating point), so it is cheap
    for any drum: what a workflow checks before any job."""
    best = 0
    for s in _spacings(p):
        r_site = _wall(p) - s / math.sqrt(2.0)
        nz, _ = _axial_sites(p, s)
        m = int(r_site / s) + 1
        g = np.arange(-m, m + 1) * s
        g2 = g[m:] ** 2  # 0, s, 2 s, ... squared (the grid is symmetric: (-k s)^2 == (k s)^2)
        r2 = r_site**2
        col = g * g  # each column x = g[i]: count |y| = k s with x^2 + y^2 <= r^2
        k = np.searchsorted(g2, r2 - col, side="right")  # a first guess, then exact in floating point
        for _ in range(4):
            up = (k < g2.size) & (col + g2[np.minimum(k, g2.size - 1)] <= r2)
            down = (k > 0) & (col + g2[np.maximum(k - 1, 0)] > r2)
            if not (up.any() or down.any()):
                break
            k = k + up - down
        per_column = np.where(k > 0, 2 * k - 1, 0)  # k values 0..k-1 on each side of y = 0
        best = max(best, int(per_column.sum()) * nz)
    return best


def check_capacity(p: DEMParams) -> int:
    """The particle number of ``p`` if :func:`insert_bed` can place it, else ``ValueError`` naming it."""
    n, capacity = p.particle_number(), insertion_capacity(p)
    if capacity < n:
        raise ValueError(
            f"n_particles = {n} is out of range: at most {capacity} spheres fit the drum at insertion "
            f"(radius {p.radius} m, length {p.length} m, d_max {p.d_max:.4g} m); lower fill or "
            "n_particles"
        )
    return n


def insert_bed(p: DEMParams, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random non-overlapping insertion: positions (N, 3) [m] and diameters (N,) [m].

    Diameters are uniform in d (1 +- size_spread). Candidate sites form a cubic lattice of
    spacing s >= d_max inside the drum, clear of the wall and the rougheners; the N lowest
    sites (ties broken at random) are taken and every sphere is displaced at random by up
    to (s - d_i)/2 per coordinate, so no two spheres overlap. The spacing is the largest of
    1.25 d_max, 1.25 d_max / 1.02, ... that offers N sites; if even s = d_max does not,
    ValueError (before any lattice is built: :func:`insertion_capacity`). Particle indices are
    shuffled (load balance of the index chunks).
    """
    n = check_capacity(p)
    diam = p.d * (1.0 + p.size_spread * rng.uniform(-1.0, 1.0, n))
    wall = _wall(p)
    for s in _spacings(p):
        # a site at distance r_s holds sphere i inside if r_s + (s - d_i)/sqrt(2) + d_i/2 <= wall,
        # implied by r_s <= wall - s/sqrt(2) because d_i <= s
        r_site = wall - s / math.sqrt(2.0)
        nz, sz = _axial_sites(p, s)
        m = int(r_site / s) + 1
        g = (np.arange(-m, m + 1)) * s
        gx, gy = np.meshgrid(g, g, indexing="ij")
        inside = gx**2 + gy**2 <= r_site**2
        nsite = int(inside.sum()) * nz
        if nsite >= n:
            break
    cx, cy = gx[inside], gy[inside]
    sites = np.stack([np.repeat(cx, nz), np.repeat(cy, nz), np.tile((np.arange(nz) + 0.5) * sz, cx.size)], axis=1)
    key = np.lexsort((rng.random(len(sites)), sites[:, 1]))
    pos = sites[key[:n]]
    amp = 0.5 * (s - diam)[:, None]
    pos = pos + amp * rng.uniform(-1.0, 1.0, (n, 3))
    pos[:, 2] %= p.length
    perm = rng.permutation(n)
    return np.ascontiguousarray(pos[perm]), np.ascontiguousarray(diam[perm])
