"""The one figure registry (rotdisp.cube.registry): every figure's function, inputs and caption; the
plan a sweep draws; one job drawing a whole plan."""

from pathlib import Path

import pytest
import xarray as xr
import yaml

from rotdisp import cube
from rotdisp.cube import dem_figures, figures, registry
from rotdisp.montecarlo import simulate
from rotdisp.sweep import dem as dem_sweep

REPO = Path(__file__).resolve().parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_every_figure_has_a_function_known_inputs_and_a_caption_file():
    for name, spec in registry.FIGURES.items():
        assert callable(spec.load()), name
        assert spec.inputs and set(spec.inputs) <= set(registry.INPUT_KINDS), name
        for caption in filter(None, (spec.caption, spec.caption_with_dem)):
            assert (REPO / "workflow" / "report" / f"{caption}.rst").is_file(), (name, caption)


def default_plan():
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    return registry.plan(config["models"], config["grid"], config["figures"], dem_sweep.points(config["dem"]))


def test_the_default_plan_draws_every_figure_once_at_the_papers_conditions():
    jobs, notes = default_plan()
    assert notes == []
    by_name = {j.name: j for j in jobs}
    assert len(by_name) == len(jobs)
    assert set(by_name) == set(registry.FIGURES) - {"length_independence"}  # one L in the default
    assert by_name["rmsd_mc_collisional"].conditions == {"beta": 7.5, "gamma": 28.0, "sigma": 0.055}
    assert by_name["rmsd_dem_vs_nomix"].conditions == {"beta": 7.5, "fill": 0.5}
    assert by_name["collapse"].caption == "collapse_with_dem"  # the sweep has the DEM
    assert by_name["snapshot"].inputs == {"trajectory": {"fill": 0.5, "beta": 7.5, "length": 0.012}}
    assert [p["fill"] for p in by_name["displacement_map"].inputs["points"]] == [0.26, 0.5]
    assert all(p["beta"] == 7.5 for p in by_name["displacement_map"].inputs["points"])


def test_a_plan_skips_figures_off_the_grid_with_a_note_and_adds_length_independence_for_two_lengths():
    grid = {"fill": [0.26], "beta": [5.0], "gamma": [28.0], "mixing": ["perfect"], "sigma": [0.0]}
    figures = {"beta": 7.5, "gamma": 28.0, "sigma_collisional": 0.055}
    jobs, notes = registry.plan(["mc"], grid, figures)
    # peclet needs gamma only; rtd and dispersion_share beta 7.5 too
    assert [j.name for j in jobs] == ["collapse", "peclet"] and jobs[0].caption == "collapse"
    assert len(notes) == 5 and all("skipped" in n for n in notes)
    dem = [{"fill": 0.26, "beta": b, "length": L} for b in (0.0, 5.0) for L in (0.012, 0.021)]
    jobs, _ = registry.plan(["mc", "dem"], grid, figures, dem)
    by_name = {j.name: j for j in jobs}
    assert by_name["length_independence"].conditions == {"beta": 5.0}  # 7.5 not run: the largest beta
    assert by_name["snapshot"].inputs["trajectory"] == {"fill": 0.26, "beta": 5.0, "length": 0.021}


@pytest.fixture(scope="module")
def mc_cube():
    grid = dict(fill=[0.26, 0.5], beta=[7.5], gamma=[28.0], mixing=["perfect", "none"], sigma=[0.0])
    runs = [
        (p, simulate(**p, particles=200, seed=cube.point_seed(5, p), t_end=6.0, dt_out=0.5))
        for p in cube.grid_points(grid)
    ]
    return cube.combine({"mc": cube.gather(runs, "mc")})


def test_draw_all_draws_a_plan_from_one_cube_and_names_every_figure_that_failed(mc_cube, tmp_path):
    jobs = [
        {"name": "rmsd_mc_perfect", "conditions": {"beta": 7.5, "gamma": 28.0}},
        {"name": "rmsd_mc_nomix", "conditions": {"beta": 7.5, "gamma": 28.0}},
    ]
    outputs = {j["name"]: tmp_path / f"{j['name']}.png" for j in jobs}
    registry.draw_all(jobs, {"cube": mc_cube}, outputs)
    for path in outputs.values():
        assert path.read_bytes()[:8] == PNG_SIGNATURE
    bad = jobs + [{"name": "collapse", "conditions": {"sigma": 0.055}}]  # sigma 0.055 is not in this cube
    outputs["collapse"] = tmp_path / "collapse.png"
    with pytest.raises(RuntimeError, match=r"1 of 3 figures failed:\ncollapse: ValueError: sigma = 0.055"):
        registry.draw_all(bad, {"cube": mc_cube}, outputs)
    assert not outputs["collapse"].exists()


def test_draw_all_with_two_workers_writes_the_same_figures_and_the_same_failures(mc_cube, tmp_path):
    """Forked workers draw the plan side by side: the same PNG bytes as one process, the same error."""
    jobs = [
        {"name": "rmsd_mc_perfect", "conditions": {"beta": 7.5, "gamma": 28.0}},
        {"name": "rmsd_mc_nomix", "conditions": {"beta": 7.5, "gamma": 28.0}},
        {"name": "collapse", "conditions": {"sigma": 0.055}},
    ]  # not in this cube: fails
    out = {}
    for workers in (1, 2):
        outputs = {j["name"]: tmp_path / f"{workers}" / f"{j['name']}.png" for j in jobs}
        (tmp_path / f"{workers}").mkdir()
        with pytest.raises(RuntimeError, match=r"1 of 3 figures failed:\ncollapse: ValueError: sigma = 0.055"):
            registry.draw_all(jobs, {"cube": mc_cube}, outputs, workers=workers)
        out[workers] = {p.name: p.read_bytes() for p in (tmp_path / f"{workers}").iterdir()}
    assert sorted(out[2]) == ["rmsd_mc_nomix.png", "rmsd_mc_perfect.png"] and out[2] == out[1]


def test_collapse_has_a_variant_with_the_dem_that_the_plan_picks_when_the_sweep_has_the_dem(mc_cube):
    spec = registry.FIGURES["collapse"]
    assert spec.load() is figures.collapse and spec.load(with_dem=True) is dem_figures.collapse_with_dem
    assert spec.load(with_dem=True) is not spec.load()
    grid = {"fill": [0.26], "beta": [7.5], "gamma": [28.0], "mixing": ["perfect"], "sigma": [0.0]}
    figs = {"beta": 7.5, "gamma": 28.0, "sigma_collisional": 0.055}
    jobs = {j.name: j for j in registry.plan(["mc"], grid, figs)[0]}
    assert not jobs["collapse"].with_dem and not any(j.with_dem for j in jobs.values())
    jobs = {j.name: j for j in registry.plan(["mc", "dem"], grid, figs, [dict(fill=0.26, beta=7.5, length=0.012)])[0]}
    assert jobs["collapse"].with_dem and [n for n, j in jobs.items() if j.with_dem] == ["collapse"]
    fig = spec.load()(mc_cube)
    assert len(fig.axes) == 4  # the Monte Carlo's own: 2 mixing x 2 fill panels


def test_with_the_wall_as_an_axis_the_one_wall_figures_draw_the_roughened_wall(tmp_path):
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    dem = {**config["dem"], "grid": {**config["dem"]["grid"], "rougheners": [0, 52]}}
    jobs, _ = registry.plan(config["models"], config["grid"], config["figures"], dem_sweep.points(dem))
    by_name = {j.name: j for j in jobs}
    assert by_name["snapshot"].inputs == {"trajectory": {"fill": 0.5, "beta": 7.5, "length": 0.012, "rougheners": 52.0}}
    assert {p["rougheners"] for p in by_name["displacement_map"].inputs["points"]} == {52.0}
    assert by_name["rmsd_dem_vs_mc"].conditions == {"beta": 7.5, "rougheners": 52.0}
    assert by_name["collapse"].conditions == {"sigma": 0.0, "rougheners": 52.0}  # its DEM variant
    for name in ("fill_dependence", "landing_correlation"):  # smooth against roughened
        assert registry.FIGURES[name].both_walls and by_name[name].conditions == {"beta": 7.5}
    assert "rougheners" not in by_name["rtd"].conditions


def test_draw_selects_the_wall_of_a_one_wall_figure(monkeypatch, tmp_path):
    seen = {}

    def fake(cube, **kw):
        seen["dims"] = dict(cube.sizes)
        return figures.new_figure(1, 1)[0]

    c = xr.Dataset({"x": (("rougheners",), [1.0, 2.0])}, coords={"rougheners": [0.0, 52.0]})
    monkeypatch.setattr(registry.FigureSpec, "load", lambda self, with_dem=False: fake)
    registry.draw("sigma_calibration", tmp_path / "a.png", cube=c, rougheners=0.0)
    assert "rougheners" not in seen["dims"]
    registry.draw("fill_dependence", tmp_path / "b.png", cube=c, beta=7.5)
    assert seen["dims"] == {"rougheners": 2}
