r"""The point contract: what the file of one grid point of any model must hold.

Every model writes one NetCDF file per grid point (the Monte Carlo from
:func:`rotdisp.montecarlo.simulate`, the DEM from :func:`rotdisp.dem.analysis.point_dataset`);
the cube (:mod:`rotdisp.cube.gather`) and the calibration (:mod:`rotdisp.sweep.calibrate`) accept
only files that satisfy the model's :class:`PointContract` in :data:`CONTRACTS`:

- global attributes: ``model`` (the contract's ``model_attr``), ``Conventions``,
  ``rotdisp_version``, ``parameters`` (JSON of every input), ``dt_out`` [s], one attribute per
  axis the model spans (its value at this point: the point is read from the file, never from the
  file's name), and the model's run-wide constants;
- the time grid: coordinate ``t`` [s] equal to t_j = j dt_out, j = 0 .. M (to a relative
  :data:`TIME_RTOL` of dt_out). Every model of a sweep uses the same dt_out, so their t values
  coincide and the cube's ``t`` is the longest model's grid; a model with a shorter window (the
  DEM's segments) is NaN after its last lag;
- variables on ``t`` (the RMSD of Eq. 2 [m^2], the mean displacement [m], their standard errors)
  and, for the DEM, scalars measured from the run (its angle of repose, fill, axial velocity, the
  flowing layer's figures: :data:`LAYER_SCALARS`) and variables on dims of their own with
  coordinates every point shares (the landing densities, the velocity profile:
  :data:`LAYER_FIELDS`; the residence-time files' kiln length and theta = t / t_p), each with the
  declared ``units`` and a ``long_name``, every coordinate too. A model without the time grid
  (``timed`` False: the residence times) has neither ``t`` nor ``dt_out``.

A file that breaks the contract is refused with a message naming the file and everything that is
wrong with it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp.points.grid import GRID_DIMS, MODEL_DIMS, OPTIONAL_DIMS, STRING_DIMS, canonical_point, time_grid

#: a point file's t must equal j dt_out to this fraction of dt_out
TIME_RTOL = 1e-9
#: global attributes every point file carries (besides its axes and the model's constants)
COMMON_ATTRS = ("model", "Conventions", "rotdisp_version", "parameters", "dt_out")
#: variables on ``t`` of every model: name -> units
SERIES = {"rmsd": "m2", "mean_dz": "m", "rmsd_se": "m2", "mean_dz_se": "m"}


@dataclass(frozen=True)
class PointContract:
    """What a point file of one model holds; :meth:`check` validates a Dataset against it."""

    model: str  #: short name, the suffix of the model's cube variables (``rmsd_<model>``)
    model_attr: str  #: value of the file's ``model`` attribute
    title: str  #: the model's name in the cube's long names
    dims: tuple[str, ...]  #: the grid axes its points span (inputs), from :data:`rotdisp.points.grid.MODEL_DIMS`
    series: Mapping[str, str]  #: variables on t: name -> units
    scalars: Mapping[str, str] = field(default_factory=dict)  #: measured scalars: name -> units
    constants: tuple[str, ...] = ()  #: run-wide attributes that must agree between points
    cube_names: Mapping[str, str] = field(default_factory=dict)  #: cube names other than ``<v>_<model>``
    #: variables on dims of their own (not t), with coordinates shared by every point: name -> (dims, units);
    #: in the cube on the model's axes and those dims
    fields: Mapping[str, tuple[tuple[str, ...], str]] = field(default_factory=dict)
    #: numeric attributes that differ between points, stacked as ``<a>_<model>`` on the model's axes:
    #: name -> (units, long_name)
    stacked: Mapping[str, tuple[str, str]] = field(default_factory=dict)
    timed: bool = True  #: the file has the sweep's time grid ``t`` and ``dt_out``

    @property
    def common_attrs(self) -> tuple[str, ...]:
        """The global attributes of :data:`COMMON_ATTRS` this model's files carry (no dt_out if untimed)."""
        return COMMON_ATTRS if self.timed else tuple(a for a in COMMON_ATTRS if a != "dt_out")

    @property
    def optional_dims(self) -> tuple[str, ...]:
        """The axes its points span besides :attr:`dims` where the sweep sweeps them, read from the
        file's attribute of that name when it has one (:data:`rotdisp.points.grid.OPTIONAL_DIMS`)."""
        return OPTIONAL_DIMS.get(self.model, ())

    def cube_name(self, variable: str) -> str:
        """The name of a point file's variable in the cube."""
        return self.cube_names.get(variable, f"{variable}_{self.model}")

    @property
    def variables(self) -> dict[str, tuple[tuple[str, ...], str]]:
        """Every required variable: name -> (dims, units)."""
        return {
            **{v: (("t",), u) for v, u in self.series.items()},
            **{v: ((), u) for v, u in self.scalars.items()},
            **dict(self.fields),
        }

    def problems(self, ds: xr.Dataset) -> list[str]:
        """Everything about ``ds`` that breaks this contract (empty list: it complies)."""
        out = []
        if ds.attrs.get("model") != self.model_attr:
            out.append(f"attribute model = {ds.attrs.get('model')!r}, expected {self.model_attr!r}")
        missing = [a for a in self.common_attrs + self.dims + self.constants + tuple(self.stacked) if a not in ds.attrs]
        if missing:
            out.append(f"global attribute(s) {missing} missing")
        for name, (dims, units) in self.variables.items():
            if name not in ds.variables:
                out.append(f"variable {name!r} missing")
                continue
            v = ds[name]
            if v.dims != dims:
                out.append(f"variable {name!r} has dims {v.dims}, expected {dims}")
            if v.attrs.get("units") != units:
                out.append(f"variable {name!r} has units {v.attrs.get('units')!r}, expected {units!r}")
            if not v.attrs.get("long_name"):
                out.append(f"variable {name!r} has no long_name")
        for c in sorted({d for dims, _ in self.fields.values() for d in dims}):
            if c not in ds.coords:
                out.append(f"coordinate {c!r} missing")
            elif not (ds[c].attrs.get("units") and ds[c].attrs.get("long_name")):
                out.append(f"coordinate {c!r} has no units or no long_name")
        if self.timed:
            out += _time_problems(ds)
        return out

    def check(self, ds: xr.Dataset, source: str = "dataset") -> dict[str, float | str]:
        """Raise ``ValueError`` naming ``source`` and every problem unless ``ds`` complies; return
        the grid point it holds (from its attributes, canonical form): its :attr:`dims` and those of
        its :attr:`optional_dims` the file has an attribute for."""
        bad = self.problems(ds)
        if not bad:
            dims = tuple(d for d in GRID_DIMS if d in self.dims or (d in self.optional_dims and d in ds.attrs))
            try:
                return canonical_point({d: _attr_value(d, ds.attrs[d]) for d in dims}, dims)
            except ValueError as err:
                bad = [str(err)]
        raise ValueError(f"{source}: not a {self.title} point file: " + "; ".join(bad))


def _attr_value(dim: str, value):
    if dim in STRING_DIMS:
        return str(value)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"attribute {dim} = {value!r} is not a number") from None


def _time_problems(ds: xr.Dataset) -> list[str]:
    if "t" not in ds.coords:
        return ["coordinate 't' missing"]
    if ds["t"].attrs.get("units") != "s":
        return [f"coordinate 't' has units {ds['t'].attrs.get('units')!r}, expected 's'"]
    try:
        dt = float(ds.attrs["dt_out"])
    except (KeyError, TypeError, ValueError):
        return []  # reported with the attributes
    if not (math.isfinite(dt) and dt > 0):
        return [f"dt_out = {ds.attrs['dt_out']!r} is not a positive time"]
    t = np.asarray(ds["t"].values, dtype=np.float64)
    if t.size < 1 or not np.allclose(t, time_grid(dt, t.size), rtol=0.0, atol=TIME_RTOL * dt):
        return [f"t is not the grid j dt_out, j = 0 .. {t.size - 1}, with dt_out = {dt!r} s"]
    return []


#: each model's point files: model name -> (their ``model`` attribute, the model's name in the cube's
#: long names), in the order the cube gathers them
MODEL_NAMES = {
    "mc": ("montecarlo", "Monte Carlo model"),
    "dem": ("dem", "DEM"),
    "cal": ("calibration", "sigma calibration on the horizontal drum"),
    "mc_matched": ("montecarlo_matched", "Monte Carlo matched to the DEM"),
    "mc_measured": ("montecarlo_measured", "Monte Carlo with the DEM's measured avalanche"),
    "p_fit": ("mixing_fit", "partial mixing fitted to the DEM's RMSD"),
    "rtd": ("montecarlo_rtd", "Monte Carlo residence times"),
    "rtd_measured": ("montecarlo_measured_rtd", "residence times of the Monte Carlo with the DEM's measured avalanche"),
}


def model_contract(model: str, *, dims: tuple[str, ...] | None = None, **spec) -> PointContract:
    """The contract of ``model``: its files' attribute and title from :data:`MODEL_NAMES`, its axes
    ``dims`` (default :data:`rotdisp.points.grid.MODEL_DIMS` [model]) and the :class:`PointContract`
    fields ``spec``."""
    model_attr, title = MODEL_NAMES[model]
    return PointContract(model, model_attr, title, MODEL_DIMS[model] if dims is None else dims, **spec)


def fit_contract(
    model: str, *, series: tuple[str, str], fitted: tuple[str, str], constants: tuple[str, ...]
) -> PointContract:
    """The contract of a value fitted on the DEM's points (:mod:`rotdisp.sweep.calibrate`): one
    RMSD series [m^2] on t and the fitted value [1] with its standard error ``<fitted>_err`` [1].
    ``series`` and ``fitted``: (the name in the point file, the name in the cube; the error's is
    the cube name + ``_err``)."""
    (rmsd, rmsd_cube), (value, value_cube) = series, fitted
    return model_contract(
        model,
        series={rmsd: "m2"},
        scalars={value: "1", f"{value}_err": "1"},
        constants=constants,
        cube_names={rmsd: rmsd_cube, value: value_cube, f"{value}_err": f"{value_cube}_err"},
    )


#: the DEM's flowing layer (rotdisp.dem.passages) and its cycles through the bed (rotdisp.dem.cycles):
#: scalars -> units, named as in the cube
LAYER_SCALARS = {
    "passages_dem": "1",
    "passage_corr_dem": "1",
    "transit_time_dem": "s",
    "transit_t0_dem": "s",
    "transit_t0_err_dem": "s",
    "transit_slope_dem": "s m-1",
    "transit_slope_err_dem": "s m-1",
    "transit_excess_dem": "s",
    "transit_excess_t0_dem": "s",
    "transit_excess_t0_err_dem": "s",
    "transit_excess_slope_dem": "s m-1",
    "transit_excess_slope_err_dem": "s m-1",
    "passage_slope_dem": "1",
    "tan_alpha_passage_dem": "1",
    "sigma_passage_dem": "1",
    "sigma_passage_err_dem": "1",
    "passage_chord_dem": "m",
    "passage_dz_dem": "m",
    "avalanche_rate_dem": "s-1",
    "entry_rate_dem": "s-1",
    "passage_velocity_dem": "m s-1",
    "half_chord_dem": "m",
    "layer_fraction_dem": "1",
    "surface_velocity_dem": "m s-1",
    "layer_thickness_dem": "m",
    "shear_rate_dem": "s-1",
    "layer_axial_velocity_dem": "m s-1",
    "bed_axial_velocity_dem": "m s-1",
    "cycles_dem": "1",
    "cycle_time_dem": "s",
    "cycle_time_std_dem": "s",
    "cycle_corr_dem": "1",
    "cycle_excess_dem": "s",
    "cycle_excess_t0_dem": "s",
    "cycle_excess_t0_err_dem": "s",
    "cycle_excess_slope_dem": "s m-1",
    "cycle_excess_slope_err_dem": "s m-1",
    "cycle_slope_dem": "1",
    "sigma_cycle_dem": "1",
    "sigma_cycle_err_dem": "1",
    "cycle_chord_dem": "m",
    "cycle_velocity_dem": "m s-1",
    "cycle_step_intercept_dem": "m",
    "cycle_step_intercept_err_dem": "m",
    "cycle_step_slope_dem": "1",
    "cycle_step_slope_err_dem": "1",
    "cycle_step_spread_dem": "1",
    "cycle_timing_kappa_dem": "s m-1",
    "cycle_timing_noise_dem": "s",
    "cycle_rise_time_dem": "s",
    "cycle_step_width_dem": "s",
    "cycle_rises_dem": "1",
}


def on_dims(groups: Mapping[tuple[str, ...], Mapping[str, str]]) -> dict[str, tuple[tuple[str, ...], str]]:
    """Variables on dims of their own, written by their dims: ``{dims: {name: units}}`` ->
    ``{name: (dims, units)}``, in the order given (a :class:`PointContract`'s ``fields``)."""
    return {name: (dims, units) for dims, names in groups.items() for name, units in names.items()}


#: the flowing layer's figures at each threshold (``*_by_threshold_dem``) and rest time
#: (``*_by_rest_dem``) of the layer criterion: name -> units
LAYER_SENSITIVITY = {
    "passage_corr": "1",
    "transit_time": "s",
    "transit_excess": "s",
    "passage_slope": "1",
    "sigma_passage": "1",
    "layer_fraction": "1",
    "passages": "1",
}
#: ... and its variables on dims of their own: name -> (dims, units)
LAYER_FIELDS = on_dims(
    {
        ("w1_frac", "w2_frac"): {"landing_density": "1", "landing_joint_density": "1", "cycle_landing_density": "1"},
        ("w1_frac",): {"landing_mean_dem": "1", "entry_density_dem": "1", "cycle_landing_mean_dem": "1"},
        ("cycle_hysteresis",): {"cycle_corr_by_hysteresis_dem": "1", "cycle_time_by_hysteresis_dem": "s"},
        ("chord_frac",): {
            "transit_time_binned_dem": "s",
            "passage_dz_binned_dem": "m",
            "passage_count_binned_dem": "1",
        },
        ("layer_depth",): {"velocity_profile_dem": "m s-1", "velocity_profile_count_dem": "1"},
        **{
            (f"layer_{axis}",): {f"{name}_by_{axis}_dem": units for name, units in LAYER_SENSITIVITY.items()}
            for axis in ("threshold", "rest")
        },
    }
)
#: the residence-time file's variables (:mod:`rotdisp.montecarlo.rtd`): name -> (dims, units)
RTD_PROFILES = on_dims(
    {
        ("kiln_length", "theta"): {"rtd": "1"},
        ("kiln_length",): {
            "mean_residence": "s",
            "mean_residence_se": "s",
            "residence_var": "s2",
            "d_ax": "m2 s-1",
            "d_ax_se": "m2 s-1",
            "peclet": "1",
            "peclet_se": "1",
            "exited": "1",
            "plug_time": "s",
        },
        (): {"d_ax_renewal": "m2 s-1"},
    }
)

#: what the point file of every Monte Carlo run holds (the matched ones' too, on their own axes)
MC_SPEC = dict(series={**SERIES, "avalanches": "1"}, constants=("particles", "t_end", "radius", "rps"))
#: the Monte Carlo's point contract
MC_CONTRACT = model_contract("mc", **MC_SPEC)
#: what the point file of every residence-time run holds (the measured Monte Carlo's too, on the DEM's axes)
RTD_SPEC = dict(
    series={}, fields=RTD_PROFILES, constants=("particles", "theta_max", "theta_bins", "radius", "rps"), timed=False
)
#: the point contract of each model, by model name (in the order of :data:`MODEL_NAMES`)
CONTRACTS = {
    "mc": MC_CONTRACT,
    "dem": model_contract(
        "dem",
        series=SERIES,
        scalars={"gamma": "degree", "fill": "1", "axial_velocity": "m s-1", **LAYER_SCALARS},
        fields=LAYER_FIELDS,
        constants=("radius", "rps", "segment", "segments"),
        cube_names={"rmsd_se": "rmsd_dem_err", **{v: v for v in (*LAYER_SCALARS, *LAYER_FIELDS)}},
        stacked={"n_particles": ("1", "number of particles in the periodic cell")},
    ),
    "cal": fit_contract(
        "cal", series=("rmsd_unit", "rmsd_cal_unit"), fitted=("sigma", "sigma_cal"), constants=("particles",)
    ),
    "mc_matched": model_contract("mc_matched", **MC_SPEC),
    "mc_measured": model_contract("mc_measured", **MC_SPEC),
    "p_fit": fit_contract(
        "p_fit", series=("rmsd", "rmsd_mc_p_fit"), fitted=("p_fit", "p_fit"), constants=("particles", "radius", "rps")
    ),
    "rtd": model_contract(
        "rtd",
        dims=MODEL_DIMS["mc"],  # the Monte Carlo's points, each in the kilns of every length
        **RTD_SPEC,
        # the cube's names: the Monte Carlo's residence times, on its axes and the kiln's
        cube_names={v: f"{v}_mc" for v in RTD_PROFILES},
    ),
    # on the DEM's axes and the kiln's, beside the Monte Carlo's rtd_mc, ...
    "rtd_measured": model_contract(
        "rtd_measured", **RTD_SPEC, cube_names={v: f"{v}_mc_measured" for v in RTD_PROFILES}
    ),
}


def open_run(path: str | PathLike) -> xr.Dataset:
    """Load one point file fully into memory and close it (``ValueError`` naming it if unreadable)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"point file {str(path)!r} does not exist or is not a file")
    try:
        with xr.open_dataset(path) as ds:
            out = ds.load()
    except (OSError, ValueError, RuntimeError) as err:
        raise ValueError(f"point file {str(path)!r} cannot be read as NetCDF: {err}") from None
    out.encoding["source"] = str(path)
    return out


def contract_of(ds: xr.Dataset, source: str = "dataset") -> PointContract:
    """The contract of the model that wrote ``ds`` (by its ``model`` attribute)."""
    by_attr = {c.model_attr: c for c in CONTRACTS.values()}
    name = ds.attrs.get("model")
    if name not in by_attr:
        raise ValueError(
            f"{source}: attribute model = {name!r} is not one of {sorted(by_attr)}; not a point file of any model"
        )
    return by_attr[name]
