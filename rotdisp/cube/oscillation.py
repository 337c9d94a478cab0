r"""The oscillation period of RMSD(t): the DEM against the Monte Carlo models (issue 18).

RMSD(t) of a rolling drum grows with a ripple: the particles' cycles (rigid rotation through the
bed, then an avalanche) are nearly in phase at the start, so the spread of their axial positions
rises in steps of one cycle. The Monte Carlo with perfect mixing at fill 0.5 has every cycle last
tau = 1 / (2 n) (half a revolution) plus the time in the layer t_s; the paper's DEM minima sit
later (t n = 0.58 and 1.15 against 0.5 and 1.0), a longer cycle. This module measures that period
the same way for every curve of the cube, so the models can be compared on one measure.

Model of a curve
----------------
::

  y(t) = c0 + c1 t + c2 t^2 + a cos(omega t) + b sin(omega t),  omega = 2 pi / P

  y      RMSD(t) [m^2] at the times t [s] of the curve (t >= 0)
  c_k    the smooth growth (ballistic to diffusive) [m^2 s^-k]
  a, b   the ripple's fundamental [m^2] (``HARMONICS`` = 1 term)
  P      the period [s]

For a fixed P the model is linear in its five coefficients (least squares); P is the minimiser
of the residual sum of squares over ``PERIOD_RANGE`` x (1 / n) (a grid of ``GRID`` periods
uniform in frequency, refined by a parabola through the best grid point and its neighbours). The
curve needs at least ``MIN_CYCLES`` periods in its window, so a window of duration T resolves
periods up to T / ``MIN_CYCLES``. Curves are weighted equally in time (the DEM's standard error
has one or few degrees of freedom: weighting by it would rest on a poorly known number).

On the exact fill-0.5 curves of :func:`rotdisp.montecarlo.theory.half_fill_rmsd` over 20 s (cycle
tau + t_s = 6 to 7.5 s) the estimate is within 2.0 % of the cycle (tests/test_cube_oscillation.py).
Two choices were measured and dropped: a ripple amplitude growing with t ((a0 + a1 t) cos) biased
it by up to 7 %; harmonics (2 omega, 3 omega) halved the bias on the exact curves but let the fit
take a subharmonic 2P, whose second harmonic is P (it read 10.5 s for the default run's fill-0.26
DEM curve, whose ripple is 5.3 s by eye).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

#: the periods searched, as fractions of a revolution 1 / n [1]
PERIOD_RANGE = (0.2, 1.0)
#: periods on the search grid (uniform in frequency)
GRID = 800
#: harmonics of the ripple in the model
HARMONICS = 1
#: the fewest periods a curve's window must hold for its period to be measured
MIN_CYCLES = 1.5


def _design(t: np.ndarray, omega: float) -> np.ndarray:
    cols = [np.ones_like(t), t, t * t]
    for h in range(1, HARMONICS + 1):
        cols += [np.cos(h * omega * t), np.sin(h * omega * t)]
    return np.stack(cols, axis=1)


def _rss(t: np.ndarray, y: np.ndarray, period: float) -> float:
    a = _design(t, 2.0 * math.pi / period)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = y - a @ coef
    return float(r @ r)


def trend(t, y, period: float) -> tuple[float, float, float]:
    """The smooth growth (c0, c1, c2) [m^2, m^2/s, m^2/s^2] of the model of the module docstring fitted
    to ``y(t)`` with the ripple's period ``period`` [s] held fixed (least squares over the finite
    points). c2 > 0: the curve grows faster than linearly about its ripple (the paper's fill-0.5
    DEM), c2 < 0 slower."""
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(t) & np.isfinite(y)
    coef, *_ = np.linalg.lstsq(_design(t[ok], 2.0 * math.pi / period), y[ok], rcond=None)
    return float(coef[0]), float(coef[1]), float(coef[2])


def oscillation_period(t, y, rps: float) -> float:
    """The period P [s] of the ripple of the curve ``y(t)`` (module docstring) for a drum turning at
    ``rps`` [rev/s]; NaN where the curve has fewer than 10 finite points or its window holds fewer
    than :data:`MIN_CYCLES` of the shortest period searched."""
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(t) & np.isfinite(y)
    t, y = t[ok], y[ok]
    rev = 1.0 / rps
    lo, hi = PERIOD_RANGE[0] * rev, PERIOD_RANGE[1] * rev
    if t.size < 10:
        return math.nan
    hi = min(hi, (t[-1] - t[0]) / MIN_CYCLES)
    if not hi > lo:
        return math.nan
    scale = float(np.max(np.abs(y))) or 1.0
    y = y / scale
    freq = np.linspace(1.0 / hi, 1.0 / lo, GRID)
    rss = np.array([_rss(t, y, 1.0 / f) for f in freq])
    k = int(np.argmin(rss))
    if 0 < k < GRID - 1:  # parabola through the minimum and its neighbours (in frequency)
        r0, r1, r2 = rss[k - 1], rss[k], rss[k + 1]
        den = r0 - 2.0 * r1 + r2
        shift = 0.5 * (r0 - r2) / den if den > 0 else 0.0
        f = freq[k] + shift * (freq[1] - freq[0])
    else:
        f = freq[k]
    return float(1.0 / f)


def periods(curve: xr.DataArray, rps: float, dim: str = "t") -> xr.DataArray:
    """:func:`oscillation_period` of every curve of ``curve`` along ``dim``, on its other dims [s]."""
    out = xr.apply_ufunc(
        lambda y: oscillation_period(curve[dim].values, y, rps),
        curve,
        input_core_dims=[[dim]],
        vectorize=True,
    )
    return out.assign_attrs(units="s", long_name=f"period of the ripple of {curve.name or 'the curve'} (RMSD(t))")


#: the cube's curves compared with the DEM's: name in the result, cube variable, selection
MC_CURVES = (
    ("mc_measured", "rmsd_mc_measured", {}),
    ("mc_perfect", "rmsd_mc_matched", {"mixing": "perfect"}),
    ("mc_none", "rmsd_mc_matched", {"mixing": "none"}),
    ("mc_p_fit", "rmsd_mc_p_fit", {}),
)


def rmsd_periods(cube: xr.Dataset) -> xr.Dataset:
    """The ripple's period of the DEM's RMSD(t) and of each Monte Carlo on the DEM's axes (fill,
    beta, length) over the DEM's window: ``period_dem`` [s] and, for each of :data:`MC_CURVES`
    present in the cube, ``period_<name>`` [s] and ``period_ratio_<name>`` (its period / the DEM's)
    [1]. The curves are cut to the DEM's window (its times with a finite RMSD)."""
    if "rmsd_dem" not in cube:
        raise ValueError("rmsd_periods: the cube has no rmsd_dem (no DEM points)")
    rps = float(cube.attrs["rps_dem"])
    dem = cube["rmsd_dem"]
    finite = dem.notnull().any([d for d in dem.dims if d != "t"])
    t_max = float(dem["t"].where(finite, drop=True).max())
    window = {"t": slice(0.0, t_max)}
    out = {"period_dem": periods(dem.sel(window), rps)}
    for name, var, sel in MC_CURVES:
        if var not in cube:
            continue
        p = periods(cube[var].sel(sel, drop=True).sel(window), rps)
        out[f"period_{name}"] = p
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = p / out["period_dem"]
        out[f"period_ratio_{name}"] = ratio.assign_attrs(units="1", long_name=f"period of {var} / the DEM's")
    comment = "rotdisp.cube.oscillation: least-squares ripple period over the DEM's window"
    return xr.Dataset(out, attrs={"comment": comment})
