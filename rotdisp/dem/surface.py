r"""The bed's free surface, dynamic angle of repose and fill from a DEM trajectory (paper Section 3,
Eqs. 3-5, Fig. 6).

Trajectories are read with :mod:`rotdisp.dem.rmsd` (their format and frame are described there:
the free surface rises towards +x).

Symbols and units
-----------------
R, L     cylinder radius and periodic cell length [m]
beta     inclination of the axis to the horizontal [degree]
psi      angle of the free surface to the horizontal in the cross-section [degree]
gamma    dynamic angle of repose, the steepest slope of the surface [degree]
h        bed depth at the deepest point, wall to surface [m]
phi      half-angle of the bed segment seen from the axis [rad]
c        solid (packing) fraction [1]; V_i = pi d_i^3 / 6 particle volume [m^3]

Equations
---------
(3)  cos psi = cos gamma / cos beta  ->  gamma = arccos(cos psi cos beta)
(4)  fill = (phi - sin phi cos phi) / pi
(5)  phi = arccos(1 - h / R)

Measured quantities and their definitions (the paper does not spell them out):

* Free surface: the time-averaged solid fraction c(x, y) of the bed projected on
  the cross-section (square cells of side ``surface_bin``, default the median
  particle diameter; every particle's volume counted in the cell of its centre,
  c = sum V_i / (frames * bin^2 * L)). In each column of cells the surface is the
  topmost height where c falls through half the bulk solid fraction c_b (linear
  interpolation between cell centres), the common "half bulk density" surface.
  c_b is the median of c over cells well inside the bed (two cells below the
  surface and one diameter plus two cells from the wall). A straight line
  y = a + s x is fitted by least squares to the surface points of the central
  ``surface_fraction`` of the chord, which keeps the curved ends at the wall
  (the bed climbing the wall, the rougheners' reach) out of the fit.
  psi = atan |s|, then gamma from Eq. 3.
* Fill, two estimates: ``fill_surface`` from the fitted chord, h = R + a / sqrt(1 + s^2)
  (the signed distance of the chord from the axis), Eqs. 4-5; and ``fill_packing``
  = sum V_i / (c_b pi R^2 L), the particle volume spread at the bulk solid fraction.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from rotdisp import geometry
from rotdisp.dem.rmsd import (
    DEFAULT_MAX_BYTES,
    data_array,
    open_trajectory,
    read_frames,
    scalar,
    slab_frames,
    trajectory_attr,
)
from rotdisp.validation import check_int, check_range

#: a surface cell column is used only if its crossing lies this many cells inside the wall
WALL_MARGIN_CELLS = 2


# ---------------------------------------------------------------------------- bed surface, Eq. 3, fill


def _particle_volumes(ds: xr.Dataset) -> np.ndarray:
    d = np.asarray(ds["diameter"].values, dtype=np.float64)
    return math.pi / 6.0 * d**3


def _frame_selection(n_frames: int, frames: int) -> np.ndarray:
    """At most ``frames`` frame indices spread evenly over the record (first and last included)."""
    f = check_int("surface_frames", frames, 1)
    return np.unique(np.round(np.linspace(0, n_frames - 1, min(f, n_frames))).astype(np.int64))


def cell_grid(radius: float, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Edges and centres of square cells of side ``cell`` covering [-R, R], symmetric about the axis."""
    m = int(math.ceil(radius / cell - 1e-9))
    edges = cell * np.arange(-m, m + 1, dtype=np.float64)
    return edges, 0.5 * (edges[:-1] + edges[1:])


def bin_index(v: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Cell index of each value (-1 outside the grid)."""
    cell = edges[1] - edges[0]
    i = np.floor((v - edges[0]) / cell).astype(np.int64)
    i[(i < 0) | (i >= edges.size - 1)] = -1
    return i


def solid_fraction_map(
    traj,
    *,
    frames: int = 200,
    cell: float | None = None,
    radius: float | None = None,
    length: float | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> xr.DataArray:
    """Time-averaged solid fraction c(x, y) [1] of the bed projected on the cross-section.

    Each particle's volume counts in the cell holding its centre:
    c = sum V_i / (frames * cell^2 * L), averaged over at most ``frames`` frames spread evenly.
    """
    ds = open_trajectory(traj)
    radius = check_range("radius", trajectory_attr(ds, "radius", radius, "m"), 0.0, lo_open=True, unit="m")
    length = check_range("length", trajectory_attr(ds, "length", length, "m"), 0.0, lo_open=True, unit="m")
    vol = _particle_volumes(ds)
    if cell is None:
        cell = float(np.median(np.asarray(ds["diameter"].values, dtype=np.float64)))
    cell = check_range("surface_bin", cell, 0.0, radius, lo_open=True, unit="m")
    idx = _frame_selection(ds.sizes["time"], frames)
    edges, centres = cell_grid(radius, cell)
    nb = centres.size
    acc = np.zeros(nb * nb)
    slab = slab_frames(ds.sizes["particle"], max_bytes, arrays=5)  # x, y reads, two indices, key
    slab = max(1, min(slab, int(max_bytes) // (8 * nb * nb)))  # and the per-frame histograms
    for j0 in range(0, idx.size, slab):
        sel = idx[j0 : j0 + slab]
        ix = bin_index(read_frames(ds, "x", sel), edges)
        iy = bin_index(read_frames(ds, "y", sel), edges)
        ok = (ix >= 0) & (iy >= 0)
        # one histogram per frame, added to acc frame by frame: the same sums in the same order for any
        # slab size, so the result does not depend on max_bytes
        frame = np.broadcast_to(np.arange(sel.size)[:, None], ix.shape)[ok]
        w = np.broadcast_to(vol, ix.shape)[ok]
        per_frame = np.bincount(frame * (nb * nb) + (iy * nb + ix)[ok], weights=w, minlength=sel.size * nb * nb)
        for h in per_frame.reshape(sel.size, nb * nb):
            acc += h
    c = acc.reshape(nb, nb) / (idx.size * cell * cell * length)
    coords = {
        "y_cell": ("y_cell", centres, {"units": "m", "long_name": "transverse position y of the cell centre"}),
        "x_cell": ("x_cell", centres, {"units": "m", "long_name": "horizontal position x of the cell centre"}),
    }
    return data_array(
        c,
        ("y_cell", "x_cell"),
        coords,
        units="1",
        long_name="time-averaged solid fraction in the cross-section",
        frames_averaged=int(idx.size),
        cell=cell,
        radius=radius,
        length=length,
    )


def _surface_points(
    c: np.ndarray, centres: np.ndarray, threshold: float, radius: float, margin: float
) -> tuple[np.ndarray, np.ndarray]:
    """Topmost height in each column where c falls through ``threshold`` (NaN where none inside the wall)."""
    cell = centres[1] - centres[0]
    ys = np.full(centres.size, np.nan)
    for j in range(centres.size):  # one column per cell: tens of iterations, not a hot loop
        col = c[:, j]
        above = np.nonzero(col >= threshold)[0]
        if above.size == 0:
            continue
        i = above[-1]  # topmost dense cell; the one above it is below the threshold
        if i + 1 >= col.size:
            continue
        y = centres[i] + (col[i] - threshold) / (col[i] - col[i + 1]) * cell
        if math.hypot(centres[j], y) < radius - margin:
            ys[j] = y
    return centres, ys


def _fit_surface(x: np.ndarray, y: np.ndarray, fraction: float) -> tuple[float, float, np.ndarray]:
    """Least-squares line y = a + s x through the central ``fraction`` of the valid surface points."""
    ok = np.isfinite(y)
    if ok.sum() < 3:
        raise ValueError(
            "no free surface found: fewer than 3 cell columns have a bed surface inside the wall "
            "(is the bed empty, or surface_bin too coarse?)"
        )
    xa, xb = x[ok].min(), x[ok].max()
    mid, half = 0.5 * (xa + xb), 0.5 * fraction * (xb - xa)
    use = ok & (np.abs(x - mid) <= half + 1e-12)
    if use.sum() < 3:
        raise ValueError(f"surface_fraction = {fraction!r} leaves fewer than 3 surface points to fit")
    s, a = np.polyfit(x[use], y[use], 1)
    return float(a), float(s), use


def bed_surface(
    traj,
    *,
    fraction: float = 0.6,
    beta: float | None = None,
    **map_options: Any,
) -> xr.Dataset:
    """Free-surface angle psi, angle of repose gamma (Eq. 3), packing fraction and fill of the bed.

    See the module docstring for the definitions. ``beta`` [degree] defaults to the trajectory's
    attribute; ``map_options`` (``frames``, ``cell``, ``radius``, ``length``, ``max_bytes``) are those
    of :func:`solid_fraction_map`, whose map the surface is found in.
    """
    ds = open_trajectory(traj)
    fraction = check_range("surface_fraction", fraction, 0.0, 1.0, lo_open=True)
    beta = check_range("beta", trajectory_attr(ds, "beta", beta, "degree"), 0.0, 90.0, hi_open=True, unit="degree")
    cmap = solid_fraction_map(ds, **map_options)
    radius, length, cell = cmap.attrs["radius"], cmap.attrs["length"], cmap.attrs["cell"]
    c = cmap.values
    centres = cmap["x_cell"].values
    d_med = float(np.median(np.asarray(ds["diameter"].values, dtype=np.float64)))
    margin = WALL_MARGIN_CELLS * cell
    xc, yc = np.meshgrid(centres, centres)  # yc[i, j] = centres[i]
    inside = np.hypot(xc, yc) < radius - d_med - margin
    # pass 1: threshold from a high quantile of the interior; pass 2: half the measured bulk fraction
    dense = c[inside & (c > 0)]
    if dense.size == 0:
        raise ValueError("no particles inside the cylinder: the bed is empty")
    c_bulk = float(np.quantile(dense, 0.9))
    for _ in range(2):
        x, y = _surface_points(c, centres, 0.5 * c_bulk, radius, margin)
        a, s, used = _fit_surface(x, y, fraction)
        depth_below = (a + s * xc - yc) / math.sqrt(1.0 + s * s)  # > 0 below the fitted surface
        interior = inside & (depth_below > 2.0 * cell)
        if interior.sum() >= 3:
            c_bulk = float(np.median(c[interior]))
    x, y = _surface_points(c, centres, 0.5 * c_bulk, radius, margin)
    a, s, used = _fit_surface(x, y, fraction)
    psi = math.degrees(math.atan(abs(s)))
    gamma = float(geometry.gamma_from_psi(beta, psi))
    resid = y[used] - (a + s * x[used])
    fill_packing = float(_particle_volumes(ds).sum() / (c_bulk * math.pi * radius**2 * length))
    xcoord = {"x_cell": cmap["x_cell"]}
    out = xr.Dataset(
        {
            "psi": scalar(psi, "degree", "angle of the free surface to the horizontal in the cross-section, psi"),
            "gamma": scalar(
                gamma, "degree", "dynamic angle of repose from Eq. 3, gamma", comment="gamma = arccos(cos psi cos beta)"
            ),
            "surface_slope": scalar(
                s,
                "1",
                "slope dy/dx of the fitted free surface",
                comment="positive: the surface rises towards +x (rotation +z)",
            ),
            "surface_intercept": scalar(a, "m", "height y of the fitted free surface at x = 0"),
            "surface_rms_residual": scalar(
                float(np.sqrt(np.mean(resid**2))), "m", "rms distance of the surface points from the fitted line"
            ),
            "surface_y": data_array(
                y,
                "x_cell",
                xcoord,
                units="m",
                long_name="height of the free surface (half bulk solid fraction) per column",
            ),
            "surface_used": data_array(
                used.astype(np.int8),
                "x_cell",
                xcoord,
                units="1",
                long_name="1 where the column entered the line fit (central part of the chord)",
            ),
            "packing_fraction": scalar(c_bulk, "1", "bulk solid fraction of the bed interior"),
            "fill_surface": scalar(
                float(geometry.fill_from_chord(a, s, radius)), "1", "fill from the fitted free surface (Eqs. 4-5)"
            ),
            "fill_packing": scalar(fill_packing, "1", "fill from the particle volume at the bulk solid fraction"),
            "solid_fraction": cmap,
        }
    )
    out.attrs.update(beta=beta, radius=radius, length=length)
    return out
