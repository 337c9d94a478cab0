"""The DEM part of a sweep (rotdisp.sweep.dem): every check a run's analysis will make is made
before the run, and the shipped configurations pass them."""

from pathlib import Path

import pytest
import yaml

from rotdisp.sweep import dem as sweep

ROOT = Path(__file__).resolve().parents[1]


def shipped(name):
    """The dem block and output interval of config.yaml, with ``name`` merged over it as Snakemake does."""
    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    if name != "config.yaml":
        over = yaml.safe_load((ROOT / name).read_text())

        def merge(a, b):
            return {
                **a,
                **{
                    k: merge(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v for k, v in b.items()
                },
            }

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
    assert all("observation = 20.1 s must be a positive whole multiple of the frame interval 0.04 s" in b for b in bad)


def test_the_record_outline_has_the_frames_and_attributes_of_the_run():
    dem, dt_out = shipped("config.yaml")
    p = sweep.run_params(dem, sweep.points(dem)[0], dt_out)
    ds = sweep.record_outline(p)
    assert ds.sizes["time"] == round(p.duration / p.dt_out) + 1 == 1009  # the default run's trajectory: 1009 frames
    assert ds["time"].values[0] == p.warmup and ds.attrs["radius"] == p.radius and ds.attrs["beta"] == p.beta


def test_the_longest_runs_get_the_highest_priority_in_whole_minutes_of_stepping():
    """Default drum, L = 0.012 m: fill 0.5 has about twice the particles of fill 0.26 (Table 1's
    31460 / 15360 scaled to the cell) and the same steps, so its runs rank first; the horizontal drum
    and the inclined one of a fill have the same N and steps, so the same priority."""
    dem, dt_out = shipped("config.yaml")
    runs = {(p["fill"], p["beta"]): sweep.run_params(dem, p, dt_out) for p in sweep.points(dem)}
    prio = {k: sweep.priority(p, float(dem["throughput"])) for k, p in runs.items()}
    assert prio[0.5, 0.0] == prio[0.5, 7.5] > prio[0.26, 0.0] == prio[0.26, 7.5] >= 1
    p = runs[0.5, 7.5]
    assert prio[0.5, 7.5] == round(p.particle_number() * sweep.steps(p) / float(dem["throughput"]) / 60)
    tiny = sweep.run_params({**dem, "run": {**dem["run"], "n_particles": 10}}, sweep.points(dem)[0], dt_out)
    assert sweep.priority(tiny, float(dem["throughput"])) == 1  # never 0: every DEM run outranks the light jobs


def test_a_retry_gets_a_longer_time_limit():
    dem, dt_out = shipped("config.yaml")
    p = sweep.run_params(dem, sweep.points(dem)[0], dt_out)
    first = sweep.time_limit_min(p, float(dem["throughput"]))
    assert first * 60 >= 2 * sweep.runtime_s(p, float(dem["throughput"])) > (first - 1) * 60
    assert sweep.time_limit_min(p, float(dem["throughput"]), attempt=3) == 3 * first


def test_the_run_stamp_leaves_out_the_analysis_and_the_analysis_stamp_has_it(monkeypatch):
    seen = {}
    monkeypatch.setattr(sweep, "sources_stamp", lambda *names: seen.setdefault(len(seen), names) and str(len(seen)))
    sweep.run_code()
    sweep.analysis_code()
    run, analysis = seen[0], seen[1]
    assert "dem/simulate.py" in run and "dem/forces.py" in run and "dem/__init__.py" in run
    assert not {"dem/analysis.py", "dem/rmsd.py", "dem/plots.py"} & set(run)
    assert {"dem/analysis.py", "dem/rmsd.py", "dem/surface.py", "dem/plots.py", "points"} <= set(analysis)
    # the run's code, module by module: a new module of rotdisp.dem must be given its role in
    # rotdisp.kernelcache.MODULE_ROLES, or every user's DEM runs would rerun (and Snakemake delete
    # their trajectories first) for an edit of the analysis
    assert sorted(m for m in run if m.startswith("dem/")) == [
        f"dem/{m}.py"
        for m in (
            "__init__", "checkpoint", "cli", "contact", "drum", "engine", "forces", "gpu", "gpu_kernels",
            "insert", "integrate", "neighbour", "observables", "output", "params", "simulate", "state", "walls",
        )
    ]  # fmt: skip


@pytest.mark.parametrize(
    "change, message",
    [
        ({"calibration": {"t_max": -1}}, "dem.calibration.t_max = -1 s is outside the allowed range [0.12, inf) s"),
        ({"calibration": {"t_max": 0.05}}, "dem.calibration.t_max = 0.05 s is outside the allowed range"),
        ({"run": {"n_particles": 10**6}}, "n_particles = 1000000 is out of range: at most 2019 spheres fit the drum"),
        (
            {"run": {"n_particles": 300}, "grid": {"fill": [0.7]}},
            "grid.fill = 0.7 is outside the allowed range [0.01, 0.6]",
        ),
    ],
)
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


def test_the_wall_as_a_grid_axis_runs_each_point_with_either_wall_and_the_same_seed():
    dem, dt_out = shipped("config.yaml")
    walls = {**dem, "grid": {**dem["grid"], "rougheners": [52, 0]}}
    assert sweep.dims(dem) == ("fill", "beta", "length") and sweep.dims(walls, "cal") == (
        "fill",
        "length",
        "rougheners",
    )
    plain, both = sweep.points(dem), sweep.points(walls)
    assert len(both) == 2 * len(plain) and {p["rougheners"] for p in both} == {0.0, 52.0}
    assert sweep.calibration_grid(walls) == {"fill": [0.26, 0.5], "length": [0.012], "rougheners": [52, 0]}
    for p in plain:
        runs = [sweep.run_params(walls, {**p, "rougheners": n}, dt_out) for n in (0, 52)]
        assert [r.n_rougheners for r in runs] == [0, 52]
        assert runs[0].seed == runs[1].seed == sweep.run_params(dem, p, dt_out).seed  # common random numbers
        assert "--n-rougheners 0" in sweep.options(runs[0])
    assert sweep.check_points(walls, dt_out) == []
    # the wall is set by the grid or by run, not both; a wall the DEM refuses is named per point
    twice = {**walls, "run": {**walls["run"], "n_rougheners": 52}}
    assert sweep.check_points(twice, dt_out) == [
        "dem.run.n_rougheners: the wall is an axis of dem.grid (rougheners); set it there only"
    ]
    one_line = {**walls, "grid": {**walls["grid"], "rougheners": [1]}}
    bad = sweep.check_points(one_line, dt_out)
    assert len(bad) == 4 and all("rougheners=1.0" in b and "n_rougheners = 1" in b for b in bad)


def test_the_dem_runs_in_the_cylinder_of_the_monte_carlo_and_nowhere_else():
    """The DEM once took radius and rps from dem.run (Table 1 by default) while the calibration and
    the matched and measured Monte Carlo used the cylinder block: a `cylinder: {rps: 0.1}` compared a
    DEM at 1/12 rev/s with a Monte Carlo at 0.1 rev/s without a word. Now both come from the cylinder,
    and dem.run refuses them."""
    dem, dt_out = shipped("config.yaml")
    point = sweep.points(dem)[0]
    p = sweep.run_params(dem, point, dt_out, cylinder={"radius": 0.06, "rps": 0.1})
    assert (p.radius, p.rps) == (0.06, 0.1) and "--radius 0.06" in sweep.options(p) and "--rps 0.1" in sweep.options(p)
    shipped_cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    default = sweep.run_params(dem, point, dt_out, cylinder=shipped_cfg["cylinder"])
    assert default == sweep.run_params(dem, point, dt_out)  # the shipped cylinder is Table 1's: no rerun of a run
    for key, value in (("rps", 0.1), ("radius", 0.06)):
        bad = sweep.check_points({**dem, "run": {**dem["run"], key: value}}, dt_out, cylinder=shipped_cfg["cylinder"])
        assert bad == [
            f"dem.run.{key}: the drum of both models is the cylinder block (cylinder.{key}); set it there only"
        ]
    # a cylinder the DEM refuses is named per point before any job
    bad = sweep.check_points(dem, dt_out, cylinder={"radius": 0.01, "rps": 1 / 12})
    assert len(bad) == 4 and all("radius" in b for b in bad)
