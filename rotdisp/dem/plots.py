"""Figures of the DEM analysis: Fig. 4 style RMSD(t), Fig. 6 snapshot, Fig. 7 displacement map.

Matplotlib's object API with the Agg canvas (no pyplot, no global state, no
display needed). Every figure is written atomically by :func:`rotdisp.io.save_figure`.
Views are along the cylinder axis, looking from +z towards -z: x to the right, y up
(gravity's transverse component points down), rotation counter-clockwise (the engine's
Omega = +2 pi n about +z).
"""
from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from rotdisp import io
from rotdisp.validation import check_int

#: resolution of the PNG files [dots per inch]
DPI = 150
#: attributes the snapshot needs to place the rougheners (the DEM contract)
ROUGHENER_ATTRS = ("radius", "rps", "n_rougheners", "roughener_diameter", "roughener_phase0")


def save_figure(fig: Figure, path: str | PathLike) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (:func:`rotdisp.io.save_figure`)."""
    return io.save_figure(fig, path, DPI)


def _cylinder(ax, radius: float) -> None:
    ax.add_patch(Circle((0.0, 0.0), radius, fill=False, color="k", lw=1.0))
    pad = 1.08 * radius
    ax.set_xlim(-pad, pad)
    ax.set_ylim(-pad, pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def roughener_positions(attrs: dict, time: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres (x, y) [m] of the roughener lines at ``time`` [s] (contract: phase0 + 2 pi k / n_r + 2 pi n t)."""
    missing = [a for a in ROUGHENER_ATTRS if a not in attrs]
    if missing:
        raise ValueError(f"trajectory lacks the attribute(s) {missing} needed to draw the rougheners")
    n_r = check_int("n_rougheners", attrs["n_rougheners"], 0)
    theta = (float(attrs["roughener_phase0"]) + 2.0 * math.pi * np.arange(n_r) / max(n_r, 1)
             + 2.0 * math.pi * float(attrs["rps"]) * time)
    radius = float(attrs["radius"])
    return radius * np.cos(theta), radius * np.sin(theta)


def check_snapshot(ds: xr.Dataset, frame: int) -> int:
    """Validate the snapshot frame index (negative counts from the end) and the roughener attributes."""
    n = ds.sizes["time"]
    f = check_int("snapshot_frame", frame, -n, n - 1)
    roughener_positions(ds.attrs, 0.0)
    return f % n


def plot_snapshot(ds: xr.Dataset, path: str | PathLike, frame: int = -1) -> Path:
    """Fig. 6: cross-section view of one frame, circles of the particles' diameters, rougheners in grey.

    The particles of the whole periodic cell are projected on the (x, y) plane and
    drawn from far (small z mod L) to near, coloured by z mod L as a depth cue.
    """
    f = check_snapshot(ds, frame)
    radius = float(ds.attrs["radius"])
    t = float(ds["time"].values[f])
    x = np.asarray(ds["x"].isel(time=f).values, dtype=np.float64)
    y = np.asarray(ds["y"].isel(time=f).values, dtype=np.float64)
    z = np.asarray(ds["z"].isel(time=f).values, dtype=np.float64)
    d = np.asarray(ds["diameter"].values, dtype=np.float64)
    length = float(ds.attrs.get("length", np.ptp(z) or 1.0))
    zw = np.mod(z, length)
    order = np.argsort(zw)
    fig = Figure(figsize=(6.0, 5.2))
    ax = fig.add_subplot()
    col = EllipseCollection(d[order], d[order], np.zeros(order.size), units="xy", offsets=np.c_[x[order], y[order]],
                            offset_transform=ax.transData, cmap="viridis", edgecolors="k", linewidths=0.1)
    col.set_array(zw[order])
    col.set_clim(0.0, length)
    ax.add_collection(col)
    rx, ry = roughener_positions(ds.attrs, t)
    dr = float(ds.attrs["roughener_diameter"])
    ax.add_collection(EllipseCollection(np.full(rx.size, dr), np.full(rx.size, dr), np.zeros(rx.size), units="xy",
                                        offsets=np.c_[rx, ry], offset_transform=ax.transData,
                                        facecolors="0.6", edgecolors="k", linewidths=0.3))
    _cylinder(ax, radius)
    fig.colorbar(col, ax=ax, label="axial position z mod L (m)")
    ax.set_title(f"t = {t:.2f} s: {x.size} particles, {rx.size} roughener lines (grey)", fontsize=9)
    return save_figure(fig, path)


def plot_displacement_map(dmap: xr.DataArray, path: str | PathLike, radius: float | None = None) -> Path:
    """Fig. 7: mean axial displacement [m] on the cross-section, colour bar in m, cylinder outline."""
    radius = float(dmap.attrs["radius"] if radius is None else radius)
    xc, yc = dmap["x_bin"].values, dmap["y_bin"].values
    b = float(xc[1] - xc[0])
    xe = np.r_[xc - 0.5 * b, xc[-1] + 0.5 * b]
    ye = np.r_[yc - 0.5 * b, yc[-1] + 0.5 * b]
    fig = Figure(figsize=(6.0, 5.2))
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(dmap.values), cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label="mean axial displacement (m)")
    _cylinder(ax, radius)
    obs = dmap.attrs.get("observation", float("nan"))
    ax.set_title(f"after {obs:g} s, {b * 1e3:g} mm bins, {dmap.attrs.get('windows', '?')} windows")
    return save_figure(fig, path)


def plot_rmsd(res: xr.Dataset, path: str | PathLike) -> Path:
    """RMSD(t) [m^2] with a band of +-1 standard error of the segment mean (Fig. 4 style)."""
    t = res["t"].values
    top = float(np.nanmax(np.abs(res["rmsd"].values)))
    p = int(math.floor(math.log10(top))) if top > 0 else 0  # axis in units of 10^p m^2
    r = res["rmsd"].values / 10.0**p
    sem = np.nan_to_num(res["rmsd_se"].values) / 10.0**p
    fig = Figure(figsize=(6.0, 4.0))
    ax = fig.add_subplot()
    ax.fill_between(t, r - sem, r + sem, color="C0", alpha=0.3, lw=0, label="+-1 standard error")
    ax.plot(t, r, color="C0", label=f"mean of {res.sizes['segment']} segments")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"RMSD ($10^{{{p}}}$ m$^2$)" if p else "RMSD (m$^2$)")
    ax.set_xlim(t[0], t[-1])
    if "tn" in res.coords and t[-1] > 0:
        rps = float(res["tn"].values[-1] / t[-1])
        top = ax.secondary_xaxis("top", functions=(lambda s: s * rps, lambda s: s / rps))
        top.set_xlabel("tn (revolutions)")
    ax.legend(loc="upper left")
    fig.tight_layout()
    return save_figure(fig, path)


def plot_surface(surface: xr.Dataset, path: str | PathLike) -> Path:
    """Solid-fraction map of the cross-section with the detected surface points and the fitted line."""
    c = surface["solid_fraction"]
    radius = float(c.attrs["radius"])
    xc = c["x_cell"].values
    b = float(xc[1] - xc[0])
    e = np.r_[xc - 0.5 * b, xc[-1] + 0.5 * b]
    fig = Figure(figsize=(6.0, 5.2))
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(e, e, c.values, cmap="Greys", shading="flat")
    fig.colorbar(mesh, ax=ax, label="solid fraction (1)")
    used = surface["surface_used"].values.astype(bool)
    ys = surface["surface_y"].values
    ax.plot(xc[~used], ys[~used], "o", mfc="none", color="C1", ms=3, label="surface points (not fitted)")
    ax.plot(xc[used], ys[used], "o", color="C0", ms=3, label="surface points (fitted)")
    a, s = float(surface["surface_intercept"]), float(surface["surface_slope"])
    xl = np.linspace(-radius, radius, 2)
    ax.plot(xl, a + s * xl, "-", color="C3", lw=1,
            label=f"psi = {float(surface['psi']):.2f} deg, gamma = {float(surface['gamma']):.2f} deg")
    _cylinder(ax, radius)
    ax.legend(loc="lower left", fontsize=7)
    return save_figure(fig, path)
