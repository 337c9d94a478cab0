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
``mc_fill``, ``mc_gamma``, ``mc_sigma``. Every file derived from a DEM point (the calibration too)
carries its wall, ``rougheners``, where the DEM point file states it (an optional axis,
:data:`rotdisp.points.grid.OPTIONAL_DIMS`): the smooth wall is calibrated on its own horizontal drum.

The Monte Carlo with what was measured (issue 18)
-------------------------------------------------
For every DEM point the Monte Carlo runs with the avalanche the DEM's analysis measured, particle
by particle, and nothing fitted to an RMSD, from the particles' cycles through the bed
(:mod:`rotdisp.dem.cycles`: crossing to crossing of the ray from the axis into the bed, no
threshold): the DEM's gamma and fill as above; the landing points drawn from the cycles' conditional
density of w_k+1/W given w_k/W (``cycle_landing_density``, mixing tabulated); the step
dz = c0 + c1 L + sigma L xi with the cycles' least-squares line and its spread about it
(``cycle_step_intercept_dem``, ``cycle_step_slope_dem``, ``cycle_step_spread_dem``: Eq. 7 has c0 = 0 and
c1 = tan alpha, and the cycles' step carries an offset of a few mm that Eq. 7 lacks); the time in the layer
t_s = t0 + b L from the least-squares line of the cycles' excess over their rigid arcs
(``cycle_excess_t0_dem``, ``cycle_excess_slope_dem``; negative where a thick layer shortens the cycle)
plus kappa sigma L xi + noise eta, the regression of the line's residual on the step's
(``cycle_timing_kappa_dem``, ``cycle_timing_noise_dem``: a long step takes long); the step made at a
uniform rate over the width of the cycles' median 10-90 % rise (``cycle_step_width_dem``: a DEM
particle makes its step over about 1.3 s, not at once); and its particles start in the cycles'
equilibrium renewal state (``start = "renewal"``, :mod:`rotdisp.montecarlo`): anywhere in a cycle
drawn by its length, the flowing layer included, as the DEM's warmed-up record is. Each of these was
measured to matter (docs/validation.md, "How a particle makes its step"): with Eq. 7's step, the horizontal
drum's sigma and the start on the rigid arcs the Monte Carlo met the DEM only by a cancellation of errors.
The horizontal drum's ``sigma_cycle_dem`` at the same fill and L is recorded beside the run's own
(attribute ``horizontal_sigma``). The passages of :mod:`rotdisp.dem.passages` were used before
(issue 18): they hinge on the layer criterion's rest time and cut an avalanche of a thick layer into
fragments, and put the Monte Carlo's ripple 6-9 % long where the cycles put it within 3 % of the
DEM's (docs/validation.md). (The fit of p below keeps the bed's start: with partial mixing it is
stationary on the rigid arcs.)
A record shorter than about a revolution has no complete cycle: its
measured Monte Carlo is NaN, with the reason in the file (:func:`unmeasured`).
A DEM point file without these variables is refused with a one-line error naming the first one
missing.

The same Monte Carlo gives the DEM point's residence times in the kilns (:func:`measured_residence`,
:mod:`rotdisp.montecarlo.rtd`: E(theta), the mean residence time, D_ax and Pe, with the time in the
layer), beside the Monte Carlo's perfect and no mixing.

As a check of that route, the probability p of partial mixing (the others inputs as measured) is
fitted to the DEM's RMSD g(t) by least squares over 0 < t <= T: the Monte Carlo runs at p_k = k /
K_P, k = 0 .. K_P, with the same seed (one uniform u decides a redraw, u < p, so the runs share
their random numbers and RMSD(t; p) is smooth in p); between two nodes RMSD(t; p) is taken
linear in p, which makes the sum of squares piecewise quadratic and its minimum over [0, 1]
exact. Its standard error is that of the segments, as for sigma: the same fit to each of the K
segments' curves g_k gives p_k, se(p) = std(p_k, ddof=1) / sqrt(K). With cycles measured as the
model defines them, p_fit ~ 1 - corr(w_k, w_k+1) (``cycle_corr_dem``).
"""

from __future__ import annotations

import math
import sys
from os import PathLike
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp import paper
from rotdisp.geometry import FILL_MAX
from rotdisp.io import provenance, write_netcdf
from rotdisp.montecarlo import MonteCarloParams, landing
from rotdisp.montecarlo.kiln import ResidenceParams
from rotdisp.montecarlo.model import run
from rotdisp.montecarlo.rtd import residence
from rotdisp.points.contract import CONTRACTS, open_run
from rotdisp.points.grid import WALL_DIMS, point_seed
from rotdisp.validation import check_range

#: calibration uses perfect mixing (as the paper's Fig. 4)
CALIBRATION_MIXING = "perfect"
#: what the measured Monte Carlo reads from a DEM point file (its analysis of the cycles, rotdisp.dem.cycles):
#: variable -> the MonteCarloParams field it sets
MEASURED = {
    "cycle_excess_t0_dem": "transit_t0",
    "cycle_excess_slope_dem": "transit_slope",
    "cycle_step_intercept_dem": "step_offset",
    "cycle_step_slope_dem": "step_slope",
    "cycle_step_spread_dem": "sigma",
    "cycle_timing_kappa_dem": "transit_kappa",
    "cycle_timing_noise_dem": "transit_noise",
    "cycle_step_width_dem": "step_width",
}
#: ... and from the horizontal drum's point file at the same fill and L: its sigma, recorded beside the
#: inclined drum's own spread for comparison (``horizontal_sigma``)
HORIZONTAL_SIGMA = "sigma_cycle_dem"
#: the DEM's landing table (rotdisp.montecarlo.landing)
LANDING_VARIABLE = "cycle_landing_density"
#: the measured Monte Carlo's start: the equilibrium renewal state of its cycles (rotdisp.montecarlo), as the
#: DEM's warmed-up record is in its own, the flowing layer included
START = "renewal"
#: intervals of the grid of p on [0, 1] for the fit of partial mixing (K_P in the module docstring)
P_INTERVALS = 10


def check_t_max(t_max: float | None, first_lag: float, name: str = "t_max") -> float | None:
    """``t_max`` [s] of the fit window if it leaves at least one lag in (0, t_max] (lags every
    ``first_lag`` seconds), or None (the whole window); else ``ValueError`` naming ``name``."""
    if t_max is None:
        return None
    return check_range(name, t_max, first_lag, unit="s")


def fit_window(dem: xr.Dataset, t_max: float | None = None) -> int:
    """Number of the DEM point's lags in the fit window 0 <= t <= min(its last lag, ``t_max``)
    (the fit uses lags 1 .. n - 1); ``ValueError`` when no lag but t = 0 is in it."""
    t_dem = dem["t"].values
    if t_dem.size < 2:
        raise ValueError(f"the DEM point has {t_dem.size} lag(s): no lag in the fit window")
    t_max = check_t_max(t_max, float(t_dem[1]))
    t_end = float(t_dem[-1]) if t_max is None else min(t_max, float(t_dem[-1]))
    return int(np.searchsorted(t_dem, t_end * (1 + 1e-12), side="right"))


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
    n = fit_window(dem, t_max)
    t_end = float(t_dem[n - 1])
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


def _wall(dem: xr.Dataset) -> dict[str, int]:
    """The DEM point's wall (``rougheners``) where its file states it, else nothing."""
    return {d: int(dem.attrs[d]) for d in WALL_DIMS if d in dem.attrs}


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
            **_wall(dem),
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
    for key in ("fill", "length", *WALL_DIMS):
        there = (key in dem.attrs, key in cal.attrs)
        if there == (False, False):
            continue
        if not all(there) or not math.isclose(float(dem.attrs[key]), float(cal.attrs[key]), rel_tol=1e-12):
            raise ValueError(
                f"calibration for {key} = {cal.attrs.get(key)!r}, DEM point at {key} = {dem.attrs.get(key)!r}"
            )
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
        **_wall(dem),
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


def _require_measured(ds: xr.Dataset, names, source: str) -> None:
    for name in names:
        if name not in ds.variables:
            raise ValueError(
                f"{source}: variable {name!r} missing: the DEM point file has no measured avalanche "
                "(rotdisp dem-analyse with the cycle analysis of rotdisp.dem.cycles)"
            )


def measured_inputs(dem: xr.Dataset, horizontal: xr.Dataset | None = None, source: str = "dataset") -> dict[str, float]:
    """The measured avalanche of a DEM point file: the MonteCarloParams fields of :data:`MEASURED` (the time
    in the layer, its coupling and noise, the step line, its spread as sigma and the step's width), after
    checking that it has them and the landing table, and that the horizontal drum's point file ``horizontal``
    (``None``: ``dem`` is itself the horizontal drum) has its sigma (:data:`HORIZONTAL_SIGMA`) at the same
    fill and L; ``ValueError`` naming the first missing variable or the mismatched axis otherwise."""
    _require_measured(dem, (LANDING_VARIABLE, *MEASURED), source)
    if horizontal is None:
        horizontal, horizontal_source = dem, source
    else:
        horizontal_source = horizontal.encoding.get("source", "the horizontal drum's file")
    _require_measured(horizontal, (HORIZONTAL_SIGMA,), horizontal_source)
    axes, h_axes = _dem_axes(dem), _dem_axes(horizontal)
    if h_axes["beta"] != paper.BETA_HORIZONTAL:
        raise ValueError(
            f"{horizontal_source}: beta = {h_axes['beta']:g} degree: the measured Monte Carlo records the sigma "
            f"of the horizontal drum (beta = {paper.BETA_HORIZONTAL:g}) beside its own"
        )
    axes.update(_wall(dem))
    h_axes.update(_wall(horizontal))
    for axis in ("fill", "length", *WALL_DIMS):
        if h_axes.get(axis) != axes.get(axis):
            raise ValueError(
                f"{horizontal_source}: {axis} = {h_axes.get(axis)!r}, but the DEM point {source} has {axis} = "
                f"{axes.get(axis)!r}: the horizontal drum must be at the same fill, length and wall"
            )
    return {field: float(dem[name]) for name, field in MEASURED.items()}


def horizontal_sigma(dem: xr.Dataset, horizontal: xr.Dataset | None) -> float:
    """The horizontal drum's sigma from its cycles (``dem`` itself where ``horizontal`` is None)."""
    return float((dem if horizontal is None else horizontal)[HORIZONTAL_SIGMA])


#: the inputs that stand in for an unmeasured avalanche, so that its files have their shape (all NaN)
STAND_IN = dict(
    mixing="perfect",
    landing_table=None,
    landing_variable=landing.VARIABLE,
    start="bed",
    mixing_p=None,
    transit_t0=0.0,
    transit_slope=0.0,
    sigma=0.0,
    step_offset=0.0,
    step_slope=None,
    transit_kappa=0.0,
    transit_noise=0.0,
    step_width=0.0,
)


def unmeasured(dem: xr.Dataset, horizontal: xr.Dataset | None = None) -> list[str]:
    """The measured inputs of the DEM point file ``dem`` (and the horizontal drum's sigma) that are not
    finite, or a landing table whose chain has no unique stationary law (the measured Monte Carlo's
    start): a drum whose record held too few cycles to measure them (a sliding smooth wall, a record
    shorter than about a revolution)."""
    names = [name for name in MEASURED if not math.isfinite(float(dem[name]))]
    if not math.isfinite(float((dem if horizontal is None else horizontal)[HORIZONTAL_SIGMA])):
        names.append(HORIZONTAL_SIGMA)
    table = dem[LANDING_VARIABLE].values
    if not np.isfinite(table).any():
        names.append(LANDING_VARIABLE)
    else:
        try:  # the stationary START needs one stationary law; a sparse table (few cycles) may hold bins
            # that only land in themselves
            landing.stationary_law(landing.landing_cdf(table))
        except ValueError:
            names.append(f"{LANDING_VARIABLE} (no unique stationary law)")
    return names


def _blank(out: xr.Dataset, missing: list[str], source: str) -> xr.Dataset:
    """``out`` with every float variable NaN and the reason in its attributes (:func:`unmeasured`)."""
    for name, da in out.data_vars.items():
        if np.issubdtype(da.dtype, np.floating):
            out[name] = da.copy(data=np.full(da.shape, np.nan))
    reason = f"no measured avalanche: {', '.join(missing)} not finite (too few cycles); every value NaN"
    out.attrs.update(measured_avalanche=0, **dict.fromkeys((f"mc_{f}" for f in MEASURED.values()), math.nan))
    out.attrs["comment"] = f"{reason}. {out.attrs.get('comment', '')}".strip()
    print(f"rotdisp: {source}: {reason}", file=sys.stderr)
    return out


def _measured_file(out: xr.Dataset, dem: xr.Dataset, horizontal: xr.Dataset | None, source) -> xr.Dataset:
    """``out`` marked measured (attribute ``measured_avalanche`` 1), or blanked where the DEM point
    file ``source`` has no measured avalanche (:func:`_blank`)."""
    missing = unmeasured(dem, horizontal)
    if missing:
        return _blank(out, missing, str(source))
    out.attrs["measured_avalanche"] = 1
    return out


def _dem_axes(dem: xr.Dataset) -> dict[str, float]:
    return {k: float(dem.attrs[k]) for k in ("fill", "beta", "length")}


def _measured_fields(
    dem: xr.Dataset, dem_path: str | PathLike, base_seed: int, mixing_p: float | None, horizontal: xr.Dataset | None
) -> dict:
    """The fields the measured Monte Carlo of a DEM point shares with its residence times: the
    DEM's fill (capped), beta and gamma, its measured avalanche (sigma from ``horizontal``,
    :func:`measured_inputs`), the mixing and the seed."""
    mixing = (
        dict(mixing="tabulated", landing_table=str(dem_path), landing_variable=LANDING_VARIABLE, start=START)
        if mixing_p is None
        else dict(mixing="partial", mixing_p=mixing_p)
    )
    fields = dict(
        fill=_mc_fill(dem)[0],
        beta=float(dem.attrs["beta"]),
        gamma=float(dem["gamma"]),
        seed=point_seed(base_seed, _dem_axes(dem)),
        **mixing,
        **measured_inputs(dem, horizontal, str(dem_path)),
    )
    if unmeasured(dem, horizontal):  # the files keep their shape, blanked by _measured_file
        fields.update(STAND_IN, **({} if mixing_p is None else dict(mixing="partial", mixing_p=mixing_p)))
    return fields


def measured_params(
    dem: xr.Dataset,
    dem_path: str | PathLike,
    *,
    particles: int,
    base_seed: int,
    t_end: float,
    radius: float,
    rps: float,
    mixing_p: float | None = None,
    horizontal: xr.Dataset | None = None,
) -> MonteCarloParams:
    """The Monte Carlo of the DEM point file ``dem`` (read from ``dem_path``) with its measured
    avalanche (module docstring): mixing tabulated from its landing table, or partial with
    ``mixing_p`` (the fit of p), and sigma from the horizontal drum's point file ``horizontal``
    (the same fill and L; ``None`` where ``dem`` is the horizontal drum); its seed is that of the
    DEM point's axes."""
    return MonteCarloParams(
        **_measured_fields(dem, dem_path, base_seed, mixing_p, horizontal),
        particles=particles,
        t_end=t_end,
        dt_out=float(dem.attrs["dt_out"]),
        radius=radius,
        rps=rps,
    )


def measured_residence_params(
    dem: xr.Dataset,
    dem_path: str | PathLike,
    *,
    lengths,
    particles: int,
    theta_max: float,
    theta_bins: int,
    base_seed: int,
    radius: float,
    rps: float,
    horizontal: xr.Dataset | None = None,
) -> ResidenceParams:
    """The residence-time run of the kilns ``lengths`` [m] with the DEM point's measured avalanche
    (:func:`measured_params`'s inputs, tabulated mixing, sigma from the horizontal drum's point file
    ``horizontal``; the same seed, so its particles are the first ``particles`` of the measured
    Monte Carlo's)."""
    return ResidenceParams(
        **_measured_fields(dem, dem_path, base_seed, None, horizontal),
        particles=particles,
        lengths=tuple(lengths),
        theta_max=theta_max,
        theta_bins=theta_bins,
        radius=radius,
        rps=rps,
    )


def measured_residence(dem: xr.Dataset, dem_path: str | PathLike, **settings) -> xr.Dataset:
    """The kilns' residence times (:func:`rotdisp.montecarlo.rtd.residence`: E(theta), the mean
    residence time, D_ax and Pe of the ADM) of the Monte Carlo with the DEM point's measured
    avalanche (:func:`measured_residence_params`), filed under the DEM's axes (fill, beta, length)."""
    p = measured_residence_params(dem, dem_path, **settings)
    comment = (
        "residence times of the Monte Carlo with the DEM point's measured avalanche (its gamma and fill, "
        "landing table, time in the layer and sigma from its passages); fill is the DEM's requested fill"
    )
    return _measured_result(
        residence(p), dem, dem_path, p, settings.get("horizontal"), "montecarlo_measured_rtd", comment
    )


def _measured_result(
    out: xr.Dataset,
    dem: xr.Dataset,
    dem_path: str | PathLike,
    p: MonteCarloParams,
    horizontal: xr.Dataset | None,
    model: str,
    comment: str,
    **extra,
) -> xr.Dataset:
    """``out``, a result of the Monte Carlo ``p`` of the DEM point file ``dem`` (read from
    ``dem_path``), filed as the measured ``model``: the DEM's axes and wall, the inputs it ran with,
    ``comment`` and ``extra`` in its attributes, then marked measured or blanked (:func:`_measured_file`)."""
    out.attrs.update(
        _dem_axes(dem),
        **_wall(dem),
        model=model,
        mc_fill=p.fill,
        mc_fill_capped=int(_mc_fill(dem)[1]),
        mc_gamma=p.gamma,
        mc_beta=p.beta,
        **{f"mc_{f}": getattr(p, f) for f in MEASURED.values()},
        horizontal_sigma=horizontal_sigma(dem, horizontal),
        comment=comment,
        **extra,
    )
    return _measured_file(out, dem, horizontal, dem_path)


def measured(dem: xr.Dataset, dem_path: str | PathLike, **settings) -> xr.Dataset:
    """The Monte Carlo with the DEM point's measured avalanche (:func:`measured_params`), filed
    under the DEM's axes (fill, beta, length): nothing in it was fitted to an RMSD."""
    p = measured_params(dem, dem_path, **settings)
    comment = (
        "Monte Carlo with the DEM point's measured avalanche: its gamma and fill, landing table, "
        "time in the layer, and sigma from the passages of the horizontal drum at its fill and L; "
        "fill is the DEM's requested fill (the axis)"
    )
    return _measured_result(run(p), dem, dem_path, p, settings.get("horizontal"), "montecarlo_measured", comment)


def fit_p(g: np.ndarray, curves: np.ndarray, grid: np.ndarray) -> float:
    """The p in [grid[0], grid[-1]] minimising sum_t (g(t) - m(t; p))^2, with m linear in p between
    the rows of ``curves`` (m at each node of ``grid``): the exact minimum of the piecewise
    quadratic (module docstring). NaN entries of ``g`` are skipped."""
    g, curves = np.asarray(g, dtype=np.float64), np.asarray(curves, dtype=np.float64)
    ok = np.isfinite(g) & np.all(np.isfinite(curves), axis=0)
    if not ok.any():
        raise ValueError("no lag with data in the fit window of p")
    g, curves = g[ok], curves[:, ok]
    best, best_sse = float(grid[0]), float(np.sum((g - curves[0]) ** 2))
    for k in range(len(grid) - 1):
        a, b = curves[k], curves[k + 1] - curves[k]  # m = a + s b, s = (p - p_k) / (p_{k+1} - p_k)
        bb = float(np.dot(b, b))
        s = float(np.clip(np.dot(g - a, b) / bb, 0.0, 1.0)) if bb > 0.0 else 0.0
        sse = float(np.sum((g - a - s * b) ** 2))
        if sse < best_sse:
            best, best_sse = float(grid[k] + s * (grid[k + 1] - grid[k])), sse
    return best


def p_fit(dem: xr.Dataset, dem_path: str | PathLike, *, t_max: float | None = None, **settings) -> xr.Dataset:
    """The probability p of partial mixing fitted to the DEM point's RMSD with its standard error
    (module docstring), the other inputs as measured; the point file of the fit: scalars
    ``p_fit``, ``p_fit_err`` [1] and the Monte Carlo RMSD at p_fit, ``rmsd(t)`` [m^2], on the DEM's lags."""
    t_dem = dem["t"].values
    n = fit_window(dem, t_max)
    grid = np.linspace(0.0, 1.0, P_INTERVALS + 1)
    runs = [run(measured_params(dem, dem_path, t_end=float(t_dem[-1]), mixing_p=float(q), **settings)) for q in grid]
    curves = np.array([r["rmsd"].values for r in runs])
    p = fit_p(dem["rmsd"].values[1:n], curves[:, 1:n], grid)
    seg = np.array([fit_p(c[1:n], curves[:, 1:n], grid) for c in dem["rmsd_segment"].values])
    k = seg.size
    p_err = float(seg.std(ddof=1) / math.sqrt(k)) if k > 1 else math.nan
    j = min(int(np.searchsorted(grid, p, side="right")) - 1, P_INTERVALS - 1)
    s = (p - grid[j]) / (grid[j + 1] - grid[j])
    params = measured_params(dem, dem_path, t_end=float(t_dem[-1]), mixing_p=p, **settings)
    first = runs[0]
    out = xr.Dataset(
        {
            "rmsd": (
                "t",
                (1.0 - s) * curves[j] + s * curves[j + 1],
                {
                    "units": "m2",
                    "long_name": "Monte Carlo RMSD at p_fit (partial mixing, the other inputs measured), "
                    "interpolated linearly in p between the fit's nodes",
                },
            ),
            "p_fit": (
                (),
                p,
                {
                    "units": "1",
                    "long_name": "partial mixing: probability of a redraw of the landing point, fitted to the DEM RMSD",
                    "comment": f"least squares over 0 < t <= {float(t_dem[n - 1]):g} s, nodes p = k/{P_INTERVALS}",
                },
            ),
            "p_fit_err": (
                (),
                p_err,
                {"units": "1", "long_name": f"standard error of p_fit from the spread of the fits to {k} segments"},
            ),
        },
        coords={
            "t": ("t", first["t"].values, dict(first["t"].attrs)),
            "tn": ("t", first["tn"].values, dict(first["tn"].attrs)),
        },
        attrs=provenance(params),
    )
    return _measured_result(
        out,
        dem,
        dem_path,
        params,
        settings.get("horizontal"),
        "mixing_fit",
        "p of partial mixing fitted to the DEM point's RMSD; the other inputs as the measured Monte Carlo",
        dt_out=float(dem.attrs["dt_out"]),
        mc_seed=params.seed,
        fit_t_max=float(t_dem[n - 1]),
        segments=k,
        source=str(dem_path),
    )


def _open_measured(dem_point, horizontal_point) -> tuple[xr.Dataset, xr.Dataset | None]:
    """The DEM point file and the horizontal drum's (None: the same file), both checked."""
    dem = open_run(dem_point)
    CONTRACTS["dem"].check(dem, str(dem_point))
    if horizontal_point is None or Path(horizontal_point) == Path(dem_point):
        return dem, None
    horizontal = open_run(horizontal_point)
    CONTRACTS["dem"].check(horizontal, str(horizontal_point))
    horizontal.encoding["source"] = str(horizontal_point)
    return dem, horizontal


def _measured_writer(compute, name: str):
    """The writer of :func:`compute`'s file: ``name(dem_point, output, *, horizontal_point=None,
    **settings)`` opens and checks the DEM point file and the horizontal drum's (same fill and L;
    None: ``dem_point`` is it), and writes atomically to ``output``."""

    def write(
        dem_point: str | PathLike, output: str | PathLike, *, horizontal_point: str | PathLike | None = None, **settings
    ) -> Path:
        dem, horizontal = _open_measured(dem_point, horizontal_point)
        return write_netcdf(compute(dem, dem_point, horizontal=horizontal, **settings), output)

    write.__name__ = write.__qualname__ = name
    write.__doc__ = (
        f":func:`{compute.__name__}` of the DEM point file ``dem_point`` with sigma from the horizontal "
        "drum's point file ``horizontal_point`` (same fill and L; None: ``dem_point`` is it), written "
        "atomically to ``output``."
    )
    return write


write_measured = _measured_writer(measured, "write_measured")
write_p_fit = _measured_writer(p_fit, "write_p_fit")
write_measured_residence = _measured_writer(measured_residence, "write_measured_residence")
