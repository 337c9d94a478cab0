# Shared by all rule files. The config is validated here, at parse time, before any job runs; the
# grid, the per-point parameters and short get_* helpers live here. Every job runs in its own
# process (a thin script under workflow/scripts/ calling one rotdisp function); the science lives
# in the rotdisp package.

import json
import math
import sys
from pathlib import Path

import pandas as pd
from snakemake.utils import Paramspace, validate

import rotdisp
from rotdisp import cube as rcube
from rotdisp.kernelcache import sources_stamp
from rotdisp.montecarlo import MonteCarloParams
from rotdisp.montecarlo.kernel import N_CHUNKS
from rotdisp.montecarlo.theory import avalanche_rate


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
SLICE_DIMS = ("fill", "mixing", "sigma")
AXIS = {d: sorted({p[d] for p in POINTS}) for d in rcube.MC_DIMS}
MC_POINT_FILE = "results/points/mc/fill~{fill}_beta~{beta}_gamma~{gamma}_mixing~{mixing}_sigma~{sigma}.nc"
# a change to the code a Monte Carlo job runs reruns it (params trigger), not only a version bump
MC_CODE = sources_stamp("montecarlo", "geometry.py", "io.py", "validation.py")


def slice_files():
    """The Monte Carlo point files of one slice, as an output pattern with the slice's wildcards."""
    return expand(MC_POINT_FILE.replace("{fill}", "{{fill}}").replace("{mixing}", "{{mixing}}")
                  .replace("{sigma}", "{{sigma}}"), beta=AXIS["beta"], gamma=AXIS["gamma"])


def point_files(model):
    """Every point file of ``model``."""
    if model == "mc":
        return [MC_POINT_FILE.format(**p) for p in POINTS]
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


def mc_mem_mb(wildcards):
    """Memory of one Monte Carlo job [MB]: interpreter and libraries plus twice the kernel's
    per-chunk sums (N_CHUNKS x output times x 5 float64) and the particles' state."""
    n_times = MonteCarloParams(**mc_run_params(POINTS[0])).n_times
    return 400 + math.ceil((2 * N_CHUNKS * n_times * 5 * 8 + 64 * int(config["mc"]["particles"])) / 1e6)


def mc_runtime_min(wildcards):
    """Time limit of one slice job [min]: 20x the avalanches at 30 ns each, plus 2 min of start-up."""
    return 2 + math.ceil(20 * 30e-9 * mc_slice_cost() / 60)


def cube_mem_mb(wildcards, input):
    """Memory of the cube job [MB]: interpreter share plus three copies of 5 variables per point."""
    n_times = MonteCarloParams(**mc_run_params(POINTS[0])).n_times
    return 400 + math.ceil(3 * 5 * 8 * len(input) * n_times / 1e6)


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
FIGURE_CODE = sources_stamp("cube")


def figure_files():
    return [f"results/figures/{name}.png" for name in FIGURES]
