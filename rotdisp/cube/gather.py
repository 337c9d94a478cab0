r"""The cube: every model's point files stacked into one labelled Dataset (``results/rmsd.nc``).

For each model (its :class:`~rotdisp.points.contract.PointContract`) the points, which must form
the complete cross product of their axis values, become::

    <v>_<model>(<the model's axes>, t)     for every variable v on t (rmsd [m^2], Eq. 2; mean_dz [m];
                                           their standard errors; the Monte Carlo's avalanches)
    <s>_<model>(<the model's axes>)        for every measured scalar s (the DEM's gamma, fill, ...)
    <f>(<the model's axes>, <its dims>)    for every variable on dims of its own (the DEM's landing
                                           densities and velocity profile, on coordinates every
                                           point shares; names as the contract's cube_names)
    <p>_mc(<the Monte Carlo's axes>, kiln_length[, theta])
                                           for every profile p of the residence times (rtd [1],
                                           mean_residence [s], d_ax [m^2/s], peclet [1], ...)
    seed_<model>(<the model's axes>)       the seed each point ran with
    rougheners                             the DEM's wall (:data:`rotdisp.points.grid.OPTIONAL_DIMS`):
                                           an axis of the DEM's variables (and of those derived from
                                           them) where their points differ in it, else a scalar
                                           variable holding the one wall they all had; absent where
                                           the point files do not say (the cube is then as before)

e.g. ``rmsd_mc(fill, beta, gamma, mixing, sigma, t)`` and ``rmsd_dem(fill, beta, length, t)``,
beside ``tan_alpha(beta, gamma)`` (Eq. 6) and the auxiliary coordinate ``tn(t) = t n``
(revolutions). :func:`scaled_rmsd` gives Eq. 12's RMSD / (tan^2 alpha R^2), a function of tn and
fill only when sigma = 0. Every variable and coordinate carries ``units`` and ``long_name``; the
global attributes are the models' run-wide constants (``<c>_<model>``) and the provenance
(:func:`cube_attrs`).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from os import PathLike
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp import geometry
from rotdisp.io import provenance, write_netcdf
from rotdisp.points.contract import CONTRACTS, PointContract, contract_of, open_run
from rotdisp.points.grid import COORD_ATTRS, GRID_DIMS, STRING_DIMS, canonical_point, point_label

#: relative tolerance for comparing a point's stored inputs with the values it was filed under
_RTOL = 1e-12
CUBE_TITLE = "rotdisp sweep: axial dispersion in inclined rotating cylinders"


def _same(dim: str, stored, want) -> bool:
    return stored == want if dim in STRING_DIMS else math.isclose(float(stored), want, rel_tol=_RTOL)


def gather(
    runs: Iterable[tuple[Mapping | None, xr.Dataset]], model: str = "mc", dims: Sequence[str] | None = None
) -> xr.Dataset:
    """Stack the point files of one model into its part of the cube (module docstring).

    ``runs`` yields ``(point, dataset)`` pairs: ``dataset`` a point file's Dataset (from
    :func:`rotdisp.montecarlo.simulate`, :func:`open_run`, ...), checked against the model's
    contract, and ``point`` the grid point it was filed under (a dict with the model's axes, which
    must match the file's own attributes) or None to take the point from the file. ``dims``, if
    given, must be the model's axes (and optional axes,
    :attr:`~rotdisp.points.contract.PointContract.optional_dims`). The points must form the
    complete cross product of their axis values, each once, and agree in the time grid and the
    run-wide constants. An optional axis that every file states becomes a
    dimension where the files differ in it, else a scalar variable of its one value (module
    docstring); stated by some files only, it is an error. Raises ``ValueError`` saying what is
    wrong, naming the file.
    """
    if model not in CONTRACTS:
        raise ValueError(f"model = {model!r} is not one of {sorted(CONTRACTS)}")
    contract = CONTRACTS[model]
    required = tuple(d for d in GRID_DIMS if d in (dims or ()) and d not in contract.optional_dims)
    if dims is not None and required != contract.dims:
        raise ValueError(f"dims = {list(dims)}: the {contract.title}'s points span exactly {list(contract.dims)}")
    entries = []
    for point, ds in runs:
        source = ds.encoding.get("source", "dataset")
        p = contract.check(ds, source)
        if point is not None:
            keys = [d for d in GRID_DIMS if d in contract.dims or (d in contract.optional_dims and d in point)]
            want = canonical_point(point, keys)  # exactly the model's axes, and optional ones
            if not all(d in p and _same(d, p[d], want[d]) for d in want):
                raise ValueError(f"{source}: holds {point_label(p)} but was filed under grid point {point_label(want)}")
        entries.append((p, ds))
    if not entries:
        raise ValueError(f"no {contract.title} point files to gather")
    dims, single = _optional_axes(contract, entries)
    return _stack(contract, entries, dims, single)


def _optional_axes(contract: PointContract, entries: list[tuple[dict, xr.Dataset]]) -> tuple[tuple, dict]:
    """The axes of the gathered points (the contract's and the optional axes that vary) and the
    optional axes of one value (dropped from the points, in place): ``(dims, {axis: value})``."""
    varying, single = [], {}
    for d in contract.optional_dims:
        lacking = [ds.encoding.get("source", point_label(p)) for p, ds in entries if d not in p]
        if len(lacking) == len(entries):
            continue
        if lacking:
            raise ValueError(
                f"{lacking[0]} does not state {d!r}, which other {contract.title} point files do: "
                "points of one sweep must all state it or none"
            )
        values = {p[d] for p, _ in entries}
        if len(values) > 1:
            varying.append(d)
            continue
        single[d] = values.pop()
        for p, _ in entries:
            del p[d]
    return tuple(d for d in GRID_DIMS if d in contract.dims or d in varying), single


def _stack(
    contract: PointContract, entries: list[tuple[dict, xr.Dataset]], dims: tuple[str, ...], single: Mapping
) -> xr.Dataset:
    model = contract.model
    axes = {d: sorted({p[d] for p, _ in entries}) for d in dims}
    index = {d: {v: k for k, v in enumerate(axes[d])} for d in dims}
    shape = tuple(len(axes[d]) for d in dims)
    expected = math.prod(shape)
    seen = {point_label(p) for p, _ in entries}
    if len(entries) != expected or len(seen) != expected:
        labels = (point_label(dict(zip(dims, c))) for c in itertools.product(*axes.values()))
        absent = [lab for lab in labels if lab not in seen]
        raise ValueError(
            f"{len(entries)} {contract.title} point files do not form the complete grid of {expected} "
            f"points (each point once); missing: {absent[:5]}{' ...' if len(absent) > 5 else ''}"
        )

    first_p, first = entries[0]
    shared = (("dt_out",) if contract.timed else ()) + contract.constants
    constants = {c: first.attrs[c] for c in shared}
    series = list(contract.series) + [
        v for v in first.data_vars if v not in contract.variables and contract.timed and first[v].dims == ("t",)
    ]
    # each variable's own trailing dims (t, or a field's coordinates); those coordinates are the
    # first file's and must be the same in every file
    trailing = (
        {v: ("t",) for v in series}
        | {v: () for v in contract.scalars}
        | {v: dims for v, (dims, _) in contract.fields.items()}
    )
    names = list(trailing)
    own = sorted({d for dims in trailing.values() for d in dims}, key=lambda d: (d != "t", d))
    own_values = {d: first[d].values for d in own}
    data = {v: np.full(shape + tuple(own_values[d].size for d in trailing[v]), np.nan) for v in names}
    has_seed = all("seed" in ds.attrs for _, ds in entries)
    seeds = np.zeros(shape, dtype=np.int64)
    stacked = {a: np.zeros(shape, dtype=np.float64) for a in contract.stacked}
    for p, ds in entries:
        where = f"{ds.encoding.get('source', point_label(p))} ({point_label(p)})"
        for d, values in own_values.items():
            if d not in ds.coords or ds[d].size != values.size or not np.array_equal(ds[d].values, values):
                what = "time grid" if d == "t" else f"coordinate {d!r} (every point must use the same bins)"
                raise ValueError(f"{where} has a different {what} from the point {point_label(first_p)}")
        for c in shared:
            if ds.attrs[c] != constants[c]:
                raise ValueError(
                    f"{where} has {c} = {ds.attrs[c]!r}, the point {point_label(first_p)} has "
                    f"{constants[c]!r}; {c} must be the same for every point"
                )
        k = tuple(index[d][p[d]] for d in dims)
        for v in names:
            if v not in ds.data_vars:
                raise ValueError(f"{where} lacks variable {v!r}, which the point {point_label(first_p)} has")
            data[v][k] = ds[v].values
        if has_seed:
            seeds[k] = int(ds.attrs["seed"])
        for a in stacked:
            stacked[a][k] = float(ds.attrs[a])

    out = {}
    for v in names:
        attrs = dict(first[v].attrs)
        attrs["long_name"] = f"{attrs.get('long_name', v)}, {contract.title}"
        out[contract.cube_name(v)] = (dims + trailing[v], data[v], attrs)
    if has_seed:
        out[f"seed_{model}"] = (
            dims,
            seeds,
            {"units": "1", "long_name": f"random seed of the run at each grid point, {contract.title}"},
        )
    for a, (units, long_name) in contract.stacked.items():
        values = stacked[a].astype(np.int64) if np.all(stacked[a] == np.round(stacked[a])) else stacked[a]
        out[f"{a}_{model}"] = (dims, values, {"units": units, "long_name": f"{long_name}, {contract.title}"})
    if "beta" in dims and "gamma" in dims:
        tan_a = np.array([[geometry.tan_alpha(b, g) for g in axes["gamma"]] for b in axes["beta"]])
        out["tan_alpha"] = (
            ("beta", "gamma"),
            tan_a,
            {"units": "1", "long_name": "tangent of the avalanche path angle alpha (Eq. 6)"},
        )
    for d, value in single.items():  # one wall for every point: a scalar of that name (module docstring)
        out[d] = ((), value, dict(COORD_ATTRS[d]))
    coords = {d: (d, np.array(axes[d], dtype=object if d in STRING_DIMS else float), COORD_ATTRS[d]) for d in dims}
    for d, values in own_values.items():
        coords[d] = (d, values, dict(first[d].attrs))
    if "tn" in first.coords:
        coords["tn"] = ("t", first["tn"].values, dict(first["tn"].attrs))
    attrs = {f"{c}_{model}": constants[c] for c in shared}
    return xr.Dataset(out, coords=coords, attrs=attrs)


def combine(parts: Mapping[str, xr.Dataset], attrs: Mapping | None = None) -> xr.Dataset:
    """Merge the gathered parts of several models (``{model: gather(...)}``) into one Dataset.

    Axes are joined; all models share one output interval, so their ``t`` coincide and a model
    with a shorter record is NaN after its last time. ``tan_alpha`` must agree. ``attrs``
    (provenance) become the global attributes, after the per-model ones.
    """
    if not parts:
        raise ValueError("no model cubes to combine")
    merged = xr.merge(list(parts.values()), join="outer", compat="no_conflicts", combine_attrs="override")
    merged.attrs = {}
    for ds in parts.values():
        merged.attrs.update(ds.attrs)
    for d in GRID_DIMS:
        if d in merged.coords:
            merged[d].attrs.update(COORD_ATTRS[d])
    merged.attrs["models"] = " ".join(parts)
    if attrs:
        merged.attrs.update(attrs)
    return merged


def cube_attrs(config: Mapping | None = None, **extra) -> dict:
    """Provenance of a cube: conventions, rotdisp version, title, the sweep's config as JSON and
    the cylinder (``radius``, ``rps``) and every model's scalar settings (``<key>_<model>``) from it."""
    attrs = {"title": CUBE_TITLE}
    if config is not None:
        attrs["config"] = json.dumps(config, sort_keys=True)
        for key in ("radius", "rps"):
            if key in config.get("cylinder", {}):
                attrs[key] = float(config["cylinder"][key])
        for m in config.get("models", []):
            attrs.update(
                {
                    f"{k}_{m}": v
                    for k, v in config.get(m, {}).items()
                    if isinstance(v, (int, float, str)) and not isinstance(v, bool)
                }
            )
    return provenance(None, **attrs, **extra)


def build_cube(paths: Iterable[str | PathLike], config: Mapping | None = None) -> xr.Dataset:
    """The cube of the point files ``paths`` of any models (each file's model from its
    ``model`` attribute), with the provenance of :func:`cube_attrs`."""
    by_model: dict[str, list] = {}
    for path in paths:
        ds = open_run(path)
        by_model.setdefault(contract_of(ds, str(path)).model, []).append((None, ds))
    if not by_model:
        raise ValueError("no point files given")
    order = [m for m in CONTRACTS if m in by_model]
    return combine({m: gather(by_model[m], m) for m in order}, cube_attrs(config))


def write_cube(paths: Iterable[str | PathLike], output: str | PathLike, config: Mapping | None = None) -> Path:
    """:func:`build_cube` written atomically to ``output`` (the previous cube stays until then)."""
    return write_netcdf(build_cube(paths, config), output)


def scaled_rmsd(cube: xr.Dataset, model: str = "mc") -> xr.DataArray:
    """Eq. 12's scaled dispersion RMSD / (tan^2 alpha R^2) [1] of ``rmsd_<model>``.

    When sigma = 0 it depends only on tn and fill (paper Section 2), which the collapse figure shows.
    """
    rmsd = cube[f"rmsd_{model}"]
    radius = cube.attrs.get(f"radius_{model}")
    if radius is None:
        raise ValueError(f"cube has no attribute radius_{model}; cannot scale rmsd_{model}")
    out = rmsd / (cube["tan_alpha"] ** 2 * float(radius) ** 2)
    title = CONTRACTS[model].title if model in CONTRACTS else model
    out.attrs = {"units": "1", "long_name": f"RMSD / (tan^2 alpha R^2) (Eq. 12), {title}"}
    return out.rename(f"scaled_rmsd_{model}")
