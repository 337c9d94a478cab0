# Shared by all rule files. The config is validated here, at parse time, before any job runs,
# and the grid, the per-point parameters and the short job functions that the rules call live here.
# The science lives in the rotdisp package; these helpers only hand it plain values and write logs.

import json
import math
import sys
import threading
import time
import traceback
from contextlib import contextmanager

import pandas as pd
from snakemake.utils import Paramspace, validate

import rotdisp
from rotdisp import cube as rcube
from rotdisp.montecarlo import MonteCarloParams
from rotdisp.montecarlo.kernel import N_CHUNKS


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
            except ValueError:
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
# One file per grid point and model, named by its values: fill~0.26_beta~7.5_gamma~28.0_...
PARAMSPACE = Paramspace(pd.DataFrame(POINTS, columns=list(rcube.GRID_DIMS)), filename_params="*")
POINT = PARAMSPACE.wildcard_pattern

wildcard_constraints:
    fill=r"[0-9.e+-]+",
    beta=r"[0-9.e+-]+",
    gamma=r"[0-9.e+-]+",
    sigma=r"[0-9.e+-]+",
    mixing=r"perfect|none",


# model -> its grid points and the axes they span. A model run on part of the grid, or on fewer
# axes (the DEM has no mixing or sigma), adds its own entries in its rule file.
MODEL_POINTS = {"mc": POINTS}
MODEL_DIMS = {"mc": rcube.GRID_DIMS}


def point_name(point):
    """File stem of a grid point, as Paramspace writes it: fill~0.26_beta~7.5_gamma~28.0_..."""
    return "_".join(f"{d}~{v}" for d, v in point.items())


assert [point_name(p) for p in POINTS] == list(PARAMSPACE.instance_patterns)


def point_files(model):
    """The per-point output files of ``model``, in the order of MODEL_POINTS[model]."""
    return [f"results/points/{model}/{point_name(p)}.nc" for p in MODEL_POINTS[model]]


def cube_inputs(wildcards):
    """Named inputs of the cube job: one list of point files per model."""
    return {model: point_files(model) for model in MODELS}


def point_of(wildcards):
    """The grid point of a job, from its wildcards (exact floats, see rotdisp.cube.canonical_point)."""
    return rcube.canonical_point(PARAMSPACE.instance(wildcards))


N_TIMES = MonteCarloParams(**mc_run_params(POINTS[0])).n_times


def mc_mem_mb(wildcards):
    """Memory of one Monte Carlo job [MB]: interpreter share plus twice the kernel's per-chunk sums
    (N_CHUNKS x output times x 5 float64: four power sums and the avalanche count)."""
    return 100 + math.ceil(2 * N_CHUNKS * N_TIMES * 5 * 8 / 1e6)


def cube_mem_mb(wildcards, input):
    """Memory of the cube job [MB]: interpreter share plus three copies of 5 variables per point."""
    return 200 + math.ceil(3 * 5 * 8 * len(input) * N_TIMES / 1e6)


# ---------------------------------------------------------------- figures
def sel_available(dims):
    """True when every (dim, value) of ``dims`` is on the grid."""
    grid = {d: [rcube.canonical_value(d, v) for v in config["grid"][d]] for d in rcube.GRID_DIMS}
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


def figure_files():
    return [f"results/figures/{name}.png" for name in FIGURES]


# ---------------------------------------------------------------- job functions
# Jobs are short `run:` blocks calling one of these. With the workflow profile
# (profiles/default: force-use-threads) they run as threads of the Snakemake process: no
# interpreter start-up, no re-import of numba/xarray and no JIT-cache load per job.
_FIGURE_LOCK = threading.Lock()  # matplotlib is not thread-safe; figures are drawn one at a time
# netCDF4/HDF5 is not thread-safe either (concurrent writes of two files crashed a -j2 sweep):
# every NetCDF read and write of a job holds this lock; the simulations themselves run in parallel
_NETCDF_LOCK = threading.Lock()


@contextmanager
def job_log(path):
    """Write a job's notes, timing and any traceback to its log file (per job, thread-safe)."""
    start = time.perf_counter()
    with open(path, "w") as fh:
        def note(text):
            fh.write(f"[{time.perf_counter() - start:8.3f} s] {text}\n")
            fh.flush()

        try:
            yield note
        except BaseException:
            fh.write(traceback.format_exc())
            raise
        note("done")


def mc_command(mc, output):
    """The `rotdisp mc` command line that reproduces a run outside the workflow."""
    opts = " ".join(f"--{k.replace('_', '-')} {v!r}" if not isinstance(v, str) else f"--{k} {v}"
                    for k, v in mc.items())
    return f"rotdisp mc {opts} -o {output}"


def run_mc_point(mc, output, log, threads):
    """One Monte Carlo run: simulate at the job's grid point and write its NetCDF file atomically."""
    import numba

    from rotdisp.io import write_netcdf
    from rotdisp.montecarlo import simulate

    with job_log(log) as note:
        note(f"same as: {mc_command(mc, output)}")
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
        ds = simulate(**mc)
        note(f"simulated {mc['particles']} particles, {ds.sizes['t']} output times")
        with _NETCDF_LOCK:
            write_netcdf(ds, output)


def run_cube(inputs, output, log):
    """Gather every model's point files into the results cube and write it atomically."""
    from rotdisp.io import provenance, write_netcdf

    with job_log(log) as note, _NETCDF_LOCK:
        parts = {}
        for model in MODELS:
            files = list(getattr(inputs, model))
            points = MODEL_POINTS[model]
            runs = ((p, rcube.open_run(f)) for p, f in zip(points, files))
            parts[model] = rcube.gather(runs, model, dims=MODEL_DIMS[model])
            note(f"{model}: gathered {len(files)} points")
        attrs = provenance(
            None,
            title="rotdisp sweep: axial dispersion in inclined rotating cylinders",
            config=json.dumps(config, sort_keys=True),
            radius=float(config["cylinder"]["radius"]),
            rps=float(config["cylinder"]["rps"]),
            # each model's settings (mc: particles, base_seed) as <key>_<model>
            **{f"{k}_{m}": v for m in MODELS for k, v in config[m].items()
               if isinstance(v, (int, float, str)) and not isinstance(v, bool)},
        )
        write_netcdf(rcube.combine(parts, attrs), output)


def run_figure(name, cube_file, output, log, conditions):
    """Draw figure ``name`` (rotdisp.figures.FIGURES) from the cube and save it atomically."""
    import xarray as xr

    from rotdisp.cube import figures

    with job_log(log) as note, _FIGURE_LOCK:
        with _NETCDF_LOCK, xr.open_dataset(cube_file) as ds:
            cube = ds.load()
        fig = figures.FIGURES[name](cube, **conditions)
        figures.save(fig, output)
        note(f"{name}: {len(fig.axes)} panels")
