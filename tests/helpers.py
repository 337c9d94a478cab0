"""Helpers shared by the test files (imported as ``helpers``: pytest puts tests/ on sys.path).

The Snakemake calls of the workflow tests: every call runs ``python -m snakemake`` on this
repository's Snakefile in a temporary directory (so results/ of the repository is never touched).
"""

import contextlib
import os
import re
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
import xarray as xr
import yaml

REPO = Path(__file__).resolve().parents[1]
SNAKEFILE = REPO / "Snakefile"

#: the jobs' `rotdisp` command is the one installed beside this interpreter
ENV = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}

#: ``rotdisp dem`` options of a tiny drum: a few hundred spheres (R = 3 cm, L = 12 mm: 316), a quarter
#: of a second in all
TINY_DEM = "--radius 0.03 --length 0.012 --settle 0.1 --warmup 0.04 --duration 0.1 --dt-out 0.02".split()


#: valid inputs of a tiny Monte Carlo run (``rotdisp.montecarlo.MonteCarloParams``, ``simulate``), for the
#: tests that change one of them
MC_GOOD = dict(
    fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.0, particles=10, seed=1, t_end=1.0, dt_out=0.1
)


#: small bins of the flowing layer's coordinates for synthetic DEM point files (:func:`layer_variables`)
#: (w1_frac, w2_frac: the analysis's 20 bins of [0, 1], whose centres a landing table must have)
LAYER_COORDS = {
    "w1_frac": 20,
    "w2_frac": 20,
    "chord_frac": 2,
    "layer_depth": 4,
    "layer_threshold": 3,
    "layer_rest": 5,
    "cycle_hysteresis": 3,
}


def layer_variables(offset=0.0):
    """The flowing-layer variables a DEM point file must hold (``rotdisp.points.contract.LAYER_SCALARS``
    and ``LAYER_FIELDS``) with values ``offset`` + k (k their index, so a misplaced value shows), on
    the small coordinates :data:`LAYER_COORDS`: (data variables, coordinates) for ``xr.Dataset``."""
    from rotdisp.points.contract import LAYER_FIELDS, LAYER_SCALARS

    data = {v: ((), offset + k, {"units": u, "long_name": v}) for k, (v, u) in enumerate(LAYER_SCALARS.items())}
    for k, (v, (dims, u)) in enumerate(LAYER_FIELDS.items()):
        shape = tuple(LAYER_COORDS[d] for d in dims)
        data[v] = (
            dims,
            offset + k + np.arange(np.prod(shape), dtype=float).reshape(shape),
            {"units": u, "long_name": v},
        )
    coords = {
        d: (d, (np.arange(n) + 0.5) / (n if d.endswith("_frac") else 1), {"units": "1", "long_name": d})
        for d, n in LAYER_COORDS.items()
    }
    return data, coords


def snakemake(workdir, *args, config=None, prelude=None):
    """Run Snakemake on the repository's Snakefile in ``workdir``; returns the CompletedProcess.
    ``prelude``: Python code run first in Snakemake's own process (not in its jobs), e.g. a fake."""
    start = ["-m", "snakemake"] if prelude is None else ["-c", f"{prelude}\n{RUN_SNAKEMAKE}"]
    cmd = [sys.executable, *start, "--snakefile", str(SNAKEFILE), *args]
    if config is not None:
        path = Path(workdir) / "config_test.yaml"
        path.write_text(yaml.safe_dump(config))
        cmd += ["--configfile", str(path)]
    return subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=600, env=ENV)


#: what ``python -m snakemake`` runs, after a prelude (with sys.argv[0] its path, as -m has it)
RUN_SNAKEMAKE = "import runpy; runpy.run_module('snakemake', run_name='__main__', alter_sys=True)"


def job_counts(text):
    """The 'Job stats' table of a Snakemake run or dry-run, as {rule: count}."""
    block = text.split("Job stats:", 1)[1]
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", block, flags=re.M) if m[1] != "total"}


def run_sweep(workdir, config):
    """The workflow run to its end in ``workdir`` with ``config`` (asserted); returns ``workdir``."""
    out = snakemake(workdir, "-j2", config=config)
    assert out.returncode == 0, out.stderr[-4000:]
    return workdir


def load_cube(workdir):
    with xr.open_dataset(workdir / "results" / "rmsd.nc") as ds:
        return ds.load()


@contextlib.contextmanager
def serial_numba():
    """Numba's parallel loops on one thread while inside (the thread count before is restored)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def sweep_fixtures(config, name):
    """Module fixtures ``sweep`` (the workflow run to its end with ``config`` in a fresh directory)
    and ``rmsd`` (its cube); a test module binds them: ``sweep, rmsd = sweep_fixtures(TINY, "sweep")``."""

    @pytest.fixture(scope="module")
    def sweep(tmp_path_factory):
        return run_sweep(tmp_path_factory.mktemp(name), config)

    @pytest.fixture(scope="module")
    def rmsd(sweep):
        return load_cube(sweep)

    return sweep, rmsd


def dem_point_attrs(*, dt_out, fill, beta, length, **more):
    """The global attributes of a synthetic DEM point file (the point contract's): the model, provenance
    placeholders, the point, the lag interval and a paper-sized drum; ``more`` adds or replaces."""
    base = dict(model="dem", Conventions="CF-1.8", rotdisp_version="x", parameters="{}", dt_out=dt_out)
    return {**base, "fill": fill, "beta": beta, "length": length, "radius": 0.05, "rps": 1 / 12, **more}


#: the units a Monte Carlo cube must carry (what the paper's quantities are measured in; written here, not
#: read from the package, so that a changed unit in the package fails the tests)
MC_CUBE_UNITS = {
    **{"rmsd_mc": "m2", "mean_dz_mc": "m", "rmsd_se_mc": "m2", "mean_dz_se_mc": "m", "seed_mc": "1"},
    **{"tan_alpha": "1", "fill": "1", "beta": "degree", "gamma": "degree", "mixing": "1", "sigma": "1"},
    **{"t": "s", "tn": "1"},
}


def assert_units_and_long_names(ds, units=MC_CUBE_UNITS):
    """Each variable named in ``units`` (default: :data:`MC_CUBE_UNITS`) has that unit; every variable and
    coordinate has a long_name."""
    for name, unit in units.items():
        assert ds[name].attrs["units"] == unit, name
    for name in ds.variables:
        assert ds[name].attrs.get("long_name"), name


# ---------------------------------------------------------------- the Monte Carlo's statistical tests
#: the bound of a statistical comparison: Z standard errors per compared value (tests/test_mc_model.py)
Z = 5.0
#: particles of a statistical run (:func:`run_mc`)
MC_PARTICLES = 100_000
#: the paper's inclination and angle of repose [degree]
PAPER = dict(beta=7.5, gamma=28.0)
#: half a revolution at n = 1/12 rps [s]
TAU = 6.0


def run_mc(fill=0.5, mixing="perfect", sigma=0.0, seed=1, t_end=60.0, dt_out=0.25, particles=MC_PARTICLES, **kw):
    """``rotdisp.montecarlo.simulate`` at the paper's beta and gamma unless ``kw`` names them."""
    from rotdisp.montecarlo import simulate

    kw = {**PAPER, **kw}
    return simulate(fill, kw.pop("beta"), kw.pop("gamma"), mixing, sigma, particles, seed, t_end, dt_out, **kw)


def assert_within(estimate, se, exact, z=Z):
    """|estimate - exact| <= z se elementwise (where se > 0); reports the worst z-score."""
    estimate, se, exact = map(np.asarray, (estimate, se, exact))
    assert np.all(se > 0), "standard error must be positive where compared"
    score = np.abs(estimate - exact) / se
    assert score.max() <= z, f"max z-score {score.max():.2f} at index {score.argmax()}"


def perfect_table(n):
    """A landing table of Eq. 9 binned: 2 x at the bin centres in every row (the bin average of 2 x)."""
    from rotdisp.montecarlo import landing

    return np.tile(2.0 * landing.uniform_centres(n), (n, 1))


def diagonal_table(n):
    """A landing table with w2 in the bin of w1: density n on the diagonal."""
    return np.eye(n) * n


def write_table(path, density, x1=None, x2=None):
    """A landing-table file as the DEM analysis writes it: landing_density(w1_frac, w2_frac)."""
    from rotdisp.montecarlo import landing

    density = np.asarray(density, dtype=float)
    n1, n2 = density.shape
    x1 = landing.uniform_centres(n1) if x1 is None else x1
    x2 = landing.uniform_centres(n2) if x2 is None else x2
    ds = xr.Dataset(
        {"landing_density": (landing.DIMS, density, {"units": "1", "long_name": "density of w2/W given w1/W"})},
        coords={
            "w1_frac": ("w1_frac", x1, {"units": "1", "long_name": "w1 / W, bin centre"}),
            "w2_frac": ("w2_frac", x2, {"units": "1", "long_name": "w2 / W, bin centre"}),
        },
    )
    ds.to_netcdf(path)
    return str(path)


# ---------------------------------------------------------------- synthetic DEM point files
#: the Monte Carlo options of the calibration's tests (``rotdisp.sweep.calibrate``)
CAL_MC = dict(particles=2000, base_seed=9, radius=0.05, rps=1 / 12)
#: the lag interval [s] and the number of lags of :func:`dem_point` (lags 0 .. 6 s)
POINT_DT = 0.5
POINT_N_T = 13


def dem_point(rmsd, segments, *, beta=0.0, fill_measured=0.24, gamma=27.5, fill=0.26, length=0.012):
    """A DEM point file (the point contract) with the given RMSD and per-segment curves on
    :data:`POINT_N_T` lags of :data:`POINT_DT`, and the flowing layer's variables (:func:`layer_variables`)."""
    from rotdisp import cube

    layer, layer_coords = layer_variables()
    t = cube.time_grid(POINT_DT, POINT_N_T)
    z = np.zeros(POINT_N_T)
    ds = xr.Dataset(
        {
            "rmsd": ("t", rmsd, {"units": "m2", "long_name": "RMSD"}),
            "rmsd_se": ("t", z, {"units": "m2", "long_name": "se"}),
            "mean_dz": ("t", z, {"units": "m", "long_name": "mean"}),
            "mean_dz_se": ("t", z, {"units": "m", "long_name": "se"}),
            "rmsd_segment": (("segment", "t"), np.asarray(segments), {"units": "m2", "long_name": "per segment"}),
            "gamma": ((), gamma, {"units": "degree", "long_name": "gamma"}),
            "fill": ((), fill_measured, {"units": "1", "long_name": "fill"}),
            "axial_velocity": ((), 0.0, {"units": "m s-1", "long_name": "v"}),
            **layer,
        },
        coords={"t": ("t", t, {"units": "s", "long_name": "lag"}), **layer_coords},
        attrs=dem_point_attrs(
            dt_out=POINT_DT, fill=fill, beta=beta, length=length, segment=6.0, segments=len(segments), n_particles=878
        ),
    )
    assert cube.CONTRACTS["dem"].problems(ds) == []
    return ds


def unit_curve(**kw):
    """The unit-sigma Monte Carlo of the calibration (``rotdisp.sweep.calibrate.unit_params``) of a
    horizontal-drum :func:`dem_point` (``kw`` its options): ``(params, its run)``."""
    from rotdisp.montecarlo import simulate
    from rotdisp.sweep import calibrate

    point = dem_point(np.zeros(POINT_N_T), [np.zeros(POINT_N_T)] * 2, **kw)
    p = calibrate.unit_params(point, t_end=(POINT_N_T - 1) * POINT_DT, dt_out=POINT_DT, **CAL_MC)
    return p, simulate(**{**p.__dict__})
