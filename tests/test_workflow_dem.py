"""The DEM in the workflow, end to end on a tiny grid: DEM runs and their analyses, the horizontal
drum's calibration of sigma, the matched Monte Carlo, the cube's DEM variables and figures; and a
DEM job killed mid-way that the workflow resumes to the same analysis.

The drum is tiny (300 particles in a 12 mm cell, 0.36 s of settling and warm-up and a record of
2 x 0.48 s): the numbers mean nothing physically, the test checks that they flow through the DAG.
Its wall is a grid axis of one value (``dem.grid.rougheners: [52]``), so every DEM rule runs with
the wall's wildcard; two walls in one cube are tested in test_cube.py (gather) and by the study's
dry run (test_workflow.py).
"""

import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
import yaml
from helpers import ENV, REPO, assert_units_and_long_names, job_counts, snakemake, sweep_fixtures

pytestmark = pytest.mark.workflow  # and slow: tests/conftest.py SLOW

TINY_DEM = {
    "models": ["mc", "dem"],
    "grid": {"fill": [0.26], "beta": [7.5], "gamma": [28.0], "mixing": ["perfect", "none"], "sigma": [0.0, 0.055]},
    # 1 rev/s (Froude 0.2, cascading rather than rolling: the numbers mean nothing) so that the 0.96 s
    # record holds complete cycles through the bed, which the measured Monte Carlo needs (rotdisp.dem.cycles)
    "cylinder": {"radius": 0.05, "rps": 1.0},
    "time": {"t_end": 2.4, "dt_out": 0.12},
    "mc": {"particles": 2000, "base_seed": 11},
    "kiln": {"lengths": [0.2, 0.5], "particles": 200, "theta_max": 3.0, "theta_bins": 300},
    "figures": {"beta": 7.5, "gamma": 28.0, "sigma_collisional": 0.055},
    "dem": {
        # the wall as a grid axis of one value: every DEM rule's files named with it, the cube as without it
        "grid": {"fill": [0.26], "beta": [7.5], "length": [0.012], "rougheners": [52]},
        "run": {"n_particles": 300, "settle": 0.12, "warmup": 0.24, "record": "velocities", "dt_out": 0.04},
        "analysis": {"segment": 0.48, "segments": 2, "origin_step": 0.24, "observation": 0.48, "surface_frames": 9},
        "base_seed": 3,
        "threads": 1,
        "throughput": 1.0e6,
        "checkpoint_interval": 0.12,
        "retries": 1,
        "calibration": {"t_max": None},
    },
}
DEM_FIGURES = (
    "rmsd_dem_vs_mc",
    "rmsd_dem_vs_nomix",
    "sigma_calibration",
    "axial_velocity",
    "displacement_map",
    "snapshot",
    "collapse",
    "passages",
    "layer_profile",
)
POINT = "fill~0.26_beta~7.5_length~0.012_rougheners~52.0"


sweep, rmsd = sweep_fixtures(TINY_DEM, "dem_sweep")


def test_the_cube_has_the_dem_variables_on_the_dem_axes(rmsd):
    on_t = ("fill", "beta", "length", "t")
    for name in ("rmsd_dem", "rmsd_dem_err", "mean_dz_dem"):
        assert rmsd[name].dims == on_t, name
    for name in ("gamma_dem", "fill_dem", "axial_velocity_dem", "n_particles_dem"):
        assert rmsd[name].dims == ("fill", "beta", "length"), name
    assert rmsd["sigma_cal"].dims == rmsd["sigma_cal_err"].dims == ("fill", "length")
    assert rmsd["rmsd_mc_matched"].dims == ("fill", "beta", "mixing", "length", "t")
    assert rmsd["beta"].values.tolist() == [0.0, 7.5]  # the horizontal drum joined the grid
    units = {
        "rmsd_dem": "m2",
        "rmsd_dem_err": "m2",
        "gamma_dem": "degree",
        "fill_dem": "1",
        "axial_velocity_dem": "m s-1",
        "sigma_cal": "1",
        "rmsd_mc_matched": "m2",
        "length": "m",
    }
    assert_units_and_long_names(rmsd, units)
    dem = rmsd["rmsd_dem"].sel(fill=0.26, length=0.012)
    assert np.isfinite(dem.isel(t=slice(0, 5))).all() and np.isnan(dem.isel(t=slice(5, None))).all()  # 0.48 s window
    assert int(rmsd["n_particles_dem"].sel(fill=0.26, beta=7.5, length=0.012)) == 300
    assert 0.0 < float(rmsd["sigma_cal"].squeeze()) < 1.0
    assert np.isfinite(rmsd["rmsd_mc_matched"]).all()
    # the flowing layer (rotdisp.dem.passages; the runs record velocities), on the DEM's axes and its own
    at = dict(fill=0.26, beta=7.5, length=0.012)
    assert rmsd["landing_density"].dims == ("fill", "beta", "length", "w1_frac", "w2_frac")
    assert rmsd["velocity_profile_dem"].dims == ("fill", "beta", "length", "layer_depth")
    assert rmsd.sizes["w1_frac"] == rmsd.sizes["w2_frac"] == 20
    for name in (
        "passage_corr_dem",
        "transit_time_dem",
        "transit_t0_dem",
        "transit_slope_dem",
        "transit_excess_dem",
        "transit_excess_t0_dem",
        "passage_slope_dem",
        "sigma_passage_dem",
        "layer_fraction_dem",
        "layer_thickness_dem",
        "surface_velocity_dem",
    ):
        assert rmsd[name].dims == ("fill", "beta", "length") and rmsd[name].attrs["units"], name
    assert float(rmsd["passages_dem"].sel(at)) > 0 and 0.0 < float(rmsd["layer_fraction_dem"].sel(at)) < 1.0
    assert rmsd["transit_excess_by_rest_dem"].dims == ("fill", "beta", "length", "layer_rest")
    rows = rmsd["landing_density"].sel(at).dropna("w1_frac", how="all")
    np.testing.assert_allclose(rows.sum("w2_frac") / 20, 1.0, rtol=1e-9)  # each row a density over w2/W
    # the cycles through the bed (rotdisp.dem.cycles), on the DEM's axes and their own
    cycle_model = ("cycle_step_intercept_dem", "cycle_step_slope_dem", "cycle_step_spread_dem")
    cycle_model += ("cycle_timing_kappa_dem", "cycle_timing_noise_dem", "cycle_rise_time_dem", "cycle_step_width_dem")
    for name in (
        "cycles_dem",
        "cycle_time_dem",
        "cycle_corr_dem",
        "cycle_excess_t0_dem",
        "sigma_cycle_dem",
        *cycle_model,
    ):
        assert rmsd[name].dims == ("fill", "beta", "length") and rmsd[name].attrs["units"], name
    # the measured Monte Carlo's step width is the cycles' rise / 0.8 (finite where the record holds cycles)
    width = rmsd["cycle_step_width_dem"].sel(at)
    assert float(width) == float(rmsd["cycle_rise_time_dem"].sel(at)) / 0.8 and float(width) > 0
    assert rmsd["cycle_landing_density"].dims == ("fill", "beta", "length", "w1_frac", "w2_frac")
    assert rmsd["cycle_corr_by_hysteresis_dem"].dims == ("fill", "beta", "length", "cycle_hysteresis")
    assert rmsd["cycle_hysteresis"].attrs["units"] == "rad"
    # the Monte Carlo with the measured avalanche and p of partial mixing fitted (rotdisp.sweep.calibrate)
    assert rmsd["rmsd_mc_measured"].dims == on_t and rmsd["rmsd_mc_measured"].attrs["units"] == "m2"
    assert np.isfinite(rmsd["rmsd_mc_measured"].sel(at)).all()
    assert rmsd["p_fit"].dims == rmsd["p_fit_err"].dims == ("fill", "beta", "length")
    assert 0.0 <= float(rmsd["p_fit"].sel(at)) <= 1.0
    # its residence times in the kilns, beside the Monte Carlo's (same kilns, same theta bins)
    assert rmsd["rtd_mc_measured"].dims == ("fill", "beta", "length", "kiln_length", "theta")
    assert rmsd["peclet_mc_measured"].dims == ("fill", "beta", "length", "kiln_length")
    assert rmsd["rtd_mc_measured"].attrs["units"] == "1" and rmsd["mean_residence_mc_measured"].attrs["units"] == "s"
    assert np.isfinite(rmsd["mean_residence_mc_measured"].sel(at)).all()
    # one wall for every point (dem.grid sweeps one value): the Table 1 wall, a scalar
    assert rmsd["rougheners"].dims == () and int(rmsd["rougheners"]) == 52


def test_the_closed_loop_runs_the_monte_carlo_at_the_dem_measured_gamma_fill_and_sigma(sweep, rmsd):
    for beta in (0.0, 7.5):
        for mixing in ("perfect", "none"):
            name = f"fill~0.26_beta~{beta}_mixing~{mixing}_length~0.012_rougheners~52.0.nc"
            with xr.open_dataset(sweep / "results" / "points" / "mc_matched" / name) as m:
                at = dict(fill=0.26, beta=beta, length=0.012)
                assert m.attrs["mc_gamma"] == float(rmsd["gamma_dem"].sel(at))
                assert m.attrs["mc_fill"] == min(float(rmsd["fill_dem"].sel(at)), 0.5)
                assert m.attrs["mc_sigma"] == float(rmsd["sigma_cal"].sel(fill=0.26, length=0.012))
                assert m.attrs["mixing"] == mixing and m.attrs["mc_beta"] == beta


def test_dem_figures_logs_and_a_second_run_that_does_nothing(sweep):
    res = sweep / "results"
    for name in DEM_FIGURES:
        assert (res / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG", name
    log = (res / "logs" / "dem_run" / f"{POINT}.log").read_text()
    assert "rotdisp dem" in log
    out = snakemake(sweep, "-n", config=TINY_DEM)
    assert out.returncode == 0 and "Nothing to be done" in out.stdout + out.stderr


def test_a_killed_dem_job_resumes_through_the_workflow_to_the_same_analysis(sweep, tmp_path):
    """SIGKILL of Snakemake and its DEM job once a checkpoint exists; `snakemake --unlock` and a rerun
    continue the run from its checkpoint (--auto-resume): the analysis equals the uninterrupted one's."""
    cfg = tmp_path / "config_test.yaml"
    cfg.write_text(yaml.safe_dump(TINY_DEM))
    target = f"results/points/dem/{POINT}.nc"
    traj = tmp_path / "results" / "dem" / f"{POINT}.nc"
    ckpt = traj.with_name(traj.name + ".ckpt.npz")
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        "--snakefile",
        str(REPO / "Snakefile"),
        "-j1",
        target,
        "--configfile",
        str(cfg),
    ]
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=ENV
    )
    deadline = time.monotonic() + 240
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not traj.exists(), "the run must be killed after its first checkpoint, before its end"
    assert snakemake(tmp_path, "--unlock", config=TINY_DEM).returncode == 0
    out = snakemake(tmp_path, "-j1", target, config=TINY_DEM)
    assert out.returncode == 0, out.stderr[-4000:]
    log = (tmp_path / "results" / "logs" / "dem_run" / f"{POINT}.log").read_text()
    assert "continuing from checkpoint" in log, log[-2000:]
    with xr.open_dataset(tmp_path / target) as a, xr.open_dataset(sweep / target) as b:
        for name in ("rmsd", "rmsd_se", "mean_dz", "gamma", "fill", "axial_velocity", "displacement_map"):
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert not ckpt.exists() and not traj.with_name(traj.name + ".parts").exists()


def test_a_bad_dem_block_stops_before_any_job_listing_every_bad_point(tmp_path):
    bad = yaml.safe_load(yaml.safe_dump(TINY_DEM))
    bad["dem"]["grid"]["length"] = [0.012, 0.0125]  # not a multiple of the 3 mm roughener
    bad["dem"]["run"]["dt"] = 1e-4  # above t_col / 30
    out = snakemake(tmp_path, "-j1", config=bad)
    text = out.stdout + out.stderr
    assert out.returncode != 0 and not (tmp_path / "results").exists()
    assert "4 problem(s) in the dem block" in text  # (beta 0 and 7.5) x (two lengths), each listed
    assert "length=0.0125" in text and "dt = 0.0001" in text
    bad = yaml.safe_load(yaml.safe_dump(TINY_DEM))
    bad["dem"]["run"]["colour"] = "red"
    bad["dem"]["analysis"]["segments"] = 3
    bad["dem"]["run"]["duration"] = 0.96  # shorter than 3 x 0.48 s
    out = snakemake(tmp_path, "-n", config=bad)
    assert out.returncode != 0 and "dem.run.colour: not a parameter" in out.stdout + out.stderr
    del bad["dem"]["run"]["colour"]
    out = snakemake(tmp_path, "-n", config=bad)
    text = out.stdout + out.stderr
    assert out.returncode != 0 and "segments = 3 of segment = 0.48 s need 1.44 s" in text
    assert "but the record is 0.96 s" in text and "run.duration = 0.96 s" in text
    # what only the analysis job used to find, against the finished trajectory
    bad = yaml.safe_load(yaml.safe_dump(TINY_DEM))
    bad["dem"]["analysis"]["origin_step"] = 0.36  # 0.48 s windows cannot start every 0.36 s
    out = snakemake(tmp_path, "-n", config=bad)
    text = out.stdout + out.stderr
    assert out.returncode != 0 and "2 problem(s) in the dem block" in text
    assert "analysis: segment = 0.48 s must be a whole multiple of origin_step = 0.36 s" in text


def test_the_dry_run_plans_the_dem_jobs(tmp_path):
    """And their commands: a run continues from its checkpoint, and one of other parameters is kept aside,
    never replaced (--auto-resume without --overwrite, rotdisp.dem.simulate); the logs through --log (a
    full disk's line reaches the terminal)."""
    out = snakemake(tmp_path, "-n", "-p", config=TINY_DEM)
    counts = job_counts(out.stdout + out.stderr)
    assert (counts["dem_run"], counts["dem_analyse"], counts["dem_calibrate"], counts["mc_matched"]) == (2, 2, 1, 4)
    assert (counts["mc_measured"], counts["mc_p_fit"], counts["cube"]) == (2, 2, 1)  # dem.measured: on by default
    off = yaml.safe_load(yaml.safe_dump(TINY_DEM))
    off["dem"]["measured"] = False
    counts = job_counts(snakemake(tmp_path, "-n", config=off).stdout)
    assert "mc_measured" not in counts and "mc_p_fit" not in counts

    text = out.stdout + out.stderr
    runs = re.findall(r"^Shell command: rotdisp --log results/logs/dem_run/\S+ dem .*$", text, flags=re.M)
    assert len(runs) == 2 and all("--auto-resume" in r and "--overwrite" not in r for r in runs), text[-3000:]
    analyses = r"^Shell command: rotdisp --log results/logs/dem_analyse/\S+ dem-analyse "
    assert len(re.findall(analyses, text, flags=re.M)) == 2


def test_the_measured_monte_carlo_refuses_a_dem_point_without_its_avalanche_in_one_line(sweep, tmp_path):
    """The job of a DEM point file that lacks the passage variables (a trajectory without velocities,
    or an old point file) fails, its log one line naming the first missing one (no silent fall-back
    to the paper's mixing)."""
    work = tmp_path / "copy"
    shutil.copytree(sweep / "results", work / "results")
    point = work / "results" / "points" / "dem" / f"{POINT}.nc"
    with xr.open_dataset(point) as ds:
        assert "landing_density" in ds  # the analysis writes it: removed to make the old point file
        old = ds.drop_vars("landing_density").load()
    old.to_netcdf(point)
    for target in ("mc_measured", "p_fit"):
        (work / "results" / "points" / target / f"{POINT}.nc").unlink()
    for rule, target in (("mc_measured", "mc_measured"), ("mc_p_fit", "p_fit")):
        out = snakemake(work, "-j1", f"results/points/{target}/{POINT}.nc", config=TINY_DEM)
        assert out.returncode != 0
        counts = job_counts(out.stdout + out.stderr)
        assert counts.get(rule) == 1 and set(counts) == {rule}, counts  # the DEM is not run again
        errors = [
            line
            for line in (work / "results" / "logs" / rule / f"{POINT}.log").read_text().splitlines()
            if "Error" in line
        ]
        assert errors and "variable 'landing_density' missing" in errors[-1], errors
        assert not (work / "results" / "points" / target / f"{POINT}.nc").exists()


def test_what_only_the_jobs_found_stops_the_dry_run(tmp_path):
    """calibration.t_max -1, an n_particles the drum cannot hold and a grid fill of 0.7 with n_particles set
    passed `snakemake -n` and failed only in their jobs (issue 20); now the config check lists them all."""
    bad = yaml.safe_load(yaml.safe_dump(TINY_DEM))
    bad["dem"]["calibration"]["t_max"] = -1
    bad["dem"]["run"]["n_particles"] = 100000
    bad["dem"]["grid"]["fill"] = [0.7]
    out = snakemake(tmp_path, "-n", config=bad)
    text = out.stdout + out.stderr
    assert out.returncode != 0 and "3 problem(s) in the dem block" in text, text[-3000:]
    assert "dem.calibration.t_max = -1 s is outside the allowed range [0.12, inf) s" in text
    assert "grid.fill = 0.7 is outside the allowed range [0.01, 0.6]" in text
    bad["dem"]["grid"]["fill"] = [0.26]
    bad["dem"]["calibration"]["t_max"] = None
    out = snakemake(tmp_path, "-n", config=bad)
    assert out.returncode != 0 and "n_particles = 100000 is out of range: at most" in out.stdout + out.stderr
    assert not (tmp_path / "results").exists()


def test_the_dem_backend_comes_from_the_config_and_a_cuda_run_asks_for_a_gpu(tmp_path):
    """dem.backend (schema: cpu or cuda, default cpu) reaches `rotdisp dem --backend`; with cuda each DEM
    run asks the scheduler for one GPU (resource gpu = 1: SLURM's --gpus through the executor plugin),
    with cpu for none; any other value stops the dry run naming it."""
    for backend, gpus in ((None, 0), ("cuda", 1)):
        config = yaml.safe_load(yaml.safe_dump(TINY_DEM))
        if backend is not None:
            config["dem"]["backend"] = backend
        out = snakemake(tmp_path, "-n", "-p", config=config)
        text = out.stdout + out.stderr
        assert out.returncode == 0, text[-3000:]
        runs = re.findall(r"^Shell command: rotdisp --log results/logs/dem_run/\S+ dem .*$", text, flags=re.M)
        assert len(runs) == 2 and all(f"--backend {backend or 'cpu'} " in r for r in runs), runs
        jobs = [block for block in text.split("\n\n") if "rule dem_run:" in block]
        assert len(jobs) == 2 and all(f"gpu={gpus}" in block for block in jobs), jobs
    config["dem"]["backend"] = "opencl"
    out = snakemake(tmp_path, "-n", config=config)
    assert out.returncode != 0 and "opencl" in out.stdout + out.stderr


def test_dem_batch_runs_every_dem_point_in_one_gpu_job(tmp_path):
    """dem.batch: the DEM points of the campaign become one `rotdisp dem-batch` job (one --run with its
    own options and output per point, asking for one GPU with cuda) instead of a dem_run job each."""
    config = yaml.safe_load(yaml.safe_dump(TINY_DEM))
    config["dem"].update(backend="cuda", batch=True)
    out = snakemake(tmp_path, "-n", "-p", config=config)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text[-3000:]
    counts = job_counts(text)
    assert counts["dem_batch"] == 1 and "dem_run" not in counts and counts["dem_analyse"] == 2, counts
    cmd = re.findall(r"^Shell command: rotdisp --log results/logs/dem_batch.log dem-batch .*$", text, flags=re.M)
    assert len(cmd) == 1 and cmd[0].count("--run '") == 2 and "--backend cuda" in cmd[0] and "--auto-resume" in cmd[0]
    # the tiny grid names the wall (dem.grid.rougheners: [52]), and each run gets its wall's lines
    assert "-o results/dem/fill~0.26_beta~0.0_length~0.012_rougheners~52.0.nc'" in cmd[0]
    assert "-o results/dem/fill~0.26_beta~7.5_length~0.012_rougheners~52.0.nc'" in cmd[0]
    assert cmd[0].count("--n-rougheners 52 ") == 2
    job = [block for block in text.split("\n\n") if "rule dem_batch:" in block]
    assert len(job) == 1 and "gpu=1" in job[0], job
