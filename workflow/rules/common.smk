# Shared by all rule files. The config is validated here, at parse time, before any job runs; the
# grid, the per-point parameters and short get_* helpers live here. Every job runs in its own
# process (a thin script under workflow/scripts/ calling one rotdisp function); the science lives
# in the rotdisp package.

import json
import math
import sys
import time
from pathlib import Path

import pandas as pd
from snakemake.utils import Paramspace, validate

import rotdisp
from rotdisp import io as rio
from rotdisp.cube import registry
from rotdisp.kernelcache import sources_stamp
from rotdisp.points import grid as rgrid
from rotdisp.sweep import dem as dem_sweep
from rotdisp.sweep import mc as mc_sweep


# ---------------------------------------------------------------- config validation
def numbers_from_text(value):
    """Numeric text back to numbers: `--config 'grid={beta: [7.5]}'` reaches the workflow as text
    (Snakemake reads nested --config values with YAML's BaseLoader)."""
    if isinstance(value, dict):
        return {k: numbers_from_text(v) for k, v in value.items()}
    if isinstance(value, list):
        return [numbers_from_text(v) for v in value]
    if isinstance(value, str):
        for kind in (int, float):
            try:
                number = kind(value)
            except (ValueError, OverflowError):
                continue
            if math.isfinite(number):
                return number
    return value


# A second Snakemake in this directory is refused by Snakemake ("Directory cannot be locked"), which does
# not say whose lock it is: say when it was taken (not in the jobs of a cluster run, which run beside it).
LOCK_FILES = sorted(Path(".snakemake", "locks").glob("*.lock"))
if LOCK_FILES and not workflow.remote_exec:
    print(f"note: .snakemake/locks/ holds locks taken at {time.ctime(min(f.stat().st_mtime for f in LOCK_FILES))}: "
          "another Snakemake is running in this directory (wait for it to end), or one was killed (then run "
          "`snakemake --unlock` once)", file=sys.stderr)

config.update(numbers_from_text(config))
validate(config, "../schemas/config.schema.yaml")

MODELS = list(config["models"])
ROTDISP_VERSION = rotdisp.__version__
POINTS = rgrid.grid_points(config["grid"])  # canonical order: fill, beta, gamma, mixing, sigma
# the Monte Carlo's settings, shared by every point (rotdisp.sweep.mc)
MC = mc_sweep.MonteCarloSweep(
    particles=int(config["mc"]["particles"]), base_seed=int(config["mc"]["base_seed"]),
    t_end=float(config["time"]["t_end"]), dt_out=float(config["time"]["dt_out"]),
    radius=float(config["cylinder"]["radius"]), rps=float(config["cylinder"]["rps"]),
)
# the residence times of the kilns, at every Monte Carlo point (rotdisp.sweep.mc.ResidenceSweep)
KILN = mc_sweep.ResidenceSweep(
    lengths=tuple(config["kiln"]["lengths"]), particles=int(config["kiln"]["particles"]),
    theta_max=float(config["kiln"]["theta_max"]), theta_bins=int(config["kiln"]["theta_bins"]),
)
_bad = MC.check_points(POINTS)
_bad = _bad or KILN.check_points(MC, POINTS)
if _bad:
    raise ValueError(f"config: {len(_bad)} of {len(POINTS)} grid points are invalid:\n"
                     + "\n".join(f"  {b}" for b in _bad))

# ---------------------------------------------------------------- the grid as paths
# One file per grid point and model, named by its values as Snakemake's Paramspace names them:
# fill~0.26_beta~7.5_gamma~28.0_mixing~perfect_sigma~0.0 (rotdisp.points.grid.point_name).
PARAMSPACE = Paramspace(pd.DataFrame(POINTS, columns=list(rgrid.MC_DIMS)), filename_params="*")
assert [rgrid.point_name(p) for p in POINTS] == list(PARAMSPACE.instance_patterns)

wildcard_constraints:
    fill=r"[0-9.e+-]+",
    beta=r"[0-9.e+-]+",
    gamma=r"[0-9.e+-]+",
    sigma=r"[0-9.e+-]+",
    length=r"[0-9.e+-]+",
    rougheners=r"[0-9.e+-]+",
    mixing=r"perfect|none",


# Monte Carlo jobs: one per slice (one value of each of mc_sweep.SLICE_DIMS), writing the point files
# of the other axes' values (rotdisp.sweep.mc).
AXIS = {d: sorted({p[d] for p in POINTS}) for d in rgrid.MC_DIMS}
SLICE_NAME = "_".join(f"{d}~{{{d}}}" for d in mc_sweep.SLICE_DIMS)  # a slice job's log and benchmark
MC_POINT_FILE = "results/points/mc/fill~{fill}_beta~{beta}_gamma~{gamma}_mixing~{mixing}_sigma~{sigma}.nc"
RTD_POINT_FILE = "results/points/rtd/fill~{fill}_beta~{beta}_gamma~{gamma}_mixing~{mixing}_sigma~{sigma}.nc"
# The DEM's points, and those derived from them, are named with the wall (_rougheners~N) where
# dem.grid sweeps it (rotdisp.points.grid.OPTIONAL_DIMS), else as before.
WALL = "".join(f"_{d}~{{{d}}}" for d in rgrid.WALL_DIMS if d in config.get("dem", {}).get("grid", {}))
DEM_STEM = f"fill~{{fill}}_beta~{{beta}}_length~{{length}}{WALL}"  # a DEM point, its logs and benchmarks
CAL_STEM = f"fill~{{fill}}_length~{{length}}{WALL}"
MATCHED_STEM = f"fill~{{fill}}_beta~{{beta}}_mixing~{{mixing}}_length~{{length}}{WALL}"
DEM_TRAJ = f"results/dem/{DEM_STEM}.nc"
DEM_POINT_FILE = f"results/points/dem/{DEM_STEM}.nc"
CAL_FILE = f"results/points/cal/{CAL_STEM}.nc"
MATCHED_FILE = f"results/points/mc_matched/{MATCHED_STEM}.nc"
MEASURED_FILE = f"results/points/mc_measured/{DEM_STEM}.nc"
P_FIT_FILE = f"results/points/p_fit/{DEM_STEM}.nc"
MEASURED_RTD_FILE = f"results/points/rtd_measured/{DEM_STEM}.nc"
CUBE_FILE = "results/rmsd.nc"
# a change to the code a Monte Carlo job runs reruns it (params trigger), not only a version bump;
# the same for the calibration and the matched Monte Carlo
MC_CODE = mc_sweep.run_code()
CALIBRATE_CODE = mc_sweep.calibration_code()


def slice_files(pattern=MC_POINT_FILE):
    """The Monte Carlo point files (or residence-time files, ``RTD_POINT_FILE``) of one slice, as an
    output pattern with the slice's wildcards."""
    for d in mc_sweep.SLICE_DIMS:
        pattern = pattern.replace(f"{{{d}}}", f"{{{{{d}}}}}")
    return expand(pattern, **{d: AXIS[d] for d in mc_sweep.SPAN_DIMS})


def point_files(model):
    """Every point file of ``model`` (the DEM brings its calibration and matched Monte Carlo)."""
    if model == "mc":
        return [f.format(**p) for f in (MC_POINT_FILE, RTD_POINT_FILE) for p in POINTS]
    if model == "dem":
        return ([DEM_POINT_FILE.format(**p) for p in DEM_POINTS]
                + [CAL_FILE.format(**p) for p in rgrid.grid_points(DEM_CAL_GRID, dem_sweep.dims(DEM, "cal"))]
                + [MATCHED_FILE.format(**p, mixing=m) for p in DEM_POINTS for m in ("none", "perfect")]
                + [f.format(**p) for p in DEM_POINTS for f in (MEASURED_FILE, P_FIT_FILE) if DEM_MEASURED]
                # the kilns' residence times where the drum is inclined (the horizontal one has no transport)
                + [MEASURED_RTD_FILE.format(**p) for p in DEM_POINTS
                   if DEM_MEASURED and float(p["beta"]) != dem_sweep.HORIZONTAL])
    raise ValueError(f"models: {model!r} has no rules")


def mc_slice_runs(wildcards, output):
    """simulate() keyword arguments for each point file of a slice job, in the outputs' order."""
    return [MC.run_params(rgrid.point_from_name(Path(f).stem)) for f in output.points]


def rtd_slice_runs(wildcards, output):
    """ResidenceParams keyword arguments for each residence-time file of a slice job, in order."""
    return [KILN.run_params(MC, rgrid.point_from_name(Path(f).stem)) for f in output.rtd]


N_TIMES = MC.n_times(POINTS[0])  # output times of every Monte Carlo run


def mc_mem_mb(wildcards):
    """A slice job runs the RMSD runs, then the residence times: the larger of the two."""
    return max(MC.memory_mb(N_TIMES), KILN.memory_mb())


def mc_runtime_min(wildcards):
    """A slice job runs both: the sum of the two time limits."""
    return MC.runtime_min(AXIS) + KILN.runtime_min(MC, AXIS)


def rtd_mem_mb(wildcards):
    """The residence times of one DEM point's measured Monte Carlo (rule mc_measured_rtd)."""
    return KILN.memory_mb()


def cube_mem_mb(wildcards, input):
    return mc_sweep.cube_memory_mb(len(input), N_TIMES)


# Snakemake copies every existing update() output to .snakemake/backups/ before its job runs (and
# copies it back if the job fails); on a full disk that copy ends in a traceback. The rules with
# update() outputs declare the copies' size as the resource backup_mb, whose function (evaluated
# just before the job starts, and in a dry-run) checks that they fit: else one line naming the
# files, before anything is copied, and the old files stay. (The new files' own writes are the
# atomic writer's: one line in the job's log, the old file kept.)
BACKUPS = Path(".snakemake", "backups")


def backup_mb(rule, paths):
    purpose = f"back up the update() outputs of job {rule} before it runs"
    return math.ceil(rio.check_room_for_copies(paths, BACKUPS, purpose) / 1e6)


def slice_backup_mb(wildcards):
    files = [*slice_files(), *slice_files(RTD_POINT_FILE)]
    return backup_mb("mc_slice", [f.format(**dict(wildcards.items())) for f in files])


def cube_backup_mb(wildcards):
    return backup_mb("cube", [CUBE_FILE])


# ---------------------------------------------------------------- the DEM (rotdisp.sweep.dem)
# Its points are fill x beta x length [x rougheners] of dem.grid plus the horizontal drum (beta = 0)
# for every (fill, L[, rougheners]); every bad point (or key) is listed before any job runs.
DEM = config.get("dem", {})
DT_OUT = float(config["time"]["dt_out"])
if "dem" in MODELS:
    _bad = dem_sweep.check_points(DEM, DT_OUT, cylinder=config["cylinder"])
    if _bad:
        raise ValueError(f"config: {len(_bad)} problem(s) in the dem block:\n" + "\n".join(f"  {b}" for b in _bad))
    DEM_POINTS = dem_sweep.points(DEM)
    DEM_ANALYSIS = dem_sweep.analysis_params(DEM, DT_OUT)
    DEM_CAL_GRID = dem_sweep.calibration_grid(DEM)
else:
    DEM_POINTS = []
# the Monte Carlo with each DEM point's measured avalanche, and the fit of p (rotdisp.sweep.calibrate)
DEM_MEASURED = bool(DEM.get("measured", True))
# the settings of the calibration's and the matched Monte Carlo runs
MATCHED_SETTINGS = dict(particles=int(config["mc"]["particles"]), base_seed=int(config["mc"]["base_seed"]),
                        radius=float(config["cylinder"]["radius"]), rps=float(config["cylinder"]["rps"]))
# the settings of the measured Monte Carlo's residence times in the kilns (the kiln block)
MEASURED_RTD_SETTINGS = dict(
    lengths=[float(x) for x in config["kiln"]["lengths"]], particles=int(config["kiln"]["particles"]),
    theta_max=float(config["kiln"]["theta_max"]), theta_bins=int(config["kiln"]["theta_bins"]),
    base_seed=int(config["mc"]["base_seed"]), radius=float(config["cylinder"]["radius"]),
    rps=float(config["cylinder"]["rps"]),
)
# the code a DEM run executes (not its analysis: editing that reruns only the analyses), and the
# code of an analysis
DEM_RUN_CODE = dem_sweep.run_code()
DEM_ANALYSIS_CODE = dem_sweep.analysis_code()


def dem_run_params(wildcards):
    """The DEMParams of a DEM job, from its wildcards."""
    point = rgrid.canonical_point({d: float(getattr(wildcards, d)) for d in dem_sweep.dims(DEM)})
    return dem_sweep.run_params(DEM, point, DT_OUT, cylinder=config["cylinder"])


def dem_runtime_min(wildcards, attempt):
    return dem_sweep.time_limit_min(dem_run_params(wildcards), float(DEM["throughput"]), attempt)


def dem_mem_mb(wildcards):
    return dem_sweep.memory_mb(dem_run_params(wildcards), float(DEM["checkpoint_interval"]))


def dem_priority(wildcards):
    """The longest DEM runs start first (rotdisp.sweep.dem.priority)."""
    return dem_sweep.priority(dem_run_params(wildcards), float(DEM["throughput"]))


# ---------------------------------------------------------------- figures
# which figures, at which conditions, from which points: rotdisp.cube.registry.plan; a Monte Carlo
# figure whose values are not on the grid is skipped with a note
FIGURE_JOBS, _notes = registry.plan(MODELS, config["grid"], config["figures"], DEM_POINTS)
for _note in _notes:
    print(f"note: {_note}", file=sys.stderr)
FIGURE_CODE = sources_stamp("cube", "points", "dem/plots.py", "dem/rmsd.py", "io.py", "paper.py")


def figure_inputs():
    """Every figure's input files, named ``cube`` or ``<figure>.<kind>`` (registry.draw_all)."""
    out = {}
    for job in FIGURE_JOBS:
        for kind, value in job.inputs.items():
            if kind == "cube":
                out["cube"] = CUBE_FILE
            elif kind == "points":
                out[f"{job.name}.{kind}"] = [DEM_POINT_FILE.format(**p) for p in value]
            else:
                out[f"{job.name}.{kind}"] = DEM_TRAJ.format(**value)
    return out


def figure_outputs():
    """Every figure's PNG, named by the figure, flagged for the report with its caption."""
    return {
        job.name: report(f"results/figures/{job.name}.png", caption=f"../report/{job.caption}.rst",
                         category=job.spec.category, labels={"figure": job.spec.label})
        for job in FIGURE_JOBS
    }


def figure_files():
    return [f"results/figures/{job.name}.png" for job in FIGURE_JOBS]
