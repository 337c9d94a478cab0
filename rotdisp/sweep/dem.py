"""The DEM part of a sweep: its grid points, each point's run and analysis parameters, their cost.

A sweep's ``dem`` settings (plain values, e.g. the ``dem:`` block of the workflow's config):

- ``grid``: value lists of ``fill`` [1], ``beta`` [degree] and ``length`` [m] (the DEM's inputs; its
  angle of repose and the fill its bed has are measured), and optionally ``rougheners`` [1], the
  roughener lines on the wall (0: a smooth wall; the run's ``n_rougheners``): the wall as an axis
  (:data:`rotdisp.points.grid.OPTIONAL_DIMS`), whose points are then named with it. For every
  (fill, L[, rougheners]) the horizontal drum, beta = 0, is added: the calibration of sigma needs it.
- ``run``: fields of :class:`~rotdisp.dem.params.DEMParams` (Table 1 defaults otherwise), except
  fill, beta, length, seed (and n_rougheners where ``grid`` sweeps the wall) and duration, which
  come from the point, ``base_seed`` and the analysis, and radius and rps, which come from the
  sweep's ``cylinder`` (the workflow's ``cylinder:`` block, which its Monte Carlo runs use too: one
  drum for both models; a ``run.radius`` or ``run.rps`` is refused)
  (the record is ``segments`` x ``segment`` long unless ``run.duration`` says otherwise); the frame
  interval ``run.dt_out`` defaults to the sweep's output interval.
- ``analysis``: fields of :class:`~rotdisp.dem.analysis.AnalysisParams`; the lag interval is the
  sweep's output interval ``dt_out``, so that the DEM and the Monte Carlo share t.
- ``base_seed``: the seed of each point is :func:`rotdisp.points.grid.point_seed` of it.

:func:`check_points` validates every point and returns the messages of the bad ones, so that a
sweep can stop before any job, listing them all.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp import paper
from rotdisp.dem.analysis import AnalysisParams, check_params
from rotdisp.dem.insert import check_capacity
from rotdisp.dem.params import FILL_RANGE, DEMParams, run_memory_bytes
from rotdisp.kernelcache import MODULE_ROLES, sources_stamp
from rotdisp.points.grid import MODEL_DIMS, WALL_DIMS, grid_points, point_label, point_seed
from rotdisp.sweep.calibrate import check_t_max
from rotdisp.validation import check_range

#: DEMParams fields that the sweep sets itself
SET_BY_SWEEP = ("fill", "beta", "length", "seed")
#: DEMParams fields that come from the sweep's cylinder (the Monte Carlo's drum)
CYLINDER_FIELDS = ("radius", "rps")
#: the DEMParams field of each optional axis of the DEM's points (the wall)
AXIS_FIELDS = {"rougheners": "n_rougheners"}
#: the horizontal drum, run for every (fill, L): the calibration of sigma needs it [degree]
HORIZONTAL = paper.BETA_HORIZONTAL
#: wall seconds per run on top of the stepping: start-up, a first compilation of the kernels (~2 min on a
#: busy 2-core machine), checkpoints and the assembly [s]
OVERHEAD_S = 180.0


def dims(dem: Mapping, model: str = "dem") -> tuple[str, ...]:
    """The axes of the points of ``model`` (the DEM, ``cal``, ``mc_matched``, ...) in this sweep:
    its :data:`~rotdisp.points.grid.MODEL_DIMS` and the wall where ``grid`` sweeps it."""
    swept = tuple(d for d in WALL_DIMS if d in dem["grid"])
    return MODEL_DIMS[model] + swept


def points(dem: Mapping) -> list[dict[str, float]]:
    """The DEM grid points: fill x (beta values and 0) x length [x rougheners], canonical order."""
    grid = dict(dem["grid"])
    grid["beta"] = sorted({float(b) for b in grid["beta"]} | {HORIZONTAL})
    return grid_points(grid, dims(dem))


def calibration_grid(dem: Mapping) -> dict[str, list]:
    """The grid of the calibrations of sigma: one per (fill, L[, rougheners]) of ``grid``."""
    return {d: list(dem["grid"][d]) for d in dims(dem, "cal")}


def unknown_keys(dem: Mapping) -> list[str]:
    """Keys of ``run`` and ``analysis`` that are no parameters (``run.<key>``, ``analysis.<key>``),
    ``run.n_rougheners`` where ``grid`` sweeps the wall, and ``run.radius``, ``run.rps`` (the cylinder's)."""
    swept = {AXIS_FIELDS[d] for d in WALL_DIMS if d in dem["grid"]}
    run_fields = {f.name for f in dataclasses.fields(DEMParams)} - set(SET_BY_SWEEP) - swept - set(CYLINDER_FIELDS)
    ana_fields = {f.name for f in dataclasses.fields(AnalysisParams)} - {"dt_out"}
    return [f"run.{k}" for k in dem.get("run", {}) if k not in run_fields] + [
        f"analysis.{k}" for k in dem.get("analysis", {}) if k not in ana_fields
    ]


def analysis_params(dem: Mapping, dt_out: float) -> AnalysisParams:
    """The analysis of every DEM point, lags every ``dt_out`` seconds."""
    return AnalysisParams(**{**dem.get("analysis", {}), "dt_out": float(dt_out)})


def run_params(dem: Mapping, point: Mapping, dt_out: float, *, cylinder: Mapping | None = None) -> DEMParams:
    """The DEM run of ``point`` (module docstring) in the drum ``cylinder`` (``radius`` [m], ``rps``
    [rev/s]; None: Table 1's); ``ValueError`` naming a bad value."""
    ana = analysis_params(dem, dt_out)
    run = dict(dem.get("run", {}))
    record = ana.segment * ana.segments
    run.setdefault("duration", record)
    run.setdefault("dt_out", float(dt_out))
    drum = {k: float(cylinder[k]) for k in CYLINDER_FIELDS} if cylinder is not None else {}
    p = DEMParams(
        **run,
        **drum,
        fill=point["fill"],
        beta=point["beta"],
        length=point["length"],
        seed=point_seed(int(dem["base_seed"]), point),  # the same for either wall (grid.SEEDLESS_DIMS)
        **{AXIS_FIELDS[d]: point[d] for d in WALL_DIMS if d in point},
    )
    try:  # everything the analysis job will check against the trajectory, checked now
        check_params(record_outline(p), ana)
    except ValueError as err:
        raise ValueError(
            f"analysis: {err} (the record of the run: run.duration = {p.duration:g} s, "
            f"frames every run.dt_out = {p.dt_out:g} s)"
        ) from None
    check_range("grid.fill", p.fill, *FILL_RANGE)  # the axis, also where run.n_particles sets the bed
    check_capacity(p)  # what the run's insertion would refuse, found now
    return p


def record_outline(p: DEMParams) -> xr.Dataset:
    """What :func:`rotdisp.dem.analysis.check_params` reads of the trajectory that run ``p`` will
    write (its frame times from the warm-up's end, every ``dt_out``, and the drum's attributes),
    without the particles: the analysis's checks run before the run."""
    frames = int(round(p.duration / p.dt_out)) + 1
    return xr.Dataset(
        coords={"time": p.warmup + p.dt_out * np.arange(frames)},
        attrs={"radius": p.radius, "length": p.length, "beta": p.beta},
    )


def _unknown_key_message(key: str) -> str:
    if key == "run.n_rougheners":
        return "dem.run.n_rougheners: the wall is an axis of dem.grid (rougheners); set it there only"
    if key.removeprefix("run.") in CYLINDER_FIELDS:
        return f"dem.{key}: the drum of both models is the cylinder block (cylinder.{key[4:]}); set it there only"
    return f"dem.{key}: not a parameter (see `rotdisp dem --help` and `rotdisp dem-analyse --help`)"


def check_points(dem: Mapping, dt_out: float, *, cylinder: Mapping | None = None) -> list[str]:
    """One message per bad DEM point (or a bad key of ``run``/``analysis``) in the drum ``cylinder``
    (as :func:`run_params` takes it); empty if all are fine."""
    bad = [_unknown_key_message(k) for k in unknown_keys(dem)]
    if bad:
        return bad
    try:  # the calibration job's fit window, checked now (lags every dt_out)
        check_t_max(dem.get("calibration", {}).get("t_max"), float(dt_out), "dem.calibration.t_max")
    except ValueError as err:
        bad.append(str(err))
    for point in points(dem):
        try:
            run_params(dem, point, dt_out, cylinder=cylinder)
        except (TypeError, ValueError) as err:
            bad.append(f"{point_label(point)}: {err}")
    return bad


def steps(p: DEMParams) -> int:
    """Time steps of a whole run: settling, warm-up and record."""
    return int(round((p.settle + p.warmup + p.duration) / p.dt))


def particle_steps(p: DEMParams) -> float:
    """The work of a run [particle-steps]."""
    return float(p.particle_number()) * steps(p)


def runtime_s(p: DEMParams, throughput: float) -> float:
    """Wall time of a run at ``throughput`` particle-steps per second, plus :data:`OVERHEAD_S` [s]."""
    return particle_steps(p) / throughput + OVERHEAD_S


def time_limit_min(p: DEMParams, throughput: float, attempt: int = 1) -> int:
    """Time limit of the job of run ``p`` [min]: twice :func:`runtime_s`, longer on each retry
    ``attempt`` = 1, 2, ... (a run stopped by it continues from its checkpoint on the next attempt)."""
    return attempt * math.ceil(2.0 * runtime_s(p, throughput) / 60)


def memory_mb(p: DEMParams, checkpoint_interval: float) -> int:
    """Memory of a run [MB] (:func:`rotdisp.dem.params.run_memory_bytes`)."""
    return math.ceil(run_memory_bytes(p, checkpoint_interval) / 1e6)


def options(p: DEMParams) -> str:
    """``rotdisp dem`` options that give the run ``p`` (every field, so the command says it all)."""
    out = []
    for f in dataclasses.fields(p):
        v = getattr(p, f.name)
        if v is not None:
            out.append(f"--{f.name.replace('_', '-')} {v!r}")
    return " ".join(out)


def analysis_options(a: AnalysisParams) -> str:
    """``rotdisp dem-analyse`` options that give the analysis ``a``."""
    return " ".join(
        f"--{f.name.replace('_', '-')} {getattr(a, f.name)!r}"
        for f in dataclasses.fields(a)
        if getattr(a, f.name) is not None
    )


def priority(p: DEMParams, throughput: float) -> int:
    """Scheduling priority of the run ``p``: its stepping time at ``throughput`` particle-steps per
    second, in whole minutes (at least 1), so that Snakemake starts the longest runs first and two
    long runs do not end up one after the other on one core while the other idles."""
    return max(1, round(particle_steps(p) / throughput / 60.0))


#: the sub-package whose modules are the DEM's code, and the roles of its modules
#: (:data:`rotdisp.kernelcache.MODULE_ROLES`)
_DEM = Path(__file__).resolve().parents[1] / "dem"


def run_code() -> str:
    """Stamp of the code a DEM run executes: every module of :mod:`rotdisp.dem` except its analysis
    (editing the analysis, plots or the sweep's settings reruns only the analyses), with the files
    of the base layer it uses (:func:`rotdisp.kernelcache.sources_stamp`)."""
    analysis = set(MODULE_ROLES["dem"]["analysis"])
    modules = [f"dem/{f.name}" for f in sorted(_DEM.glob("*.py")) if f.stem not in analysis]
    return sources_stamp(*modules, "io.py", "validation.py", "paper.py")


def analysis_code() -> str:
    """Stamp of the code of a DEM point's analysis (its modules, the point contract, geometry, io)."""
    return sources_stamp(
        *(f"dem/{m}.py" for m in MODULE_ROLES["dem"]["analysis"]), "points", "geometry.py", "io.py", "paper.py"
    )
