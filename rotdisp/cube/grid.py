r"""The results cube: per-grid-point model runs gathered into one labelled Dataset.

A parameter sweep runs a model once per point of the grid

    fill x beta x gamma x mixing x sigma

(fill [1], Eq. 4; inclination beta and angle of repose gamma [degree]; avalanche mixing
hypothesis "perfect" (Eq. 9) or "none" (w2 = w1); collisional dispersion constant sigma [1]).
Each run yields a Dataset with ``rmsd`` [m^2] (Eq. 2), ``mean_dz`` [m] and their standard
errors on the time coordinate ``t`` [s] (see :func:`rotdisp.montecarlo.simulate`). The cube
stacks them into

    rmsd_<model>(fill, beta, gamma, mixing, sigma, t)   and likewise mean_dz, rmsd_se, mean_dz_se,
    seed_<model>(fill, beta, gamma, mixing, sigma)      the seed each point ran with,
    tan_alpha(beta, gamma)                              Eq. 6,

with the auxiliary coordinate ``tn(t)`` (revolutions, t n) and ``<model>`` a short model name
("mc" for the Monte Carlo model), so that further models join as further variables on the same
axes; a model that does not depend on some axes (the DEM has no mixing hypothesis or sigma)
gathers on fewer of them, e.g. ``rmsd_dem(fill, beta, gamma, t)``. :func:`scaled_rmsd` gives Eq. 12's RMSD / (tan^2 alpha R^2), a function of tn and fill only
when sigma = 0.

Seeds: :func:`point_seed` derives one seed per grid point from a base seed and the point's
values (not its position in the grid), so adding or removing grid values leaves the seeds, and
therefore the results, of every other point unchanged.

This module knows nothing of Snakemake or of config files: it takes plain values.
"""
from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from rotdisp import geometry

#: the sweep axes, in the cube's dimension order (time ``t`` comes last)
GRID_DIMS = ("fill", "beta", "gamma", "mixing", "sigma")
#: string-valued axes; every other axis holds floats
STRING_DIMS = frozenset({"mixing"})
#: per-run output variables that every run must have; the cube stacks them, and any further
#: variable on ``t`` that the runs share (e.g. ``avalanches``), each renamed ``<name>_<model>``
RUN_VARIABLES = ("rmsd", "mean_dz", "rmsd_se", "mean_dz_se")
#: run-wide inputs that must agree between all points of one model; they become cube attributes
RUN_CONSTANTS = ("particles", "t_end", "dt_out", "radius", "rps")
#: relative tolerance for comparing a point's stored inputs with the values it was filed under
_RTOL = 1e-12

COORD_ATTRS = {
    "fill": {"units": "1", "long_name": "fraction of the cross-section occupied by the bed (Eq. 4)"},
    "beta": {"units": "degree", "long_name": "inclination of the cylinder axis to the horizontal"},
    "gamma": {"units": "degree", "long_name": "dynamic angle of repose"},
    "mixing": {"units": "1", "long_name": "avalanche mixing hypothesis: perfect (w2 from Eq. 9) or none (w2 = w1)"},
    "sigma": {"units": "1", "long_name": "collisional dispersion constant: std of the extra axial step per unit w1 + w2"},
}
MODEL_NAMES = {"mc": "Monte Carlo model"}


def canonical_value(dim: str, value) -> float | str:
    """A grid value in canonical form: ``str`` for string axes, ``float`` otherwise (so 5 == 5.0)."""
    if dim not in GRID_DIMS:
        raise ValueError(f"unknown grid dimension {dim!r}; the grid dimensions are {list(GRID_DIMS)}")
    if dim in STRING_DIMS:
        if not isinstance(value, str):
            raise ValueError(f"{dim} = {value!r} must be a string")
        return value
    if isinstance(value, (bool, str)):
        raise ValueError(f"{dim} = {value!r} must be a number")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{dim} = {value!r} must be finite")
    return x


def canonical_point(point: Mapping, dims: Sequence[str] = GRID_DIMS) -> dict[str, float | str]:
    """The grid point ``point`` in canonical form, keys in :data:`GRID_DIMS` order.

    ``point`` must have exactly the keys ``dims`` (all of :data:`GRID_DIMS` by default; a model
    that does not depend on some axes, such as the DEM on mixing and sigma, passes fewer).
    """
    unknown = [d for d in dims if d not in GRID_DIMS]
    if unknown or not dims:
        raise ValueError(f"dims = {list(dims)} must be a non-empty subset of {list(GRID_DIMS)}")
    missing = [d for d in dims if d not in point]
    extra = [k for k in point if k not in dims]
    if missing or extra:
        raise ValueError(f"a grid point needs exactly the keys {list(dims)}; "
                         f"missing {missing}, unexpected {extra}")
    return {d: canonical_value(d, point[d]) for d in GRID_DIMS if d in dims}


def _dims_of(point: Mapping) -> tuple[str, ...]:
    return tuple(d for d in GRID_DIMS if d in point) or tuple(point)


def grid_points(grid: Mapping[str, Sequence]) -> list[dict[str, float | str]]:
    """Every point of the cross product of the value lists in ``grid``, in canonical order.

    Canonical order: dimensions as in :data:`GRID_DIMS`, values of each sorted ascending.
    Raises ``ValueError`` naming the axis for a missing or empty axis, or a repeated value.
    """
    axes = {}
    for dim in GRID_DIMS:
        values = grid.get(dim)
        if values is None or isinstance(values, (str, bytes)) or len(values) == 0:
            raise ValueError(f"grid.{dim} must be a non-empty list of values, got {values!r}")
        canon = [canonical_value(dim, v) for v in values]
        if len(set(canon)) != len(canon):
            raise ValueError(f"grid.{dim} = {list(values)!r} repeats a value")
        axes[dim] = sorted(canon)
    extra = [k for k in grid if k not in GRID_DIMS]
    if extra:
        raise ValueError(f"unknown grid dimension(s) {extra}; the grid dimensions are {list(GRID_DIMS)}")
    return [dict(zip(GRID_DIMS, combo)) for combo in itertools.product(*axes.values())]


def point_label(point: Mapping) -> str:
    """Stable text form of a grid point, e.g. ``fill=0.26,beta=7.5,gamma=28.0,mixing=perfect,sigma=0.0``.

    Floats are written with ``repr`` (shortest round-trip form), so the label identifies the
    point's exact values.
    """
    p = canonical_point(point, _dims_of(point))
    return ",".join(f"{d}={v!r}" if d not in STRING_DIMS else f"{d}={v}" for d, v in p.items())


def point_seed(base_seed: int, point: Mapping) -> int:
    """The seed of grid point ``point`` in a sweep with base seed ``base_seed``, in [0, 2^63).

    ``numpy.random.SeedSequence`` mixes the base seed with the SHA-256 digest of
    :func:`point_label`; the result depends only on the base seed and the point's values (not on
    Python's per-process ``hash`` nor on the point's position in the grid), so it is the same in
    every run and on every machine.
    """
    if isinstance(base_seed, bool) or int(base_seed) != base_seed or base_seed < 0:
        raise ValueError(f"base_seed = {base_seed!r} must be a non-negative integer")
    digest = hashlib.sha256(point_label(point).encode()).digest()
    words = [int.from_bytes(digest[k:k + 4], "little") for k in range(0, 32, 4)]
    state = np.random.SeedSequence([int(base_seed), *words]).generate_state(2, dtype=np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1])) & (2**63 - 1)


def check_point(point: Mapping, ds: xr.Dataset, source: str = "dataset") -> None:
    """Raise ``ValueError`` unless ``ds`` holds a run at ``point``: its input attributes must match.

    ``source`` names the dataset (a file name) in the message. Guards against a file filed under
    the wrong grid point.
    """
    p = canonical_point(point, _dims_of(point))
    for dim in p:
        if dim not in ds.attrs:
            raise ValueError(f"{source}: attribute {dim!r} missing; a run's inputs must be stored as attributes")
        stored = ds.attrs[dim]
        want = p[dim]
        same = (stored == want) if dim in STRING_DIMS else math.isclose(float(stored), want, rel_tol=_RTOL)
        if not same:
            raise ValueError(f"{source}: holds {dim} = {stored!r} but was filed under grid point "
                             f"{point_label(p)}")
    missing = [v for v in RUN_VARIABLES if v not in ds.data_vars]
    if missing:
        raise ValueError(f"{source}: data variable(s) {missing} missing; found {sorted(ds.data_vars)}")


def open_run(path: str | Path) -> xr.Dataset:
    """Load one run's NetCDF file fully into memory and close it."""
    with xr.open_dataset(path) as ds:
        return ds.load()


def gather(runs: Iterable[tuple[Mapping, xr.Dataset]], model: str = "mc",
           dims: Sequence[str] = GRID_DIMS) -> xr.Dataset:
    """Stack per-point runs of one model into a cube on the grid axes ``dims`` and ``t``.

    ``runs`` yields ``(point, dataset)`` pairs, ``point`` a grid point with the keys ``dims``
    (see :func:`canonical_point`) and ``dataset`` a run at that point (for example from
    :func:`rotdisp.montecarlo.simulate` or :func:`open_run`). The points must form the complete
    cross product of their axis values, each exactly once; all runs must share the time grid and
    the run-wide inputs (:data:`RUN_CONSTANTS`). Raises ``ValueError`` saying what is wrong.

    Returns variables ``<v>_<model>`` for v in :data:`RUN_VARIABLES` (and the runs' further
    variables on ``t``), ``seed_<model>``, and
    ``tan_alpha(beta, gamma)``; coordinates with units and long names; attributes
    ``<c>_<model>`` for the run-wide inputs c.
    """
    if not model.isidentifier():
        raise ValueError(f"model = {model!r} must be a short identifier such as 'mc'")
    dims = tuple(d for d in GRID_DIMS if d in dims)
    entries = []
    for point, ds in runs:
        p = canonical_point(point, dims)
        check_point(p, ds, source=ds.encoding.get("source", point_label(p)))
        entries.append((p, ds))
    if not entries:
        raise ValueError("no runs to gather")

    axes = {d: sorted({p[d] for p, _ in entries}) for d in dims}
    index = {d: {v: k for k, v in enumerate(axes[d])} for d in dims}
    shape = tuple(len(axes[d]) for d in dims)
    expected = math.prod(shape)
    seen = {point_label(p) for p, _ in entries}
    if len(entries) != expected or len(seen) != expected:
        labels = (point_label(dict(zip(dims, c))) for c in itertools.product(*axes.values()))
        absent = [lab for lab in labels if lab not in seen]
        raise ValueError(f"{len(entries)} runs do not form the complete grid of {expected} points "
                         f"(each point once); missing: {absent[:5]}{' ...' if len(absent) > 5 else ''}")

    first_p, first = entries[0]
    t = first["t"].values
    constants = {c: first.attrs.get(c) for c in RUN_CONSTANTS}
    nt = t.size
    names = list(RUN_VARIABLES) + [v for v in first.data_vars if v not in RUN_VARIABLES and first[v].dims == ("t",)]
    data = {v: np.full(shape + (nt,), np.nan) for v in names}
    has_seed = all("seed" in ds.attrs for _, ds in entries)
    seeds = np.zeros(shape, dtype=np.int64)
    for p, ds in entries:
        label = point_label(p)
        if ds["t"].size != nt or not np.array_equal(ds["t"].values, t):
            raise ValueError(f"run at {label} has a different time grid from the run at {point_label(first_p)}")
        for c in RUN_CONSTANTS:
            if ds.attrs.get(c) != constants[c]:
                raise ValueError(f"run at {label} has {c} = {ds.attrs.get(c)!r}, the run at "
                                 f"{point_label(first_p)} has {constants[c]!r}; {c} must be the same for every point")
        k = tuple(index[d][p[d]] for d in dims)
        for v in names:
            if v not in ds.data_vars:
                raise ValueError(f"run at {label} lacks variable {v!r}, which the run at {point_label(first_p)} has")
            data[v][k] = ds[v].values
        if has_seed:
            seeds[k] = int(ds.attrs["seed"])

    name = MODEL_NAMES.get(model, f"model {model}")
    out = {}
    for v in names:
        attrs = dict(first[v].attrs)
        attrs["long_name"] = f"{attrs.get('long_name', v)}, {name}"
        out[f"{v}_{model}"] = (dims + ("t",), data[v], attrs)
    if has_seed:
        out[f"seed_{model}"] = (dims, seeds, {"units": "1", "long_name": f"random seed of the run at each grid point, {name}"})
    if "beta" in dims and "gamma" in dims:
        tan_a = np.array([[geometry.tan_alpha(b, g) for g in axes["gamma"]] for b in axes["beta"]])
        out["tan_alpha"] = (("beta", "gamma"), tan_a,
                            {"units": "1", "long_name": "tangent of the avalanche path angle alpha (Eq. 6)"})
    coords = {d: (d, np.array(axes[d], dtype=object if d in STRING_DIMS else float), COORD_ATTRS[d]) for d in dims}
    coords["t"] = ("t", t, dict(first["t"].attrs))
    if "tn" in first.coords:
        coords["tn"] = ("t", first["tn"].values, dict(first["tn"].attrs))
    attrs = {f"{c}_{model}": constants[c] for c in RUN_CONSTANTS if constants[c] is not None}
    return xr.Dataset(out, coords=coords, attrs=attrs)


def combine(parts: Mapping[str, xr.Dataset], attrs: Mapping | None = None) -> xr.Dataset:
    """Merge the gathered cubes of several models (``{model: gather(...)}``) into one Dataset.

    Axes are joined (a model that lacks a grid point is NaN there); ``tan_alpha`` must agree.
    ``attrs`` (provenance) become the global attributes, after the per-model ones.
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


def scaled_rmsd(cube: xr.Dataset, model: str = "mc") -> xr.DataArray:
    """Eq. 12's scaled dispersion RMSD / (tan^2 alpha R^2) [1] of ``rmsd_<model>``.

    When sigma = 0 it depends only on tn and fill (paper Section 2), which the collapse figure shows.
    """
    rmsd = cube[f"rmsd_{model}"]
    radius = cube.attrs.get(f"radius_{model}")
    if radius is None:
        raise ValueError(f"cube has no attribute radius_{model}; cannot scale rmsd_{model}")
    out = rmsd / (cube["tan_alpha"] ** 2 * float(radius) ** 2)
    out.attrs = {"units": "1", "long_name": f"RMSD / (tan^2 alpha R^2) (Eq. 12), {MODEL_NAMES.get(model, model)}"}
    return out.rename(f"scaled_rmsd_{model}")
