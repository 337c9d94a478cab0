"""Verlet neighbour list with a skin, built from a cell list: O(N), parallel over particles.

A pair (i, j) with i < j is listed in row i if |x_j - x_i| < r_i + r_j + skin, with the
minimum image along the periodic axis z (period L). The list stays valid (no contact can
be missed) as long as the two largest displacements since the build add up to less than
the skin; the caller rebuilds when :func:`rotdisp.dem.integrate.integrate` reports more.

Cell list: cells of edge >= cut = d_max + skin over the particles' bounding box in x, y
(no assumption about walls) and nz = floor(L / cut) >= 3 cells along the periodic z, so the
27 cells around a particle's cell are distinct; particles are bucketed by a counting sort.

Rows have a fixed capacity (``nbr.shape[1]``); a row that would overflow is truncated and
:func:`build` returns the largest row length it needed, which the caller must compare
with the capacity (jax-md's ``did_buffer_overflow``) and rebuild with more room.

Cells are numbered axial slab first, so :func:`spatial_order` (the cell-sorted particle
order) turns index chunks into axial slabs: the engine renumbers particles in that
order now and then, for cache locality.

Tangential spring histories live alongside the rows (``hist[i, k]`` belongs to the pair
(i, nbr[i, k])); :func:`transfer_history` carries them over to a new list, so contacts keep
their springs across rebuilds.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rotdisp import kernelcache  # noqa: F401  (cache invalidation across kernel files; before @njit)


@njit(cache=True, inline="always")
def nearest_image(dz, period):
    """The axial separation dz [m] of two positions in [0, period) taken to its nearest periodic image [m]."""
    if dz > 0.5 * period:
        return dz - period
    if dz < -0.5 * period:
        return dz + period
    return dz


@njit(cache=True, inline="always")
def listed(pos, j, xi, yi, zi, rc, length):
    """Whether particle j's centre is closer than rc [m] to (xi, yi, zi) [m], minimum image along z (period
    ``length`` [m]): the list's criterion, rc = r_i + r_j + skin."""
    ddx = pos[j, 0] - xi
    ddy = pos[j, 1] - yi
    ddz = nearest_image(pos[j, 2] - zi, length)
    return ddx * ddx + ddy * ddy + ddz * ddz < rc * rc


@njit(cache=True, inline="always")
def commit_row(i, end, pos, image, length, nbr, nn, phist, ref, nbr2, nn2, phist2):
    """Row i of a new list (nbr2, nn2, phist2) into the list (nbr, nn, phist): its nn2[i] used slots
    copied, the slots from there up to ``end`` cleared (nbr 0, history 0: clean checkpoints), and
    ref[i] = the particle's position with z unwrapped (pos, image, period ``length`` [m]), from
    which the next build's displacements count. Shared by the CPU and GPU kernels."""
    m = nn2[i]
    for k in range(m):
        nbr[i, k] = nbr2[i, k]
        phist[i, k, 0] = phist2[i, k, 0]
        phist[i, k, 1] = phist2[i, k, 1]
        phist[i, k, 2] = phist2[i, k, 2]
    for k in range(m, end):
        nbr[i, k] = 0
        phist[i, k, 0] = 0.0
        phist[i, k, 1] = 0.0
        phist[i, k, 2] = 0.0
    nn[i] = m
    ref[i, 0] = pos[i, 0]
    ref[i, 1] = pos[i, 1]
    ref[i, 2] = pos[i, 2] + image[i] * length


@njit(cache=True)
def _bin(pos, length, cut):
    n = pos.shape[0]
    xmin = pos[:, 0].min()
    ymin = pos[:, 1].min()
    nx = int((pos[:, 0].max() - xmin) / cut) + 1
    ny = int((pos[:, 1].max() - ymin) / cut) + 1
    nz = int(length / cut)
    cz = length / nz
    cell = np.empty(n, np.int64)
    for i in range(n):
        ix = int((pos[i, 0] - xmin) / cut)
        iy = int((pos[i, 1] - ymin) / cut)
        iz = int(pos[i, 2] / cz)
        if iz >= nz:
            iz = nz - 1
        if ix >= nx:
            ix = nx - 1
        if iy >= ny:
            iy = ny - 1
        cell[i] = (iz * nx + ix) * ny + iy  # z-major: cell order = axial slabs (spatial sort)
    ncell = nx * ny * nz
    start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        start[cell[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return cell, start, order, nx, ny, nz


@njit(cache=True)
def spatial_order(pos, length, cut):
    """Permutation sorting particles by cell, axial slab first (cache locality, even chunks)."""
    return _bin(pos, length, cut)[2]


@njit(cache=True, parallel=True)
def build(pos, radius, skin, length, nbr, nn):
    """Fill ``nbr`` (N, cap) int32 and ``nn`` (N,) int32 with the half list; returns max row length.

    pos (N, 3) with z in [0, L) [m]; radius (N,) [m]; skin [m]; length L [m]. If the return
    value exceeds ``nbr.shape[1]`` the rows are truncated and the list is unusable.
    """
    n = pos.shape[0]
    cap = nbr.shape[1]
    cut = 2.0 * radius.max() + skin
    cell, start, order, nx, ny, nz = _bin(pos, length, cut)
    need = np.zeros(n, np.int64)
    for i in prange(n):
        c = cell[i]
        iy = c % ny
        ix = (c // ny) % nx
        iz = c // (nx * ny)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i] + skin
        cnt = 0
        ay0 = max(iy - 1, 0)
        ay1 = min(iy + 1, ny - 1)
        for ax in range(max(ix - 1, 0), min(ix + 2, nx)):
            for dz in range(-1, 2):
                az = (iz + dz) % nz
                # cells ay0..ay1 of one (az, ax) column are consecutive: one particle range
                base = (az * nx + ax) * ny
                for s in range(start[base + ay0], start[base + ay1 + 1]):
                    j = order[s]
                    if j <= i:
                        continue
                    if listed(pos, j, xi, yi, zi, ri + radius[j], length):
                        if cnt < cap:
                            nbr[i, cnt] = j
                        cnt += 1
        need[i] = cnt
        nn[i] = min(cnt, cap)
    return need.max()


@njit(cache=True, parallel=True)
def transfer_history(old_nbr, old_nn, old_hist, new_nbr, new_nn, new_hist):
    """new_hist[i, k] = old history of the pair (i, new_nbr[i, k]) if it was listed, else 0.

    The old list may hold the pair in row i or, after a reordering of the particles, in
    row j as (j, i); its history is then -delta_t (the spring of j relative to i).
    """
    n = new_nn.shape[0]
    for i in prange(n):
        for k in range(new_nn[i]):
            j = new_nbr[i, k]
            new_hist[i, k, 0] = 0.0
            new_hist[i, k, 1] = 0.0
            new_hist[i, k, 2] = 0.0
            found = False
            for q in range(old_nn[i]):
                if old_nbr[i, q] == j:
                    new_hist[i, k, 0] = old_hist[i, q, 0]
                    new_hist[i, k, 1] = old_hist[i, q, 1]
                    new_hist[i, k, 2] = old_hist[i, q, 2]
                    found = True
                    break
            if not found:
                for q in range(old_nn[j]):
                    if old_nbr[j, q] == i:
                        new_hist[i, k, 0] = -old_hist[j, q, 0]
                        new_hist[i, k, 1] = -old_hist[j, q, 1]
                        new_hist[i, k, 2] = -old_hist[j, q, 2]
                        break


def brute_force_pairs(pos: np.ndarray, radius: np.ndarray, skin: float, length: float) -> set[tuple[int, int]]:
    """Reference O(N^2) pair set {(i, j), i < j} for tests (numpy, minimum image along z)."""
    d = pos[None, :, :] - pos[:, None, :]
    d[..., 2] -= length * np.round(d[..., 2] / length)
    r2 = (d**2).sum(-1)
    rc = radius[:, None] + radius[None, :] + skin
    i, j = np.nonzero(np.triu(r2 < rc**2, k=1))
    return set(zip(i.tolist(), j.tolist()))


def pairs_of(nbr: np.ndarray, nn: np.ndarray) -> set[tuple[int, int]]:
    """The pair set {(i, j)} held by a neighbour list."""
    return {(i, int(nbr[i, k])) for i in range(nn.shape[0]) for k in range(nn[i])}
