"""The DEM part of a sweep (rotdisp.dem.sweep): every check a run's analysis will make is made
before the run, and the shipped configurations pass them."""
from pathlib import Path

import pytest
import yaml

from rotdisp.dem import sweep

ROOT = Path(__file__).resolve().parents[1]


def shipped(name):
    """The dem block and output interval of config.yaml, with ``name`` merged over it as Snakemake does."""
    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    if name != "config.yaml":
        over = yaml.safe_load((ROOT / name).read_text())

        def merge(a, b):
            return {**a, **{k: merge(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
                            for k, v in b.items()}}
        cfg = merge(cfg, over)
    return cfg["dem"], cfg["time"]["dt_out"]


@pytest.mark.parametrize("name", ["config.yaml", "config_paper.yaml"])
def test_the_shipped_configurations_pass_every_check_of_run_and_analysis(name):
    dem, dt_out = shipped(name)
    assert sweep.check_points(dem, dt_out) == []


def test_an_analysis_that_would_fail_on_the_trajectory_is_refused_for_every_point_before_the_run():
    """segment 20.16 s with windows every 1.2 s (16.8 per segment) passed the sweep's checks once
    and failed in the analysis job after the runs; the outline of the record catches it now."""
    dem, dt_out = shipped("config.yaml")
    dem = {**dem, "analysis": {**dem["analysis"], "origin_step": 1.2}}
    bad = sweep.check_points(dem, dt_out)
    assert len(bad) == len(sweep.points(dem)) == 4
    assert all("analysis: segment = 20.16 s must be a whole multiple of origin_step = 1.2 s" in b for b in bad)
    dem = {**dem, "analysis": {**dem["analysis"], "origin_step": None, "observation": 20.1}}
    bad = sweep.check_points(dem, dt_out)
    assert len(bad) == 4
    assert all("observation = 20.1 s must be a positive whole multiple of the frame interval 0.12 s" in b for b in bad)


def test_the_record_outline_has_the_frames_and_attributes_of_the_run():
    dem, dt_out = shipped("config.yaml")
    p = sweep.run_params(dem, sweep.points(dem)[0], dt_out)
    ds = sweep.record_outline(p)
    assert ds.sizes["time"] == round(p.duration / p.dt_out) + 1 == 337  # the default run's trajectory: 337 frames
    assert ds["time"].values[0] == p.warmup and ds.attrs["radius"] == p.radius and ds.attrs["beta"] == p.beta


@pytest.mark.parametrize("change, message", [
    ({"calibration": {"t_max": -1}}, "dem.calibration.t_max = -1 s is outside the allowed range [0.12, inf) s"),
    ({"calibration": {"t_max": 0.05}}, "dem.calibration.t_max = 0.05 s is outside the allowed range"),
    ({"run": {"n_particles": 10**6}}, "n_particles = 1000000 is out of range: at most 2019 spheres fit the drum"),
    ({"run": {"n_particles": 300}, "grid": {"fill": [0.7]}},
     "grid.fill = 0.7 is outside the allowed range [0.01, 0.6]"),
])
def test_what_only_a_job_found_is_found_by_the_config_check(change, message):
    """calibration.t_max -1 and an n_particles that cannot fit the drum passed `snakemake -n` and failed in
    their jobs; a grid fill of 0.7 passed when n_particles was set (issue 20). Now each is a problem the
    config check lists before any job; 2019 is insertion_capacity of the default drum (tested against
    the built lattice in test_dem_params)."""
    dem, dt_out = shipped("config.yaml")
    dem = {**dem, **{k: {**dem[k], **v} for k, v in change.items()}}
    bad = sweep.check_points(dem, dt_out)
    assert bad and all(message in b for b in bad), bad


def test_a_good_t_max_and_the_largest_bed_that_fits_pass():
    from rotdisp.dem.insert import insertion_capacity

    dem, dt_out = shipped("config.yaml")
    p = sweep.run_params(dem, sweep.points(dem)[0], dt_out)
    dem = {**dem, "calibration": {"t_max": 0.12}, "run": {**dem["run"], "n_particles": insertion_capacity(p)}}
    assert sweep.check_points(dem, dt_out) == []
