"""Figures of the DEM analysis: Fig. 4 style RMSD(t), Fig. 6 snapshot, Fig. 7 displacement map.

Matplotlib's object API with the Agg canvas (no pyplot, no global state, no
display needed). Every figure is written atomically by :func:`rotdisp.io.save_figure`.
Cross-section views are along the cylinder axis, looking from +z towards -z: x to the right,
y up (gravity's transverse component points down), rotation counter-clockwise (the engine's
Omega = +2 pi n about +z). The snapshot (Fig. 6) is a perspective view of the periodic cell
from above its downhill end, drawn by our own pinhole projection (:class:`Camera`) with the
painter's algorithm: one disc per sphere, far to near (mplot3d sizes markers in points, not
by distance, and is slow for 30000 spheres).
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path
from typing import NamedTuple

import numpy as np
import xarray as xr
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.collections import EllipseCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from rotdisp import io
from rotdisp.validation import check_int, check_range

#: resolution of the PNG files [dots per inch]
DPI = 150
#: attributes the snapshot needs to place the rougheners (the DEM contract)
ROUGHENER_ATTRS = ("radius", "rps", "n_rougheners", "roughener_diameter", "roughener_phase0")
#: attributes the Fig. 6 snapshot needs: the rougheners' and the cell length L
SNAPSHOT_ATTRS = ROUGHENER_ATTRS + ("length",)
#: default viewpoint of the snapshot [degree, degree, units of max(L, 2R)]: from above the
#: downhill end, far enough for a mild perspective (chosen by eye to resemble the paper's Fig. 6)
SNAPSHOT_AZIMUTH, SNAPSHOT_ELEVATION, SNAPSHOT_DISTANCE = 35.0, 28.0, 2.4
SNAPSHOT_CMAP = "viridis_r"  # near particles bright
ROUGHENER_GREY = (0.55, 0.55, 0.55)


def save_figure(fig: Figure, path: str | PathLike) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (:func:`rotdisp.io.save_figure`)."""
    return io.save_figure(fig, path, DPI)


def draw_cylinder(ax, radius: float) -> None:
    """The cylinder's cross-section of ``radius`` [m] on ``ax``: its wall, equal axes x, y [m] just beyond it."""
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
    theta = (
        float(attrs["roughener_phase0"])
        + 2.0 * math.pi * np.arange(n_r) / max(n_r, 1)
        + 2.0 * math.pi * float(attrs["rps"]) * time
    )
    radius = float(attrs["radius"])
    return radius * np.cos(theta), radius * np.sin(theta)


def check_snapshot(ds: xr.Dataset, frame: int) -> int:
    """Validate the snapshot frame index (negative counts from the end) and the drum attributes
    (:data:`SNAPSHOT_ATTRS`: the rougheners, and the cell length, a whole number of roughener spheres)."""
    n = ds.sizes["time"]
    f = check_int("snapshot_frame", frame, -n, n - 1)
    roughener_centres(ds.attrs, 0.0)
    return f % n


def roughener_centres(attrs: dict, time: float) -> np.ndarray:
    """Centres (x, y, z) [m], shape (n_r M, 3), of every roughener sphere at ``time`` [s].

    Line k at the angle of :func:`roughener_positions`; sphere m of a line at z_m = (m + 1/2) d_r,
    m = 0 .. M - 1 with M = L / d_r (:func:`rotdisp.dem.walls.roughener_centre`, the engine's
    convention). Ordered line by line.
    """
    missing = [a for a in SNAPSHOT_ATTRS if a not in attrs]
    if missing:
        raise ValueError(f"trajectory lacks the attribute(s) {missing} needed to draw the drum and its rougheners")
    rx, ry = roughener_positions(attrs, time)
    length = check_range("length", attrs["length"], 0.0, lo_open=True, unit="m")
    d_r = check_range("roughener_diameter", attrs["roughener_diameter"], 0.0, lo_open=True, unit="m")
    m = round(length / d_r)
    if m < 1 or abs(m * d_r - length) > 1e-6 * length:
        raise ValueError(f"length = {length!r} m is not a whole multiple of roughener_diameter = {d_r!r} m")
    z = (np.arange(m) + 0.5) * d_r
    return np.column_stack([np.repeat(rx, m), np.repeat(ry, m), np.tile(z, rx.size)])


class Camera(NamedTuple):
    """A pinhole camera: ``eye`` [m], orthonormal ``right``, ``up``, ``forward`` (viewing direction)."""

    eye: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Screen coordinates (u, v) [1] (tangent of the angle off the viewing axis, right and up)
        and distance from the eye [m] of ``points`` (n, 3); every point must lie in front of the eye."""
        rel = np.asarray(points, dtype=np.float64) - self.eye
        depth = rel @ self.forward
        if not np.all(depth > 0.0):
            raise ValueError("the snapshot's viewpoint is inside the drum's bounding box; increase distance")
        return rel @ self.right / depth, rel @ self.up / depth, np.linalg.norm(rel, axis=1)


def camera(
    radius: float,
    length: float,
    azimuth: float = SNAPSHOT_AZIMUTH,
    elevation: float = SNAPSHOT_ELEVATION,
    distance: float = SNAPSHOT_DISTANCE,
) -> Camera:
    """Camera aimed at the cell centre (0, 0, L/2) from ``azimuth`` [degree] (from +z towards +x,
    the downhill end seen), ``elevation`` [degree] (above the x-z plane) and ``distance``
    (in units of the cell's extent max(L, 2R))."""
    a, e = math.radians(azimuth), math.radians(elevation)
    back = np.array([math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e)])
    target = np.array([0.0, 0.0, 0.5 * length])
    forward = -back
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    return Camera(target + distance * max(length, 2.0 * radius) * back, right, np.cross(right, forward), forward)


def _discs(u, v, dist, diameter, focal) -> dict:
    """EllipseCollection arguments for spheres of ``diameter`` seen at ``dist``: screen diameter d / dist."""
    w = focal * diameter / dist
    return dict(widths=w, heights=w, angles=np.zeros(w.size), units="xy", offsets=np.c_[focal * u, focal * v])


def _outline(ax, cam: Camera, radius: float, length: float, focal: float) -> None:
    """The cylinder: both end circles and, seen from outside, the two silhouette generators.

    The end nearer the eye and the silhouettes are in front of everything inside the cylinder
    (drawn on top); the far end circle is drawn beneath the spheres, which may hide it.
    """
    th = np.linspace(0.0, 2.0 * math.pi, 241)
    near = length if cam.eye[2] > 0.5 * length else 0.0
    for z in (0.0, length):
        u, v, _ = cam.project(np.c_[radius * np.cos(th), radius * np.sin(th), np.full(th.size, z)])
        ax.plot(focal * u, focal * v, color="k", lw=0.6, alpha=0.7, zorder=4 if z == near else 1)
    rho = math.hypot(cam.eye[0], cam.eye[1])
    if rho > radius:  # generators where the view ray grazes the wall: cos(theta - theta_eye) = R / rho
        for sgn in (-1.0, 1.0):
            t = math.atan2(cam.eye[1], cam.eye[0]) + sgn * math.acos(radius / rho)
            p = [[radius * math.cos(t), radius * math.sin(t), z] for z in (0.0, length)]
            u, v, _ = cam.project(np.array(p))
            ax.plot(focal * u, focal * v, color="k", lw=0.6, alpha=0.7, zorder=4)


def snapshot_figure(
    ds: xr.Dataset,
    frame: int = -1,
    *,
    azimuth: float = SNAPSHOT_AZIMUTH,
    elevation: float = SNAPSHOT_ELEVATION,
    distance: float = SNAPSHOT_DISTANCE,
) -> Figure:
    """Fig. 6: perspective view of one frame of the periodic cell, the bed and the rougheners.

    Every particle (at z mod L) and every roughener sphere is drawn once as a disc of its
    projected diameter, far to near (painter's algorithm), particles coloured by their distance
    from the eye. Rougheners on the half of the wall that faces the eye are drawn as outlines
    only (the near wall cut away, so the bed is seen through it); the others are grey spheres
    sorted with the particles. Screen units: metres at the distance of the cell centre.
    """
    f = check_snapshot(ds, frame)
    radius = float(ds.attrs["radius"])
    length = float(ds.attrs["length"])
    t = float(ds["time"].values[f])
    pos = np.column_stack([np.asarray(ds[v].isel(time=f).values, dtype=np.float64) for v in ("x", "y", "z")])
    pos[:, 2] = np.mod(pos[:, 2], length)
    d = np.asarray(ds["diameter"].values, dtype=np.float64)
    rough = roughener_centres(ds.attrs, t)
    d_r = float(ds.attrs["roughener_diameter"])
    cam = camera(radius, length, azimuth, elevation, distance)
    focal = float(np.linalg.norm(cam.eye - [0.0, 0.0, 0.5 * length]))
    facing = rough[:, 0] * cam.eye[0] + rough[:, 1] * cam.eye[1] > radius**2  # outward normal towards the eye
    back = rough[~facing]
    u, v, dist = cam.project(np.vstack([pos, back]))
    diam = np.r_[d, np.full(len(back), d_r)]
    n = len(pos)
    norm = Normalize(float(dist[:n].min()), float(dist[:n].max()) if n > 1 else float(dist[0]) + 1e-3)
    cmap = colormaps[SNAPSHOT_CMAP]
    colours = np.empty((dist.size, 4))
    colours[:n] = cmap(norm(dist[:n]))
    colours[n:] = (*ROUGHENER_GREY, 1.0)
    order = np.argsort(-dist, kind="stable")  # far to near
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    ax = fig.add_subplot()
    ax.add_collection(
        EllipseCollection(
            **_discs(u[order], v[order], dist[order], diam[order], focal),
            offset_transform=ax.transData,
            facecolors=colours[order],
            edgecolors=(0.0, 0.0, 0.0, 0.35),
            linewidths=0.15,
            zorder=2,
        )
    )
    uf, vf, df = cam.project(rough[facing])
    ax.add_collection(
        EllipseCollection(
            **_discs(uf, vf, df, np.full(len(uf), d_r), focal),
            offset_transform=ax.transData,
            facecolors="none",
            edgecolors=(*ROUGHENER_GREY, 0.6),
            linewidths=0.3,
            zorder=3,
        )
    )
    _outline(ax, cam, radius, length, focal)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_axis_off()
    fig.colorbar(ScalarMappable(norm, cmap), ax=ax, shrink=0.7, label="particle distance from the eye (m)")
    t_rec = ds["time"].values
    m = len(rough) // max(int(ds.attrs["n_rougheners"]), 1)
    ax.set_title(
        f"Fig. 6: N = {n} particles, L = {length:g} m, R = {radius:g} m, t = {t:.2f} s\n"
        f"(frame {f} of {t_rec.size}, record {t_rec[0]:g} to {t_rec[-1]:g} s); {ds.attrs['n_rougheners']} "
        f"roughener lines x {m} spheres, grey (near wall: outlines)\nview from azimuth {azimuth:g} deg off "
        f"the downhill axis +z, elevation {elevation:g} deg",
        fontsize=8,
    )
    return fig


def plot_snapshot(ds: xr.Dataset, path: str | PathLike, frame: int = -1) -> Path:
    """Fig. 6: :func:`snapshot_figure` of frame ``frame`` written to ``path``."""
    return save_figure(snapshot_figure(ds, frame), path)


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
    draw_cylinder(ax, radius)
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
    ax.plot(
        xl,
        a + s * xl,
        "-",
        color="C3",
        lw=1,
        label=f"psi = {float(surface['psi']):.2f} deg, gamma = {float(surface['gamma']):.2f} deg",
    )
    draw_cylinder(ax, radius)
    ax.legend(loc="lower left", fontsize=7)
    return save_figure(fig, path)
