"""What the exploratory scripts of this folder read from a results/ directory (issue 18): one home for each.

A DEM point's name, the free surface its analysis fitted (on which rotdisp.dem.cycles finds the cycles), its
cycles table, the measured Monte Carlo's point attributes, and the DEM's RMSD curve with its errors in the
cube; the regression of the cycles' timing on their step; and how a Monte Carlo curve is set against the DEM
(the fraction inside +-2 s.e., the RMS relative deviation).
"""

import math
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.dem.cycles import cycles

#: the RMS deviation leaves out the first second, where the DEM's RMSD is near 0 [s]
RMS_FROM = 1.0


def point_name(fill: float, beta: float, length: float = 0.012) -> str:
    return f"fill~{fill:g}_beta~{beta:.1f}_length~{length:g}.nc"


def point_surface(path: Path, beta: float) -> xr.Dataset:
    """The free surface the DEM point file ``path``'s analysis fitted, as rotdisp.dem.cycles takes it."""
    with xr.open_dataset(path) as point:
        surface = point[["surface_intercept", "surface_slope", "gamma"]].load()
    surface.attrs["beta"] = beta
    return surface


def fitted_surface(results: Path, name: str, beta: float) -> xr.Dataset:
    """:func:`point_surface` of the DEM point ``name`` of a results/ directory."""
    return point_surface(results / "points" / "dem" / name, beta)


def cycle_table(results: Path, fill: float, beta: float = 7.5, length: float = 0.012) -> xr.Dataset:
    """Every cycle of the DEM point's record (rotdisp.dem.cycles.cycles)."""
    name = point_name(fill, beta, length)
    return cycles(results / "dem" / name, fitted_surface(results, name, beta))


def measured_point(results: Path, fill: float, length: float = 0.012) -> dict:
    """The attributes of the measured Monte Carlo's point file at (fill, beta 7.5, length): its run's parameters."""
    with xr.open_dataset(results / "points" / "mc_measured" / point_name(fill, 7.5, length)) as ds:
        return dict(ds.attrs)


def dem_curve(cube: xr.Dataset, fill: float, length: float = 0.012):
    """t [s], rmsd_dem and rmsd_dem_err [m^2] at beta 7.5 over the DEM's window."""
    d = cube.sel(fill=fill, beta=7.5, length=length)
    ok = d.rmsd_dem.notnull().values
    return d.t.values[ok], d.rmsd_dem.values[ok], d.rmsd_dem_err.values[ok]


def point_curve(path: Path):
    """t [s], rmsd and rmsd_se [m^2] of a DEM point file (e.g. validation/long_record's longer record), and its fill."""
    with xr.open_dataset(path) as point:
        return point.t.values, point.rmsd.values, point.rmsd_se.values, float(point.attrs["fill"])


def timing_regression(step_residual, tx_residual) -> tuple[float, float]:
    """kappa [s/m], the least-squares regression (through 0) of the cycles' t_x residual on their step residual,
    and the sd [s] of the rest of the t_x residual, drawn as independent noise (variants.py's kappa and noise)."""
    kappa = float(np.sum(step_residual * tx_residual) / np.sum(step_residual**2))
    return kappa, math.sqrt(max(np.var(tx_residual) - kappa**2 * np.var(step_residual), 0.0))


def agreement(t, y, dem, err) -> tuple[float, float]:
    """The fraction of the window where |y - dem| <= 2 err, and the RMS of (y - dem) / dem over t > RMS_FROM."""
    late = t > RMS_FROM
    rms = np.sqrt(np.mean(((y[late] - dem[late]) / dem[late]) ** 2))
    return float(np.mean(np.abs(y - dem) <= 2 * err)), float(rms)
