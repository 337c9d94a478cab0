"""The Snakemake workflow: dry-run of the default DAG, lint, config validation, and a tiny sweep end to end.

Every Snakemake call runs ``python -m snakemake`` on this repository's Snakefile in a temporary
directory (so results/ of the repository is never touched), with the tests' own tiny config: the
default grid (96 points in 2 slice jobs, one per sigma) with N = 2000 particles and 12 s
of output every 0.12 s. Every job is its own process.
"""

import hashlib
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
import yaml
from helpers import REPO, assert_units_and_long_names, job_counts, snakemake, sweep_fixtures

from rotdisp import cube
from rotdisp.montecarlo import kiln, simulate
from rotdisp.montecarlo.rtd import residence

pytestmark = pytest.mark.workflow
TINY = {
    "models": ["mc"],
    "grid": {
        "fill": [0.26, 0.5],
        "beta": [2.5, 5.0, 7.5, 10.0],
        "gamma": [24.0, 28.0, 32.0],
        "mixing": ["perfect", "none"],
        "sigma": [0.0, 0.055],
    },
    "cylinder": {"radius": 0.05, "rps": 1.0 / 12.0},
    "time": {"t_end": 12.0, "dt_out": 0.12},
    "mc": {"particles": 2000, "base_seed": 11},
    "kiln": {"lengths": [0.2, 0.5], "particles": 200, "theta_max": 3.0, "theta_bins": 300},
    "figures": {"beta": 7.5, "gamma": 28.0, "sigma_collisional": 0.055},
}
N_POINTS = 2 * 4 * 3 * 2 * 2
N_SLICES = 2  # one per sigma (rotdisp.sweep.mc.SLICE_DIMS)
FIGURES = ("rmsd_mc_perfect", "rmsd_mc_collisional", "rmsd_mc_nomix", "collapse", "rtd", "peclet", "dispersion_share")


def with_changes(**sections):
    cfg = yaml.safe_load(yaml.safe_dump(TINY))
    for key, value in sections.items():
        if isinstance(value, dict):
            cfg[key].update(value)
        else:
            cfg[key] = value
    return cfg


# ---------------------------------------------------------------- default DAG and lint
def test_dry_run_of_the_default_config_plans_every_grid_point(tmp_path):
    out = snakemake(tmp_path, "-n", "--configfile", str(REPO / "config.yaml"))
    assert out.returncode == 0, out.stderr
    counts = job_counts(out.stdout + out.stderr)
    assert counts == {
        "mc_slice": N_SLICES,  # the RMSD runs and the kilns' residence times of one slice
        "cube": 1,
        "figures": 1,
        "all": 1,  # one job draws every figure
        # the DEM: two fills x (beta 7.5 and the horizontal drum) x one L
        "dem_run": 4,
        "dem_analyse": 4,
        "dem_calibrate": 2,
        "mc_matched": 8,
        # per DEM point the Monte Carlo with its measured avalanche, its residence times in the kilns
        # (the inclined drums only: the horizontal one has no transport), and the fit of p (dem.measured)
        "mc_measured": 4,
        "mc_measured_rtd": 2,
        "mc_p_fit": 4,
    }
    assert not (tmp_path / "results").exists()


def test_dry_run_of_the_study_config_plans_the_open_questions(tmp_path):
    """config_study.yaml (docs/study.md), merged over config.yaml: four fills in the Monte Carlo and
    the DEM, the DEM at two cell lengths and with two walls (the wall an axis: rougheners), and the
    figures of the questions."""
    out = snakemake(tmp_path, "-n", "-p", "--configfile", str(REPO / "config.yaml"), str(REPO / "config_study.yaml"))
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    counts = job_counts(text)
    assert counts == {
        "mc_slice": N_SLICES,
        "cube": 1,
        "figures": 1,
        "all": 1,
        # four fills x (beta 7.5 and the horizontal drum) x two L x two walls; the calibration per
        # (fill, L, wall)
        "dem_run": 32,
        "dem_analyse": 32,
        "dem_calibrate": 16,
        "mc_matched": 64,
        "mc_measured": 32,
        "mc_measured_rtd": 16,
        "mc_p_fit": 32,
    }
    for fill in (0.15, 0.35):
        for wall in (0.0, 52.0):  # the wall is an axis of the DEM's points (dem.grid.rougheners)
            assert f"results/dem/fill~{fill}_beta~7.5_length~0.021_rougheners~{wall}.nc" in text
            assert f"results/points/cal/fill~{fill}_length~0.012_rougheners~{wall}.nc" in text
            assert (
                f"results/points/mc_matched/fill~{fill}_beta~0.0_mixing~none_length~0.012_rougheners~{wall}.nc" in text
            )
            assert f"--n-rougheners {int(wall)} " in text
        assert f"results/points/rtd/fill~{fill}_beta~10.0_gamma~32.0_mixing~none_sigma~0.055.nc" in text
    for name in ("dispersion_share", "length_independence", "rtd", "peclet", "fill_dependence", "landing_correlation"):
        assert f"results/figures/{name}.png" in text
    assert not (tmp_path / "results").exists()


def test_the_longest_dem_runs_of_the_default_have_the_highest_priority(tmp_path):
    """With -j2 the two fill-0.5 runs (twice the particles of fill 0.26, the same steps) must start
    first, one per core: Snakemake's DAG gives each dem_run job the priority of its stepping minutes
    (rotdisp.sweep.dem.priority), which the dry-run prints per job."""
    out = snakemake(tmp_path, "-n", "-j2", "--configfile", str(REPO / "config.yaml"))
    assert out.returncode == 0, out.stderr
    jobs = re.findall(
        r"^rule dem_run:\n(?:    .*\n)*?    wildcards: fill=([0-9.]+), beta=([0-9.]+).*\n"
        r"(?:    .*\n)*?    priority: (\d+)$",
        out.stdout + out.stderr,
        flags=re.M,
    )
    priority = {(float(f), float(b)): int(p) for f, b, p in jobs}
    assert sorted(priority) == [(0.26, 0.0), (0.26, 7.5), (0.5, 0.0), (0.5, 7.5)]
    assert min(priority[0.5, b] for b in (0.0, 7.5)) > max(priority[0.26, b] for b in (0.0, 7.5)) > 0


def test_config_on_the_command_line_changes_the_grid(tmp_path):
    """Nested --config values reach the workflow as text; the workflow reads numbers back from it
    (else the schema would reject particles '500' and beta '7.5' as not numbers)."""
    out = snakemake(
        tmp_path,
        "-n",
        "--configfile",
        str(REPO / "config.yaml"),
        "--config",
        "grid={beta: [7.5], gamma: [28]}",
        "mc={particles: 500}",
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert job_counts(out.stdout + out.stderr)["mc_slice"] == N_SLICES
    assert re.search(r"results/points/mc/fill~0.26_beta~7.5_gamma~28.0_mixing~none_sigma~0.0.nc", out.stdout)


def test_lint_prints_no_warnings():
    out = subprocess.run(
        [sys.executable, "-m", "snakemake", "--lint"], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "Lints for" not in text
    assert "Congratulations, your workflow is in a good condition!" in text


# ---------------------------------------------------------------- config validation
@pytest.mark.parametrize(
    "config, needle",
    [
        (with_changes(grid={"omega": [1.0]}), "'omega' was unexpected"),
        (with_changes(colour="red"), "'colour' was unexpected"),
        (with_changes(grid={"fill": [0.26, 0.7]}), "fill = 0.7 is out of range"),
        (with_changes(mc={"particles": 0}), "particles = 0 is out of range"),
        (with_changes(time={"t_end": 1e300, "dt_out": 1e-10}), "output times"),
        (with_changes(kiln={"lengths": [5.0, 1.0]}), "must be ascending"),
        (with_changes(kiln={"theta_max": 1.0}), "theta_max"),
        # the cube stores it as a 64-bit integer: it failed only in the cube job, after every run
        (with_changes(mc={"base_seed": 2**64}), "base_seed = 18446744073709551616 must be an integer in [0, 2^63"),
    ],
)
def test_a_bad_config_is_an_error_naming_it_and_nothing_is_written(tmp_path, config, needle):
    out = snakemake(tmp_path, "-j1", config=config)
    assert out.returncode != 0
    assert needle in out.stdout + out.stderr
    assert not (tmp_path / "results").exists()


def test_a_second_snakemake_while_another_holds_the_lock_is_told_about_the_lock(tmp_path):
    """Snakemake's own message (LockException) names the directory only; the workflow adds when the lock was
    taken and the two ways on. The lock file is the one a running Snakemake writes (.snakemake/locks/)."""
    locks = tmp_path / ".snakemake" / "locks"
    locks.mkdir(parents=True)
    (locks / "0.output.lock").write_text(f"{tmp_path / 'results' / 'rmsd.nc'}\nresults/rmsd.nc\n")
    out = snakemake(tmp_path, "-j1", config=with_changes())
    text = out.stdout + out.stderr
    assert out.returncode != 0 and "Directory cannot be locked" in text, text[-2000:]
    assert "note: .snakemake/locks/ holds locks taken at" in text and "--unlock" in text
    assert not (tmp_path / "results").exists()


def test_figures_whose_conditions_are_off_the_grid_are_skipped_with_a_note(tmp_path):
    off = with_changes(figures={"beta": 20.0, "gamma": 40.0}, grid={"sigma": [0.055]})
    out = snakemake(tmp_path, "-n", config=off)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert job_counts(text) == {"mc_slice": N_SLICES // 2, "cube": 1, "all": 1}
    for name in FIGURES:
        assert f"note: figure {name} skipped" in text


def test_gamma_not_above_beta_is_an_error_listing_every_bad_point_and_nothing_is_written(tmp_path):
    out = snakemake(tmp_path, "-j1", config=with_changes(grid={"beta": [5.0, 28.0, 30.0]}))
    assert out.returncode != 0
    assert not (tmp_path / "results").exists()
    text = out.stdout + out.stderr
    assert "32 of 72 grid points are invalid" in text  # beta 28 and 30 against gamma 24 and 28, x 8
    assert "fill=0.5,beta=30.0,gamma=28.0,mixing=perfect,sigma=0.055" in text and "gamma" in text


# ---------------------------------------------------------------- the tiny sweep, end to end
sweep, rmsd = sweep_fixtures(TINY, "sweep")


def test_cube_dimensions_coordinates_and_units(rmsd):
    assert dict(rmsd.sizes) == {
        "fill": 2,
        "beta": 4,
        "gamma": 3,
        "mixing": 2,
        "sigma": 2,
        "t": 101,
        "kiln_length": 2,
        "theta": 300,
    }
    assert rmsd["kiln_length"].values.tolist() == [0.2, 0.5]
    assert rmsd["fill"].values.tolist() == [0.26, 0.5]
    assert rmsd["beta"].values.tolist() == [2.5, 5.0, 7.5, 10.0]
    assert rmsd["gamma"].values.tolist() == [24.0, 28.0, 32.0]
    assert rmsd["mixing"].values.tolist() == ["none", "perfect"]
    assert rmsd["sigma"].values.tolist() == [0.0, 0.055]
    np.testing.assert_allclose(rmsd["t"].values, np.arange(101) * 0.12, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rmsd["tn"].values, rmsd["t"].values / 12.0, rtol=1e-12)
    assert rmsd["tn"].dims == ("t",)
    assert_units_and_long_names(rmsd)
    rtd_units = {
        "rtd_mc": "1",
        "mean_residence_mc": "s",
        "d_ax_mc": "m2 s-1",
        "peclet_mc": "1",
        "kiln_length": "m",
        "theta": "1",
    }
    for name, unit in rtd_units.items():
        assert rmsd[name].attrs["units"] == unit, name
    assert rmsd["rmsd_mc"].dims == ("fill", "beta", "gamma", "mixing", "sigma", "t")
    assert rmsd["tan_alpha"].dims == ("beta", "gamma")
    kiln_dims = ("fill", "beta", "gamma", "mixing", "sigma", "kiln_length")
    assert rmsd["rtd_mc"].dims == (*kiln_dims, "theta")
    for name in ("mean_residence_mc", "d_ax_mc", "peclet_mc"):
        assert rmsd[name].dims == kiln_dims, name


def test_cube_values_are_finite_and_provenance_is_complete(rmsd):
    for name in rmsd.data_vars:
        if name != "d_ax_renewal_mc":
            assert np.isfinite(rmsd[name].values).all(), name
    # the renewal-reward limit exists for perfect mixing only
    assert np.isfinite(rmsd.d_ax_renewal_mc.sel(mixing="perfect")).all()
    assert np.isnan(rmsd.d_ax_renewal_mc.sel(mixing="none")).all()
    a = rmsd.attrs
    assert a["Conventions"].startswith("CF-") and a["rotdisp_version"]
    assert yaml.safe_load(a["config"]) == TINY  # JSON is YAML: the full config used
    assert (a["particles_mc"], a["radius"], a["rps"], a["base_seed_mc"]) == (2000, 0.05, 1.0 / 12.0, 11)


def test_one_grid_point_equals_a_direct_simulate_call_with_its_seed(rmsd):
    point = dict(fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.055)
    seed = cube.point_seed(11, point)
    assert int(rmsd["seed_mc"].sel(point)) == seed
    direct = simulate(**point, particles=2000, seed=seed, t_end=12.0, dt_out=0.12, radius=0.05, rps=1.0 / 12.0)
    for var in ("rmsd", "mean_dz", "rmsd_se", "mean_dz_se"):
        np.testing.assert_array_equal(rmsd[f"{var}_mc"].sel(point).values, direct[var].values)
    # its residence times: the same seed, the kiln block's settings
    p = kiln.ResidenceParams(**point, particles=200, seed=seed, lengths=(0.2, 0.5), theta_max=3.0, theta_bins=300)
    rtd = residence(p)
    for var in ("rtd", "mean_residence", "d_ax", "peclet"):
        np.testing.assert_array_equal(rmsd[f"{var}_mc"].sel(point).values, rtd[var].values)


def test_results_layout_one_file_per_point_one_log_and_benchmark_per_slice(sweep):
    res = sweep / "results"
    points = sorted(p.name for p in (res / "points" / "mc").iterdir())
    assert len(points) == N_POINTS
    assert "fill~0.26_beta~7.5_gamma~28.0_mixing~perfect_sigma~0.055.nc" in points
    slices = {f"sigma~{s}" for s in (0.0, 0.055)}
    assert {p.stem for p in (res / "logs" / "mc_slice").iterdir()} == slices
    assert {p.stem for p in (res / "benchmarks" / "mc_slice").iterdir()} == slices
    assert len(list((res / "points" / "rtd").iterdir())) == N_POINTS
    log = (res / "logs" / "mc_slice" / "sigma~0.055.log").read_text()
    assert "rotdisp mc --fill 0.26 --beta 7.5 --gamma 28.0 --mixing perfect --sigma 0.055" in log
    assert log.count("same as: rotdisp mc") == N_POINTS // N_SLICES
    for name in FIGURES:
        assert (res / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert (res / "logs" / "figures" / "figures.log").exists()  # one job draws every figure
    assert (res / "benchmarks" / "figures" / "figures.tsv").exists()
    assert not [p for p in res.rglob("*.tmp")]  # atomic writes left no temporary file
    mask = os.umask(0)
    os.umask(mask)
    for p in (res / "points").rglob("*.nc"), (res / "figures").glob("*.png"), [res / "rmsd.nc"]:
        for f in p:  # every rule's outputs get the user's umask (the atomic writer's temporaries are 0600)
            assert f.stat().st_mode & 0o777 == 0o666 & ~mask, f


def test_second_run_does_nothing(sweep):
    out = snakemake(sweep, "-n", config=TINY)
    assert out.returncode == 0, out.stderr
    assert "Nothing to be done" in out.stdout + out.stderr


def test_a_failed_cube_job_keeps_the_last_good_cube(sweep):
    """The cube is an update() output: it stays in place while its job runs and is restored when the
    job fails (here: a truncated point file, refused by the point contract)."""
    cube_file = sweep / "results" / "rmsd.nc"
    before = cube_file.read_bytes()
    victim = sweep / "results" / "points" / "mc" / "fill~0.5_beta~5.0_gamma~24.0_mixing~none_sigma~0.0.nc"
    good = victim.read_bytes()
    victim.write_bytes(good[:100])
    try:
        out = snakemake(sweep, "-j1", "--forcerun", "cube", "--until", "cube", config=TINY)
        assert out.returncode != 0
        assert "cannot be read as NetCDF" in (sweep / "results" / "logs" / "cube" / "cube.log").read_text()
        assert cube_file.read_bytes() == before
    finally:
        victim.write_bytes(good)
    out = snakemake(sweep, "-j1", "--forcerun", "cube", "--until", "cube", config=TINY)
    assert out.returncode == 0, out.stderr[-3000:]


#: the disk as Snakemake's process sees it (os.statvfs, which the workflow's check reads): 4096 bytes free
FULL_DISK = """
import os
real = os.statvfs
os.statvfs = lambda path: os.statvfs_result((real(path).f_bsize, 1, 10**9, 4096, 4096, *tuple(real(path))[5:]))
"""


def test_no_room_for_snakemakes_backup_of_the_old_cube_is_one_line_naming_it_and_keeps_it(sweep):
    """Snakemake copies every update() output to .snakemake/backups/ before its job runs; on a full disk that
    copy was a traceback (shutil's OSError). The rules' resource backup_mb checks first that the copies fit:
    one line naming the file and the numbers, exit 1, the old cube byte for byte, no backup begun; the slices'
    point files the same (in a dry-run, which evaluates it too). The disk is faked (FULL_DISK, f_frsize 1)."""
    cube_file = sweep / "results" / "rmsd.nc"
    before = cube_file.read_bytes()
    runs = {
        "cube": snakemake(sweep, "-j1", "--forcerun", "cube", "--until", "cube", config=TINY, prelude=FULL_DISK),
        "mc_slice": snakemake(sweep, "-n", "--forcerun", "mc_slice", config=TINY, prelude=FULL_DISK),
    }
    text = {rule: out.stdout + out.stderr for rule, out in runs.items()}
    for rule, out in runs.items():
        lines = [line for line in text[rule].splitlines() if "no room to back up" in line]
        assert out.returncode == 1 and len(lines) == 1 and "Traceback (most" not in text[rule], text[rule]
        assert f"the update() outputs of job {rule} before it runs: copies of 'results/" in lines[0]
        assert "4096 bytes free" in lines[0] and "the old files are kept" in lines[0]
    assert "copies of 'results/rmsd.nc' take " in text["cube"]
    # one slice's 48 point files and its 48 residence-time files
    assert re.search(r"_sigma~0.0(55)?.nc' and 95 more take", text["mc_slice"])
    assert cube_file.read_bytes() == before  # and no backup begun (earlier jobs' empty folders may be there)
    assert not [p for p in (sweep / ".snakemake" / "backups").rglob("*") if not p.is_dir()]


def test_report_has_the_figures_and_their_captions(sweep):
    out = snakemake(sweep, "--report", "results/report.html", config=TINY)
    assert out.returncode == 0, out.stderr[-3000:]
    html = (sweep / "results" / "report.html").read_text(errors="replace")
    for name in FIGURES:
        assert f"{name}.png" in html
    assert "Paper Fig. 3" in html and "Scaling of Eq. 12" in html


# last: it changes the sweep's grid
def test_adding_one_grid_value_runs_only_its_points_then_the_cube_and_the_figures(sweep):
    """The slices of the new beta rerun, but keep every point file that holds the same run of the
        same code (not rewritten: same inode and bytes; Snakemake itself touches the mtime of update()
    outputs) and run only the new points."""
    bigger = with_changes(grid={"beta": [2.5, 5.0, 7.5, 10.0, 12.5]})

    def state(p):
        return p.stat().st_ino, hashlib.sha256(p.read_bytes()).hexdigest()

    old = {p: state(p) for p in (sweep / "results" / "points" / "mc").iterdir()}
    out = snakemake(sweep, "-j2", config=bigger)
    assert out.returncode == 0, out.stderr[-3000:]
    counts = job_counts(out.stdout + out.stderr)
    assert counts == {"mc_slice": N_SLICES, "cube": 1, "figures": 1, "all": 1}
    assert {p: state(p) for p in old} == old
    logs = "".join(p.read_text() for p in (sweep / "results" / "logs" / "mc_slice").iterdir())
    # the old points kept: N_POINTS Monte Carlo runs and as many residence-time runs
    assert logs.count("same as: rotdisp mc") == N_POINTS // 4 and logs.count("kept") == 2 * N_POINTS
    ran = re.findall(r"same as: rotdisp mc .* -o (\S+)$", logs, flags=re.M)
    assert len(ran) == N_POINTS // 4 and all("_beta~12.5_" in p for p in ran)
    # the residence times likewise (in the same jobs' logs): only the new points run
    ran = re.findall(r" s\] (results/points/rtd/\S+): \{", logs)  # "[  0.123 s] <file>: {params}"
    assert len(ran) == N_POINTS // 4 and all("_beta~12.5_" in p for p in ran)
    with xr.open_dataset(sweep / "results" / "rmsd.nc") as ds:
        assert ds.sizes["beta"] == 5
