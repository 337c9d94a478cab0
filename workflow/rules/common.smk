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
from rotdisp import cube as rcube
from rotdisp.kernelcache import sources_stamp
from rotdisp.montecarlo import MonteCarloParams
from rotdisp.montecarlo.kernel import N_CHUNKS
from rotdisp.montecarlo.theory import avalanche_rate
from rotdisp.dem import sweep as dem_sweep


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
POINTS = rcube.grid_points(config["grid"])  # canonical order: fill, beta, gamma, mixing, sigma


def mc_run_params(point):
    """Keyword arguments of rotdisp.montecarlo.simulate for one grid point."""
    return dict(
        rcube.canonical_point(point),
        particles=int(config["mc"]["particles"]),
        seed=rcube.point_seed(config["mc"]["base_seed"], point),
        t_end=float(config["time"]["t_end"]),
        dt_out=float(config["time"]["dt_out"]),
        radius=float(config["cylinder"]["radius"]),
        rps=float(config["cylinder"]["rps"]),
    )


def check_points(points):
    """Raise ValueError listing every grid point the model rejects (nothing has run yet)."""
    bad = []
    for point in points:
        try:
            MonteCarloParams(**mc_run_params(point))
        except ValueError as err:
            bad.append(f"  {rcube.point_label(point)}: {err}")
    if bad:
        raise ValueError(f"config: {len(bad)} of {len(points)} grid points are invalid:\n" + "\n".join(bad))


check_points(POINTS)

# ---------------------------------------------------------------- the grid as paths
# One file per grid point and model, named by its values as Snakemake's Paramspace names them:
# fill~0.26_beta~7.5_gamma~28.0_mixing~perfect_sigma~0.0 (rotdisp.cube.point_name).
PARAMSPACE = Paramspace(pd.DataFrame(POINTS, columns=list(rcube.MC_DIMS)), filename_params="*")
assert [rcube.point_name(p) for p in POINTS] == list(PARAMSPACE.instance_patterns)

wildcard_constraints:
    fill=r"[0-9.e+-]+",
    beta=r"[0-9.e+-]+",
    gamma=r"[0-9.e+-]+",
    sigma=r"[0-9.e+-]+",
    length=r"[0-9.e+-]+",
    mixing=r"perfect|none",


# Monte Carlo jobs: one per (fill, mixing, sigma) slice, writing the point files of its beta x gamma
# values (a process start costs ~2 s, a run of the default sweep ~0.1 s).
AXIS = {d: sorted({p[d] for p in POINTS}) for d in rcube.MC_DIMS}
MC_POINT_FILE = "results/points/mc/fill~{fill}_beta~{beta}_gamma~{gamma}_mixing~{mixing}_sigma~{sigma}.nc"
DEM_TRAJ = "results/dem/fill~{fill}_beta~{beta}_length~{length}.nc"
DEM_POINT_FILE = "results/points/dem/fill~{fill}_beta~{beta}_length~{length}.nc"
CAL_FILE = "results/points/cal/fill~{fill}_length~{length}.nc"
MATCHED_FILE = "results/points/mc_matched/fill~{fill}_beta~{beta}_mixing~{mixing}_length~{length}.nc"
# a change to the code a Monte Carlo job runs reruns it (params trigger), not only a version bump
MC_CODE = sources_stamp("montecarlo", "geometry.py", "io.py", "validation.py")


def slice_files():
    """The Monte Carlo point files of one slice, as an output pattern with the slice's wildcards."""
    return expand(MC_POINT_FILE.replace("{fill}", "{{fill}}").replace("{mixing}", "{{mixing}}")
                  .replace("{sigma}", "{{sigma}}"), beta=AXIS["beta"], gamma=AXIS["gamma"])


def point_files(model):
    """Every point file of ``model`` (the DEM brings its calibration and matched Monte Carlo)."""
    if model == "mc":
        return [MC_POINT_FILE.format(**p) for p in POINTS]
    if model == "dem":
        return ([DEM_POINT_FILE.format(**p) for p in DEM_POINTS]
                + [CAL_FILE.format(**p) for p in rcube.grid_points(DEM_CAL_GRID, rcube.MODEL_DIMS["cal"])]
                + [MATCHED_FILE.format(**p, mixing=m) for p in DEM_POINTS for m in ("none", "perfect")])
    raise ValueError(f"models: {model!r} has no rules")


def mc_slice_runs(wildcards, output):
    """simulate() keyword arguments for each output file of a slice job, in the outputs' order."""
    return [mc_run_params(rcube.point_from_name(Path(f).stem)) for f in output]


def mc_slice_cost():
    """Avalanches of one slice (beta x gamma points, N particles, the longest t_end) at the fuller
    fill: the work that sets its memory and run time."""
    t_end, n = float(config["time"]["t_end"]), int(config["mc"]["particles"])
    rate = max(avalanche_rate(f, config["cylinder"]["radius"], config["cylinder"]["rps"]) for f in AXIS["fill"])
    return len(AXIS["beta"]) * len(AXIS["gamma"]) * n * (1.0 + rate * t_end)


N_TIMES = MonteCarloParams(**mc_run_params(POINTS[0])).n_times  # output times of every Monte Carlo run


def mc_mem_mb(wildcards):
    """Memory of one Monte Carlo job [MB]: interpreter and libraries plus twice the kernel's
    per-chunk sums (N_CHUNKS x output times x 5 float64) and the particles' state."""
    return 400 + math.ceil((2 * N_CHUNKS * N_TIMES * 5 * 8 + 64 * int(config["mc"]["particles"])) / 1e6)


def mc_runtime_min(wildcards):
    """Time limit of one slice job [min]: 20x the avalanches at 30 ns each, plus 2 min of start-up."""
    return 2 + math.ceil(20 * 30e-9 * mc_slice_cost() / 60)


def cube_mem_mb(wildcards, input):
    """Memory of the cube job [MB]: interpreter share plus three copies of 5 variables per point."""
    return 400 + math.ceil(3 * 5 * 8 * len(input) * N_TIMES / 1e6)


# ---------------------------------------------------------------- the DEM (rotdisp.dem.sweep)
# Its points are fill x beta x length of dem.grid plus the horizontal drum (beta = 0) for every
# (fill, L); every bad point (or key) is listed before any job runs.
DEM = config.get("dem", {})
DT_OUT = float(config["time"]["dt_out"])
if "dem" in MODELS:
    _bad = dem_sweep.check_points(DEM, DT_OUT)
    if _bad:
        raise ValueError(f"config: {len(_bad)} problem(s) in the dem block:\n" + "\n".join(f"  {b}" for b in _bad))
    DEM_POINTS = dem_sweep.points(DEM)
    DEM_ANALYSIS = dem_sweep.analysis_params(DEM, DT_OUT)
    DEM_CAL_GRID = {"fill": DEM["grid"]["fill"], "length": DEM["grid"]["length"]}
else:
    DEM_POINTS = []
# the settings of the calibration's and the matched Monte Carlo runs
MATCHED_SETTINGS = dict(particles=int(config["mc"]["particles"]), base_seed=int(config["mc"]["base_seed"]),
                        radius=float(config["cylinder"]["radius"]), rps=float(config["cylinder"]["rps"]))
# the code a DEM run executes (not its analysis, plots or sweep settings: editing those reruns only
# the analyses), and the code of an analysis
DEM_ANALYSIS_MODULES = ("analysis", "analysis_cli", "rmsd", "surface", "plots", "sweep")
DEM_RUN_CODE = sources_stamp(*(f"dem/{f.name}" for f in sorted(Path(rotdisp.__file__).parent.joinpath("dem").glob("*.py"))
                               if f.stem not in DEM_ANALYSIS_MODULES), "io.py", "validation.py")
DEM_ANALYSIS_CODE = sources_stamp(*(f"dem/{m}.py" for m in DEM_ANALYSIS_MODULES if m != "sweep"), "cube", "geometry.py",
                                  "io.py")


def dem_run_params(wildcards):
    """The DEMParams of a DEM job, from its wildcards."""
    point = rcube.canonical_point({d: float(getattr(wildcards, d)) for d in rcube.MODEL_DIMS["dem"]})
    return dem_sweep.run_params(DEM, point, DT_OUT)


def dem_runtime_min(wildcards, attempt):
    """Time limit of a DEM job [min]: twice its particle-steps at dem.throughput, longer on each retry
    (a run stopped by it continues from its checkpoint on the next attempt)."""
    return attempt * math.ceil(2.0 * dem_sweep.runtime_s(dem_run_params(wildcards), float(DEM["throughput"])) / 60)


def dem_mem_mb(wildcards):
    return dem_sweep.memory_mb(dem_run_params(wildcards), float(DEM["checkpoint_interval"]))


# ---------------------------------------------------------------- figures
def sel_available(dims):
    """True when every (dim, value) of ``dims`` is on the grid."""
    grid = {d: [rcube.canonical_value(d, v) for v in config["grid"][d]] for d in rcube.MC_DIMS}
    return all(rcube.canonical_value(d, v) in grid[d] for d, v in dims.items())


FIG = config["figures"]
PAPER = {"beta": FIG["beta"], "gamma": FIG["gamma"]}
# figure name -> the grid values it needs; a figure whose values are not on the grid is skipped
FIGURE_NEEDS = {
    "rmsd_mc_perfect": dict(PAPER, mixing="perfect", sigma=0.0),
    "rmsd_mc_collisional": dict(PAPER, mixing="perfect", sigma=FIG["sigma_collisional"]),
    "rmsd_mc_nomix": dict(PAPER, mixing="none", sigma=0.0),
    "collapse": {"sigma": 0.0},
}
FIGURES = [name for name, needs in FIGURE_NEEDS.items() if "mc" in MODELS and sel_available(needs)]
for _name in sorted(set(FIGURE_NEEDS) - set(FIGURES)):
    print(f"note: figure {_name} skipped: it needs {FIGURE_NEEDS[_name]} on the grid (see figures: in the config)",
          file=sys.stderr)
FIGURE_CODE = sources_stamp("cube", "dem/plots.py")

# DEM figures (rotdisp.cube.dem_figures): name -> (named inputs, keyword arguments)
DEM_FIGURES = {}
if "dem" in MODELS:
    _cube = {"cube": "results/rmsd.nc"}
    _betas = sorted({float(b) for b in DEM["grid"]["beta"]})
    _beta = float(FIG["beta"]) if float(FIG["beta"]) in _betas else _betas[-1]
    _fills = sorted({float(f) for f in DEM["grid"]["fill"]})
    _lengths = sorted({float(v) for v in DEM["grid"]["length"]})
    _at_beta = [p for p in DEM_POINTS if p["beta"] == _beta]
    DEM_FIGURES = {
        "rmsd_dem_vs_mc": (_cube, {"beta": _beta}),
        "rmsd_dem_vs_nomix": (_cube, {"beta": _beta, "fill": 0.5 if 0.5 in _fills else _fills[-1]}),
        "sigma_calibration": (_cube, {}),
        "axial_velocity": (_cube, {}),
        "displacement_map": ({"points": [DEM_POINT_FILE.format(**p) for p in _at_beta]}, {"beta": _beta}),
        # Fig. 6: the fullest drum at the figures' inclination, L the longest
        "snapshot": ({"trajectory": DEM_TRAJ.format(fill=_fills[-1], beta=_beta, length=_lengths[-1])}, {}),
    }
    if len(_lengths) >= 2:
        DEM_FIGURES["length_independence"] = (_cube, {"beta": _beta})


def figure_files():
    return [f"results/figures/{name}.png" for name in FIGURES + list(DEM_FIGURES)]
