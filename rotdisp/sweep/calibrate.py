r"""The paper's method between its two models: sigma calibrated on the horizontal drum, and the
Monte Carlo matched to each DEM run (paper Sections 2-3).

Calibration of the collisional constant sigma
---------------------------------------------
In a horizontal drum (beta = 0) Eq. 6 gives tan alpha = 0, so an avalanche moves a particle by
Delta z = (w1 + w2) sigma xi only, and the Monte Carlo RMSD is exactly proportional to sigma^2:

    RMSD_MC(t; sigma) = sigma^2 u(t),     u(t) = RMSD_MC(t; sigma = 1)

(same seed: the same xi, scaled). The paper chose sigma "to match the corresponding DEM results
for the case of a horizontal cylinder". Here that is the one-parameter linear least-squares fit
of s = sigma^2 to the horizontal drum's DEM RMSD g(t) over the window 0 < t <= T (T the DEM's
RMSD window, or ``t_max``):

    s = sum_t u(t) g(t) / sum_t u(t)^2,   sigma = sqrt(s)

with u computed at the fill the DEM bed actually has (measured, Eqs. 4-5) under perfect mixing.
Its uncertainty comes from the segment spread: the same fit to each of the K non-overlapping
segments' curves g_k gives s_k; se(s) = std(s_k, ddof=1) / sqrt(K) and se(sigma) = se(s) / (2 sigma).

The matched Monte Carlo (the closed loop)
-----------------------------------------
For every DEM point (fill, beta, L) the Monte Carlo runs at the DEM's own measured angle of repose
gamma (from its cross-section angle by Eq. 3), the fill its bed has (measured) and the sigma
calibrated for its (fill, L), for both mixing hypotheses. Its file carries the DEM point's axes
(``fill`` is the DEM's requested fill, the axis it is filed under) and the inputs it ran with as
``mc_fill``, ``mc_gamma``, ``mc_sigma``.
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp import paper
from rotdisp.geometry import FILL_MAX
from rotdisp.io import provenance, write_netcdf
from rotdisp.montecarlo import MonteCarloParams
from rotdisp.montecarlo.model import run
from rotdisp.points.contract import CONTRACTS, open_run
from rotdisp.points.grid import point_seed
from rotdisp.validation import check_range

#: calibration uses perfect mixing (as the paper's Fig. 4)
CALIBRATION_MIXING = "perfect"


def check_t_max(t_max: float | None, first_lag: float, name: str = "t_max") -> float | None:
    """``t_max`` [s] of the fit window if it leaves at least one lag in (0, t_max] (lags every
    ``first_lag`` seconds), or None (the whole window); else ``ValueError`` naming ``name``."""
    if t_max is None:
        return None
    return check_range(name, t_max, first_lag, unit="s")


def fit_sigma2(g: np.ndarray, u: np.ndarray) -> float:
    """Least-squares s in g = s u (the arrays over the fit window; NaN entries are skipped)."""
    g, u = np.asarray(g, dtype=np.float64), np.asarray(u, dtype=np.float64)
    ok = np.isfinite(g) & np.isfinite(u)
    den = float(np.dot(u[ok], u[ok]))
    if not den > 0.0:
        raise ValueError("the unit-sigma Monte Carlo RMSD is zero over the fit window: nothing to fit")
    return float(np.dot(u[ok], g[ok]) / den)


def fit_sigma(dem: xr.Dataset, unit: xr.Dataset, t_max: float | None = None) -> dict[str, float]:
    """sigma and its standard error from a horizontal-drum DEM point file ``dem`` (``rmsd``,
    ``rmsd_segment``) and the unit-sigma Monte Carlo ``unit`` on the same ``t`` (module docstring).

    The window is 0 < t <= min(the DEM's last lag, ``t_max``). Returns sigma, sigma_err, sigma2,
    sigma2_err, t_max [s] and the number of segments.
    """
    t_dem = dem["t"].values
    if t_dem.size < 2:
        raise ValueError(f"the DEM point has {t_dem.size} lag(s): no lag in the fit window")
    t_max = check_t_max(t_max, float(t_dem[1]))
    t_end = float(t_dem[-1]) if t_max is None else min(t_max, float(t_dem[-1]))
    n = int(np.searchsorted(t_dem, t_end * (1 + 1e-12), side="right"))
    u = unit["rmsd"].values[:n]
    if unit.sizes["t"] < n or not np.allclose(unit["t"].values[:n], t_dem[:n], rtol=0, atol=1e-9 * t_end):
        raise ValueError("the unit-sigma Monte Carlo does not cover the DEM's lags (another time grid?)")
    s = fit_sigma2(dem["rmsd"].values[1:n], u[1:n])
    if not s > 0.0:
        raise ValueError(f"the horizontal drum's RMSD fits sigma^2 = {s:g} <= 0: no collisional dispersion to match")
    seg = np.array([fit_sigma2(curve[1:n], u[1:n]) for curve in dem["rmsd_segment"].values])
    k = seg.size
    s_err = float(seg.std(ddof=1) / math.sqrt(k)) if k > 1 else math.nan
    sigma = math.sqrt(s)
    return {
        "sigma": sigma,
        "sigma_err": s_err / (2.0 * sigma),
        "sigma2": s,
        "sigma2_err": s_err,
        "t_max": float(t_dem[n - 1]),
        "segments": k,
    }


def unit_params(
    dem: xr.Dataset, *, particles: int, base_seed: int, t_end: float, dt_out: float, radius: float, rps: float
) -> MonteCarloParams:
    """The unit-sigma Monte Carlo run of a horizontal-drum DEM point: perfect mixing, sigma = 1,
    beta = 0, at the DEM's measured fill and angle of repose."""
    fill_mc, _ = _mc_fill(dem)
    point = {"fill": float(dem.attrs["fill"]), "length": float(dem.attrs["length"])}
    return MonteCarloParams(
        fill=fill_mc,
        beta=paper.BETA_HORIZONTAL,
        gamma=float(dem["gamma"]),
        mixing=CALIBRATION_MIXING,
        sigma=1.0,
        particles=particles,
        seed=point_seed(base_seed, point),
        t_end=t_end,
        dt_out=dt_out,
        radius=radius,
        rps=rps,
    )


def _mc_fill(dem: xr.Dataset) -> tuple[float, bool]:
    """The DEM bed's measured fill for the Monte Carlo, capped at 0.5 (the model's limit); and
    whether it was capped."""
    f = float(dem["fill"])
    return (min(f, FILL_MAX), f > FILL_MAX)


def _check_beta0(dem: xr.Dataset, source: str) -> None:
    if float(dem.attrs["beta"]) != paper.BETA_HORIZONTAL:
        raise ValueError(
            f"{source}: beta = {dem.attrs['beta']!r}; sigma is calibrated on the horizontal drum (beta = 0)"
        )


def calibration(
    dem: xr.Dataset,
    *,
    particles: int,
    base_seed: int,
    radius: float,
    rps: float,
    t_max: float | None = None,
    source: str = "dataset",
) -> xr.Dataset:
    """The calibration point file of a horizontal-drum DEM point file ``dem`` (module docstring):
    scalars ``sigma``, ``sigma_err`` [1] and the unit-sigma Monte Carlo ``rmsd_unit(t)`` [m^2]
    on the DEM's lags, with the axes fill (requested) and length as attributes."""
    _check_beta0(dem, source)
    t = dem["t"].values
    dt_out = float(dem.attrs["dt_out"])
    p = unit_params(
        dem, particles=particles, base_seed=base_seed, t_end=float(t[-1]), dt_out=dt_out, radius=radius, rps=rps
    )
    unit = run(p)
    fit = fit_sigma(dem, unit, t_max)
    capped = _mc_fill(dem)[1]
    out = xr.Dataset(
        {
            "rmsd_unit": (
                "t",
                unit["rmsd"].values,
                {
                    "units": "m2",
                    "long_name": "Monte Carlo RMSD at sigma = 1 on the horizontal drum "
                    "(perfect mixing, the DEM's measured fill)",
                },
            ),
            "sigma": (
                (),
                fit["sigma"],
                {
                    "units": "1",
                    "long_name": "collisional constant sigma calibrated on the horizontal drum (paper: 0.055)",
                    "comment": f"least squares of sigma^2 over 0 < t <= {fit['t_max']:g} s",
                },
            ),
            "sigma_err": (
                (),
                fit["sigma_err"],
                {
                    "units": "1",
                    "long_name": f"standard error of sigma from the spread of the fits to {fit['segments']} segments",
                },
            ),
        },
        coords={
            "t": ("t", unit["t"].values, dict(unit["t"].attrs)),
            "tn": ("t", unit["tn"].values, dict(unit["tn"].attrs)),
        },
        attrs=provenance(
            None,
            model="calibration",
            fill=float(dem.attrs["fill"]),
            length=float(dem.attrs["length"]),
            dt_out=dt_out,
            parameters=unit.attrs["parameters"],
            mc_fill=p.fill,
            mc_fill_capped=int(capped),
            mc_seed=p.seed,
            particles=particles,
            fit_t_max=fit["t_max"],
            segments=fit["segments"],
            sigma2=fit["sigma2"],
            sigma2_err=fit["sigma2_err"],
            source=source,
        ),
    )
    return out


def matched(
    dem: xr.Dataset,
    cal: xr.Dataset,
    mixing: str,
    *,
    particles: int,
    base_seed: int,
    t_end: float,
    radius: float,
    rps: float,
) -> xr.Dataset:
    """The Monte Carlo matched to the DEM point file ``dem`` with the calibration ``cal`` of its
    (fill, L): measured gamma and fill, calibrated sigma, ``mixing``; filed under the DEM's axes."""
    for key in ("fill", "length"):
        if not math.isclose(float(dem.attrs[key]), float(cal.attrs[key]), rel_tol=1e-12):
            raise ValueError(f"calibration for {key} = {cal.attrs[key]!r}, DEM point at {key} = {dem.attrs[key]!r}")
    axes = {
        "fill": float(dem.attrs["fill"]),
        "beta": float(dem.attrs["beta"]),
        "length": float(dem.attrs["length"]),
        "mixing": mixing,
    }
    fill_mc, capped = _mc_fill(dem)
    p = MonteCarloParams(
        fill=fill_mc,
        beta=axes["beta"],
        gamma=float(dem["gamma"]),
        mixing=mixing,
        sigma=float(cal["sigma"]),
        particles=particles,
        seed=point_seed(base_seed, axes),
        t_end=t_end,
        dt_out=float(dem.attrs["dt_out"]),
        radius=radius,
        rps=rps,
    )
    out = run(p)
    out.attrs.update(
        axes,
        model="montecarlo_matched",
        mc_fill=p.fill,
        mc_fill_capped=int(capped),
        mc_gamma=p.gamma,
        mc_sigma=p.sigma,
        mc_beta=p.beta,
        comment="Monte Carlo at the DEM point's measured gamma and fill and the calibrated sigma; "
        "fill is the DEM's requested fill (the axis), mc_fill the fill the Monte Carlo ran at",
    )
    return out


def write_calibration(dem_point: str | PathLike, output: str | PathLike, **kw) -> Path:
    """:func:`calibration` of the DEM point file ``dem_point``, written atomically to ``output``."""
    dem = open_run(dem_point)
    CONTRACTS["dem"].check(dem, str(dem_point))
    return write_netcdf(calibration(dem, source=str(dem_point), **kw), output)


def write_matched(
    dem_point: str | PathLike, cal_file: str | PathLike, output: str | PathLike, mixing: str, **kw
) -> Path:
    """:func:`matched` of the DEM point file and calibration file, written atomically to ``output``."""
    dem, cal = open_run(dem_point), open_run(cal_file)
    CONTRACTS["dem"].check(dem, str(dem_point))
    CONTRACTS["cal"].check(cal, str(cal_file))
    return write_netcdf(matched(dem, cal, mixing, **kw), output)
