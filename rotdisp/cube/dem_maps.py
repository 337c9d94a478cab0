r"""DEM figures drawn from the DEM's own files rather than from the cube (paper Section 3, Figs. 6, 7).

Part of the workflow's figures (:data:`rotdisp.cube.registry.FIGURES`, drawn and saved by
:func:`rotdisp.cube.registry.draw`); each function returns a ``matplotlib.figure.Figure``
drawn with the Agg canvas (no pyplot).

- :func:`displacement_map`    Fig. 7 from DEM point files (:func:`rotdisp.dem.analysis.point_dataset`):
  mean axial displacement per bin [mm], one panel per (fill, L) at one beta.
- :func:`snapshot`            Fig. 6, a perspective view of a trajectory frame
  (:func:`rotdisp.dem.plots.snapshot_figure`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.cube.figures import new_figure
from rotdisp.dem import plots
from rotdisp.dem.rmsd import open_trajectory

#: velocities and displacements are drawn in mm (the cube and the point files hold m)
MM_PER_M = 1e3

#: what :func:`displacement_map` needs of a DEM point file (:func:`rotdisp.dem.analysis.point_dataset`)
POINT_ATTRS = ("fill", "beta", "length", "radius")


def _open_points(points) -> list[tuple[str, xr.Dataset]]:
    """(name, loaded Dataset) of each point file or Dataset, checked for the displacement map."""
    items = [points] if isinstance(points, (str, os.PathLike, xr.Dataset)) else list(points)
    if not items:
        raise ValueError("figure displacement_map: no DEM point files given")
    out = []
    for item in items:
        if isinstance(item, xr.Dataset):
            name, ds = str(item.encoding.get("source", "dataset")), item
        else:
            name = str(item)
            if not Path(name).is_file():
                raise ValueError(f"figure displacement_map: DEM point file {name!r} does not exist")
            with xr.open_dataset(name) as f:
                ds = f.load()
        gone = ([] if "displacement_map" in ds.variables else ["variable 'displacement_map'"]) + [
            f"attribute {a!r}" for a in POINT_ATTRS if a not in ds.attrs
        ]
        if gone:
            raise ValueError(
                f"figure displacement_map: {name} lacks {', '.join(gone)}; "
                "not a DEM point file of rotdisp.dem.analysis.point_dataset"
            )
        out.append((name, ds))
    return out


def _edges(centres: np.ndarray) -> np.ndarray:
    """Bin edges of evenly spaced bin ``centres``."""
    half = 0.5 * (centres[1] - centres[0]) if centres.size > 1 else 0.5
    return np.append(centres - half, centres[-1] + half)


def displacement_map(points, *, beta: float | None = None):
    """Fig. 7: the mean axial displacement map [mm] of each DEM point file at ``beta`` [degree]
    (default: the largest beta among them), one panel per (fill, L), with the cylinder outline."""
    loaded = _open_points(points)
    betas = sorted({float(ds.attrs["beta"]) for _, ds in loaded})
    beta = betas[-1] if beta is None else beta
    chosen = [ds for _, ds in loaded if math.isclose(float(ds.attrs["beta"]), beta, rel_tol=1e-9, abs_tol=1e-12)]
    if not chosen:
        raise ValueError(f"figure displacement_map: no DEM point file at beta = {beta!r}; they have beta = {betas}")
    chosen.sort(key=lambda ds: (float(ds.attrs["fill"]), float(ds.attrs["length"])))
    fig, axes = new_figure(1, len(chosen))
    for ax, ds in zip(axes[0], chosen):
        dmap = ds["displacement_map"]
        mesh = ax.pcolormesh(
            _edges(dmap["x_bin"].values),
            _edges(dmap["y_bin"].values),
            np.ma.masked_invalid(dmap.values * MM_PER_M),
            cmap="viridis",
            shading="flat",
        )
        fig.colorbar(mesh, ax=ax, label="mean axial displacement (mm)")
        plots.draw_cylinder(ax, float(ds.attrs["radius"]))
        measured = f" (bed {float(ds['fill']):.3f})" if "fill" in ds.variables else ""
        n = ds.attrs.get("n_particles", "?")
        ax.set_title(
            f"fill = {float(ds.attrs['fill']):g}{measured}, N = {n}, L = {float(ds.attrs['length']):g} m",
            fontsize="small",
        )
    a = chosen[0]["displacement_map"].attrs
    windows = sorted({int(ds["displacement_map"].attrs.get("windows", -1)) for ds in chosen})
    record = ", ".join(sorted({_point_record(ds) for ds in chosen}))
    fig.suptitle(
        f"Mean axial displacement after {float(a.get('observation', math.nan)):g} s by position at the "
        f"window start (Fig. 7), beta = {beta:g} deg\n{float(a.get('bin', math.nan)) * MM_PER_M:g} mm bins, "
        f"{'/'.join(map(str, windows))} windows; {record}",
        fontsize="medium",
    )
    return fig


def _point_record(ds: xr.Dataset) -> str:
    """A point file's record: its duration, else its segments (the attributes it carries)."""
    if "duration" in ds.attrs:
        return f"record {float(ds.attrs['duration']):g} s"
    if "segment" in ds.attrs and "segments" in ds.attrs:
        return f"record {int(ds.attrs['segments'])} x {float(ds.attrs['segment']):g} s"
    return "record length not stated in the file"


def snapshot(trajectory, *, frame: int = -1):
    """Fig. 6: perspective view of frame ``frame`` of a DEM trajectory (a path or Dataset), drawn
    by :func:`rotdisp.dem.plots.snapshot_figure` (the figure of ``plot_snapshot``)."""
    if isinstance(trajectory, xr.Dataset):
        return plots.snapshot_figure(open_trajectory(trajectory), frame)
    with open_trajectory(trajectory) as ds:
        return plots.snapshot_figure(ds, frame)
