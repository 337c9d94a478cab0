"""One Monte Carlo run as a labelled Dataset: :func:`simulate` (the model: :mod:`rotdisp.montecarlo`)."""

from __future__ import annotations

import hashlib

import numpy as np
import xarray as xr

from rotdisp import geometry, paper
from rotdisp.io import provenance
from rotdisp.montecarlo.kernel import moments
from rotdisp.montecarlo.landing import VARIABLE as LANDING_VARIABLE, read_landing_cdf
from rotdisp.montecarlo.params import MonteCarloParams
from rotdisp.points.contract import MC_CONTRACT


def summarise(sums: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Mean, RMSD (Eq. 2), their sampling standard errors and the mean avalanche count per particle
    from the power sums and counts of ``n`` samples."""
    m1, m2, m3, m4, count = (sums[:, k] / n for k in range(5))
    var = np.maximum(m2 - m1 * m1, 0.0)
    mu4 = m4 - 4.0 * m1 * m3 + 6.0 * m1 * m1 * m2 - 3.0 * m1**4  # fourth central moment
    return {
        "mean_dz": m1,
        "rmsd": var,
        "mean_dz_se": np.sqrt(var / n),
        "rmsd_se": np.sqrt(np.maximum(mu4 - var * var, 0.0) / n),
        "avalanches": count,
    }


#: long names of the variables of a Monte Carlo point file (on t; units: the point contract,
#: :data:`rotdisp.points.contract.MC_CONTRACT`)
LONG_NAMES = {
    "rmsd": "mean square axial displacement relative to the mean displacement (RMSD, Eq. 2)",
    "mean_dz": "mean axial displacement <z(t) - z(0)>, positive in the direction of bulk flow",
    "rmsd_se": "sampling standard error of rmsd, sqrt((mu4 - rmsd^2) / N)",
    "mean_dz_se": "sampling standard error of mean_dz, sqrt(rmsd / N)",
    "avalanches": "mean number of avalanches per particle since t = 0",
}
#: the variables of a Monte Carlo point file: name -> (units, long_name)
VARIABLES = {name: (units, LONG_NAMES[name]) for name, units in MC_CONTRACT.series.items()}


def simulate(
    fill: float,
    beta: float,
    gamma: float,
    mixing: str,
    sigma: float,
    particles: int,
    seed: int,
    t_end: float,
    dt_out: float,
    radius: float = paper.RADIUS,
    rps: float = paper.RPS,
    mixing_p: float | None = None,
    landing_table: str | None = None,
    transit_t0: float = 0.0,
    transit_slope: float = 0.0,
    landing_variable: str = LANDING_VARIABLE,
    start: str = "bed",
    step_offset: float = 0.0,
    step_slope: float | None = None,
    transit_kappa: float = 0.0,
    transit_noise: float = 0.0,
    step_width: float = 0.0,
) -> xr.Dataset:
    """Run the Monte Carlo model and return RMSD(t) and the mean displacement as an xarray Dataset.

    Parameters are those of :class:`MonteCarloParams` (angles in degrees, SI otherwise). The
    Dataset has data variables ``rmsd`` [m^2], ``mean_dz`` [m] and their standard errors on
    coordinate ``t`` [s], auxiliary coordinate ``tn`` (revolutions), and the inputs, ``tan_alpha``,
    the bed depth and the Froude number as attributes. Warns when the Froude number is outside
    the rolling-mode range. ``mixing_p`` (partial), ``landing_table`` (tabulated) and the time in
    the flowing layer t_s = ``transit_t0`` + ``transit_slope`` (w1 + w2) [s] (with its coupling
    ``transit_kappa`` [s/m] to the collisional step and its noise ``transit_noise`` [s]), the ``start``,
    the step's line ``step_offset`` [m] + ``step_slope`` (w1 + w2) and the time ``step_width`` [s] it
    is made over as in :mod:`rotdisp.montecarlo`.
    """
    return run(
        MonteCarloParams(
            fill,
            beta,
            gamma,
            mixing,
            sigma,
            particles,
            seed,
            t_end,
            dt_out,
            radius,
            rps,
            mixing_p,
            landing_table,
            transit_t0,
            transit_slope,
            landing_variable,
            start,
            step_offset,
            step_slope,
            transit_kappa,
            transit_noise,
            step_width,
        )
    )


def run(p: MonteCarloParams) -> xr.Dataset:
    """:func:`simulate` for validated parameters ``p`` (a landing table is read and checked first)."""
    cdf = read_landing_cdf(p.landing_table, p.landing_variable) if p.mixing == "tabulated" else None
    ds = to_dataset(p, summarise(moments(p, cdf), p.particles))
    if cdf is not None:
        ds.attrs["landing_table_sha256"] = hashlib.sha256(np.ascontiguousarray(cdf).tobytes()).hexdigest()
    return ds


def to_dataset(p: MonteCarloParams, fields: dict[str, np.ndarray]) -> xr.Dataset:
    """Label the outputs of a run of ``p`` with coordinates, units and provenance."""
    t = p.times
    coords = {
        "t": ("t", t, {"units": "s", "long_name": "time since the start", "standard_name": "time"}),
        "tn": ("t", t * p.rps, {"units": "1", "long_name": "number of revolutions t n"}),
    }
    data = {name: ("t", fields[name], {"units": u, "long_name": ln}) for name, (u, ln) in VARIABLES.items()}
    h = p.depth
    attrs = provenance(
        p,
        model="montecarlo",
        title="rotdisp Monte Carlo model of axial dispersion (rolling mode)",
        tan_alpha=p.tan_alpha,
        depth=h,
        half_chord=geometry.half_chord(h, p.radius),
        froude=geometry.froude(p.rps, p.radius, warn=True),
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)
