"""The one registry of the sweep's figures: name -> function, the inputs it needs, its caption.

:data:`FIGURES` maps the file stem the workflow writes under ``results/figures/`` to a
:class:`FigureSpec`; :func:`draw` draws any of them, :func:`draw_all` a whole plan in one process
(one job: the interpreter and matplotlib start once, the cube is read once); :func:`plan` says
which figures a sweep draws, at which conditions, from which of its points.

A figure's inputs are of three kinds (:data:`INPUT_KINDS`): ``cube``, the results cube (a path
or a Dataset); ``points``, DEM point files; ``trajectory``, one DEM trajectory. :func:`plan`
returns them as DEM grid points, which the workflow turns into its file names.

The wall: where the sweep has the DEM's wall as an axis (``rougheners``,
:data:`rotdisp.points.grid.WALL_DIMS`), a figure draws one wall, the roughened one (the largest
number of lines; the condition ``rougheners`` of its job, by which :func:`draw` selects the cube),
unless its spec draws both (:attr:`FigureSpec.both_walls`: smooth against roughened).

The figure functions live in :mod:`rotdisp.cube.figures` (the Monte Carlo, Figs. 3-5 and Eq. 12),
:mod:`rotdisp.cube.kiln_figures` (the kiln's residence times and Peclet numbers),
:mod:`rotdisp.cube.study_figures` (the open questions: against the fill),
:mod:`rotdisp.cube.dem_figures` and :mod:`rotdisp.cube.dem_maps` (the DEM, Figs. 4, 6, 7),
:mod:`rotdisp.cube.dem_layer` (the DEM's flowing layer); the
registry names them by module and function and imports them when a figure is drawn, because
importing matplotlib and the DEM analysis costs ~1 s that the workflow's parse (which only
plans) should not pay.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import xarray as xr

from rotdisp import paper
from rotdisp.points.grid import WALL_DIMS, canonical_value

#: the kinds of input a figure may need (module docstring)
INPUT_KINDS = ("cube", "points", "trajectory")
#: the condition that picks a figure's wall, and the cube's axis it selects (module docstring)
WALL = WALL_DIMS[0]


@dataclass(frozen=True)
class FigureSpec:
    """One figure: ``module.function(**inputs, **conditions)`` returns its matplotlib Figure."""

    module: str  #: module of :mod:`rotdisp.cube` that defines it
    function: str  #: its name there
    inputs: tuple[str, ...]  #: the kinds of input it needs (:data:`INPUT_KINDS`)
    caption: str  #: stem of its report caption, ``workflow/report/<caption>.rst``
    category: str  #: report category
    label: str  #: report label
    #: the function (``module.function``) and caption when the sweep has the DEM, which the figure
    #: then draws too
    function_with_dem: str | None = None
    caption_with_dem: str | None = None
    #: it draws the smooth against the roughened wall where the cube has the wall as an axis
    both_walls: bool = False

    def load(self, with_dem: bool = False) -> Callable:
        """The figure function (its variant with the DEM if ``with_dem`` and it has one)."""
        module, function = (
            self.function_with_dem.split(".") if with_dem and self.function_with_dem else (self.module, self.function)
        )
        return getattr(importlib.import_module(f"rotdisp.cube.{module}"), function)


def _mc(function: str, caption: str, label: str, **kw) -> FigureSpec:
    return FigureSpec("figures", function, ("cube",), caption, "Monte Carlo", label, **kw)


def _dem(module: str, function: str, inputs: tuple[str, ...], label: str) -> FigureSpec:
    return FigureSpec(module, function, inputs, function, "DEM", label)


#: every figure of the workflow: file stem -> :class:`FigureSpec`
FIGURES = {
    "rmsd_mc_perfect": _mc("rmsd_perfect", "rmsd_mc_perfect", "Fig. 3: perfect mixing"),
    "rmsd_mc_collisional": _mc("rmsd_collisional", "rmsd_mc_collisional", "Fig. 4: collisional dispersion"),
    "rmsd_mc_nomix": _mc("rmsd_nomix", "rmsd_mc_nomix", "Fig. 5: no mixing"),
    # the Monte Carlo's collapse, with the DEM at its measured gamma when the sweep has the DEM
    "collapse": _mc(
        "collapse",
        "collapse",
        "Eq. 12: scaling collapse",
        function_with_dem="dem_figures.collapse_with_dem",
        caption_with_dem="collapse_with_dem",
    ),
    # the kiln's residence times (rotdisp.cube.kiln_figures)
    "rtd": FigureSpec("kiln_figures", "rtd", ("cube",), "rtd", "Kiln", "RTD against the axial dispersion model"),
    "peclet": FigureSpec("kiln_figures", "peclet", ("cube",), "peclet", "Kiln", "Peclet number against kiln length"),
    "dispersion_share": FigureSpec(
        "kiln_figures", "dispersion_share", ("cube",), "dispersion_share", "Kiln", "Geometric against collisional"
    ),
    "rmsd_dem_vs_mc": _dem("dem_figures", "rmsd_dem_vs_mc", ("cube",), "rmsd_dem_vs_mc"),
    "rmsd_dem_vs_nomix": _dem("dem_figures", "rmsd_dem_vs_nomix", ("cube",), "rmsd_dem_vs_nomix"),
    "sigma_calibration": _dem("dem_figures", "sigma_calibration", ("cube",), "sigma_calibration"),
    "axial_velocity": _dem("dem_figures", "axial_velocity", ("cube",), "axial_velocity"),
    "displacement_map": _dem("dem_maps", "displacement_map", ("points",), "displacement_map"),
    "snapshot": _dem("dem_maps", "snapshot", ("trajectory",), "snapshot"),
    "length_independence": _dem("dem_figures", "length_independence", ("cube",), "length_independence"),
    "passages": _dem("dem_layer", "passages", ("cube",), "passages"),
    "layer_profile": _dem("dem_layer", "layer_profile", ("cube",), "layer_profile"),
    "fill_dependence": FigureSpec(
        "study_figures",
        "fill_dependence",
        ("cube",),
        "fill_dependence",
        "DEM",
        "sigma_cal, gamma_dem, oscillations",
        both_walls=True,
    ),
    "landing_correlation": FigureSpec(
        "study_figures",
        "landing_correlation",
        ("cube",),
        "landing_correlation",
        "DEM",
        "corr(w1, w2) against the fill",
        both_walls=True,
    ),
}


@dataclass(frozen=True)
class FigureJob:
    """One figure of a sweep's plan: which, from what, at which conditions, with which caption."""

    name: str  #: key of :data:`FIGURES`
    inputs: Mapping[str, object]  #: kind -> None (the cube), a list of DEM points, or one DEM point
    conditions: Mapping[str, object] = field(default_factory=dict)  #: the function's keyword arguments
    caption: str = ""  #: stem of the report caption
    with_dem: bool = False  #: draw the figure's variant with the DEM (:attr:`FigureSpec.function_with_dem`)

    @property
    def spec(self) -> FigureSpec:
        """The figure's entry of :data:`FIGURES`."""
        return FIGURES[self.name]


def _on_grid(grid: Mapping[str, Sequence], needs: Mapping) -> bool:
    """Whether every value of ``needs`` (one value, or a list of values, per axis) is on the grid."""
    values = {d: {canonical_value(d, v) for v in grid[d]} for d in needs}
    wanted = {d: v if isinstance(v, (list, tuple)) else [v] for d, v in needs.items()}
    return all(canonical_value(d, x) in values[d] for d, xs in wanted.items() for x in xs)


def plan(
    models: Sequence[str], grid: Mapping[str, Sequence], figures: Mapping, dem_points: Sequence[Mapping] = ()
) -> tuple[list[FigureJob], list[str]]:
    """The figures of a sweep, and a note for each one skipped.

    ``models``: the sweep's models; ``grid``: its Monte Carlo grid (value lists); ``figures``: the
    conditions ``beta``, ``gamma`` [degree], ``sigma_collisional`` [1]; ``dem_points``: the DEM's
    grid points (fill, beta, length), the horizontal drum included. A Monte Carlo figure whose
    values are not on the grid is skipped with a note; the DEM's figures are drawn at
    ``figures.beta`` if the DEM ran it (else its largest beta), Fig. 6 for the fullest drum and the
    longest cell, the comparison of both mixing hypotheses at fill 0.5 (else the largest fill).
    """
    with_dem = "dem" in models
    jobs, notes = [], []
    if "mc" in models:
        conditions_paper = {"beta": figures["beta"], "gamma": figures["gamma"]}
        mc = {
            "rmsd_mc_perfect": (dict(conditions_paper, mixing="perfect", sigma=0.0), conditions_paper),
            "rmsd_mc_collisional": (
                dict(conditions_paper, mixing="perfect", sigma=figures["sigma_collisional"]),
                dict(conditions_paper, sigma=figures["sigma_collisional"]),
            ),
            "rmsd_mc_nomix": (dict(conditions_paper, mixing="none", sigma=0.0), conditions_paper),
            "collapse": ({"sigma": 0.0}, {"sigma": 0.0}),
        }
        for name, (needs, conditions) in mc.items():
            spec = FIGURES[name]
            if _on_grid(grid, needs):
                dem = with_dem and spec.function_with_dem is not None
                jobs.append(
                    FigureJob(
                        name, {"cube": None}, conditions, spec.caption_with_dem if dem else spec.caption, with_dem=dem
                    )
                )
            else:
                notes.append(f"figure {name} skipped: it needs {needs} on the grid (see figures: in the config)")
        share = dict(conditions_paper, sigma=figures["sigma_collisional"])
        kiln = {
            "rtd": (conditions_paper, conditions_paper),
            "peclet": ({"gamma": figures["gamma"]}, {"gamma": figures["gamma"]}),
            "dispersion_share": (dict(share, sigma=[0.0, figures["sigma_collisional"]]), share),
        }
        for name, (needs, conditions) in kiln.items():
            if _on_grid(grid, needs):
                jobs.append(FigureJob(name, {"cube": None}, conditions, FIGURES[name].caption))
            else:
                notes.append(f"figure {name} skipped: it needs {needs} on the grid (see figures: in the config)")
    if with_dem and dem_points:
        betas = sorted(
            {float(p["beta"]) for p in dem_points if float(p["beta"]) != paper.BETA_HORIZONTAL}
            or {float(p["beta"]) for p in dem_points}
        )
        beta = float(figures["beta"]) if float(figures["beta"]) in betas else betas[-1]
        fills = sorted({float(p["fill"]) for p in dem_points})
        lengths = sorted({float(p["length"]) for p in dem_points})
        # the wall of the one-wall figures: the roughened one (module docstring)
        wall = max((float(p[WALL]) for p in dem_points if WALL in p), default=None)
        at_wall = {} if wall is None else {WALL: wall}
        dem_points = [p for p in dem_points if wall is None or float(p[WALL]) == wall]
        cube = {"cube": None}
        dem = [
            ("rmsd_dem_vs_mc", cube, {"beta": beta}),
            ("rmsd_dem_vs_nomix", cube, {"beta": beta, "fill": 0.5 if 0.5 in fills else fills[-1]}),
            ("sigma_calibration", cube, {}),
            ("axial_velocity", cube, {}),
            ("passages", cube, {"beta": beta}),
            ("layer_profile", cube, {"beta": beta}),
            ("displacement_map", {"points": [p for p in dem_points if float(p["beta"]) == beta]}, {"beta": beta}),
            ("snapshot", {"trajectory": {"fill": fills[-1], "beta": beta, "length": lengths[-1], **at_wall}}, {}),
        ]
        if len(lengths) >= 2:
            dem.append(("length_independence", cube, {"beta": beta}))
        if len(fills) >= 2:
            dem.append(("fill_dependence", cube, {"beta": beta}))
            dem.append(("landing_correlation", cube, {"beta": beta}))
        jobs += [FigureJob(name, inputs, conditions, FIGURES[name].caption) for name, inputs, conditions in dem]
        jobs = [
            replace(job, conditions={**job.conditions, **at_wall})
            if (job.spec.category == "DEM" or job.with_dem) and not job.spec.both_walls
            else job
            for job in jobs
        ]
    return jobs, notes


def draw(name: str, output: str | os.PathLike, *, with_dem: bool = False, **inputs) -> Path:
    """Draw figure ``name`` of :data:`FIGURES` (its variant with the DEM if ``with_dem``) from
    ``inputs`` (its inputs by kind, and its conditions; ``cube`` may be a path, loaded here) and save
    it atomically to ``output`` with the umask's mode (:func:`rotdisp.io.save_figure`)."""
    if name not in FIGURES:
        raise ValueError(f"figure = {name!r} is not one of {sorted(FIGURES)}")
    spec = FIGURES[name]
    cube = inputs.get("cube")
    if cube is not None and not isinstance(cube, xr.Dataset):
        with xr.open_dataset(cube) as ds:
            inputs["cube"] = cube = ds.load()
    wall = inputs.pop(WALL, None)
    if cube is not None and WALL in cube.dims and not spec.both_walls:  # one wall (module docstring)
        inputs["cube"] = cube.sel({WALL: float(cube[WALL].max()) if wall is None else float(wall)})
    from rotdisp.cube.figures import save  # with the figure functions: matplotlib (module docstring)

    return save(spec.load(with_dem)(**inputs), output)


#: the figures of the :func:`draw_all` in progress, read by its forked workers (:func:`_draw_task`)
_TASKS: list[tuple] = []


def _draw_task(index: int) -> str | None:
    """Draw task ``index`` of :data:`_TASKS`; its error as one line, or None."""
    name, output, with_dem, kwargs = _TASKS[index]
    try:
        draw(name, output, with_dem=with_dem, **kwargs)
    except (ValueError, KeyError, OSError) as err:
        return f"{name}: {type(err).__name__}: {err}"
    return None


def draw_all(
    jobs: Sequence[Mapping], inputs: Mapping[str, object], outputs: Mapping[str, str | os.PathLike], workers: int = 1
) -> None:
    """Draw every figure of a plan in one job: ``jobs`` are ``{"name", "conditions", "with_dem"}``
    mappings (a :class:`FigureJob`'s fields, e.g. from JSON), ``inputs`` the files of each input
    kind (``cube``: a path; ``points``/``trajectory`` of figure ``name``: under ``"<name>.<kind>"``),
    ``outputs`` figure name -> PNG path. The cube is read once, before ``workers`` > 1 processes are
    forked to draw the figures side by side (the imports and the cube are then paid once, not per
    figure). Every figure is attempted; a ``RuntimeError`` lists those that failed, with their
    errors, after the others are written."""
    cube = inputs.get("cube")
    if cube is not None and not isinstance(cube, xr.Dataset):
        with xr.open_dataset(cube) as ds:
            cube = ds.load()
    _TASKS[:] = [
        (
            job["name"],
            outputs[job["name"]],
            job.get("with_dem", False),
            {
                **{k: cube if k == "cube" else inputs[f"{job['name']}.{k}"] for k in FIGURES[job["name"]].inputs},
                **job.get("conditions", {}),
            },
        )
        for job in jobs
    ]
    try:
        if workers > 1 and len(_TASKS) > 1 and "fork" in multiprocessing.get_all_start_methods():
            with multiprocessing.get_context("fork").Pool(min(workers, len(_TASKS))) as pool:
                errors = pool.map(_draw_task, range(len(_TASKS)), chunksize=1)
        else:
            errors = [_draw_task(i) for i in range(len(_TASKS))]
    finally:
        _TASKS.clear()
    failed = [e for e in errors if e]
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(jobs)} figures failed:\n" + "\n".join(failed))
