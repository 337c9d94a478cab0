r"""The sweep's axes and grid points, their labels, file names and per-point seeds; the shared time grid.

Axes (all that a cube may have, in the cube's dimension order; time ``t`` comes last):

    fill [1] (Eq. 4), beta [degree], gamma [degree] (Eqs. 3, 6), mixing ("perfect", Eq. 9, or
    "none", w2 = w1), sigma [1] (the collisional constant), length [m] (the DEM's periodic cell),
    rougheners [1] (the DEM's roughener lines on the wall; 0 is a smooth wall)

A model's points span the axes that are its *inputs* (:data:`MODEL_DIMS`): the Monte Carlo all
but ``length`` and ``rougheners``; the DEM fill, beta and length (its angle of repose and the fill
its bed actually has are measured outputs, not axes). The DEM's points and those derived from them
(its calibration, the matched and measured Monte Carlo, the fit of p) may span the axes of
:data:`OPTIONAL_DIMS` too, when a sweep sweeps them: ``rougheners`` (a sweep that does not sweep it
runs every DEM point with the wall of its ``run`` settings, and its files are named without it).

Seeds: :func:`point_seed` derives one seed per grid point from a base seed and the point's
values (not its position in the grid), so adding or removing grid values leaves the seeds, and
therefore the results, of every other point unchanged. The axes of :data:`SEEDLESS_DIMS` do not
enter the seed: the smooth and the roughened wall of one (fill, beta, L) get the same particle
sizes and insertion (common random numbers: their difference is the wall's), and a sweep that adds
the axis keeps every seed it had.

This module knows nothing of Snakemake or of config files: it takes plain values.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np

from rotdisp.validation import INT64_MAX, shown

#: every sweep axis, in the cube's dimension order (time ``t`` comes last)
GRID_DIMS = ("fill", "beta", "gamma", "mixing", "sigma", "length", "rougheners")
#: string-valued axes; every other axis holds floats
STRING_DIMS = frozenset({"mixing"})
#: the axes each model's points span (its inputs)
MODEL_DIMS = {
    "mc": ("fill", "beta", "gamma", "mixing", "sigma"),
    "dem": ("fill", "beta", "length"),
    "cal": ("fill", "length"),  # sigma calibrated on the horizontal drum of each (fill, L)
    "mc_matched": ("fill", "beta", "mixing", "length"),  # the Monte Carlo matched to each DEM point
    "mc_measured": ("fill", "beta", "length"),  # the Monte Carlo with each DEM point's measured avalanche
    "p_fit": ("fill", "beta", "length"),  # partial mixing's p fitted to each DEM point's RMSD
    "rtd_measured": ("fill", "beta", "length"),  # the kilns' residence times of the measured Monte Carlo
}
#: the Monte Carlo's axes, in the cube's order
MC_DIMS = MODEL_DIMS["mc"]
#: the DEM's wall: the axis of the DEM's points (and of the points derived from them) when a sweep sweeps it
WALL_DIMS = ("rougheners",)
#: axes a model's points span besides :data:`MODEL_DIMS` where the sweep sweeps them (module docstring)
OPTIONAL_DIMS = {model: WALL_DIMS for model in ("dem", "cal", "mc_matched", "mc_measured", "p_fit", "rtd_measured")}
#: axes that do not enter a point's seed (module docstring)
SEEDLESS_DIMS = frozenset(WALL_DIMS)

COORD_ATTRS = {
    "fill": {"units": "1", "long_name": "fraction of the cross-section occupied by the bed (Eq. 4)"},
    "beta": {"units": "degree", "long_name": "inclination of the cylinder axis to the horizontal"},
    "gamma": {"units": "degree", "long_name": "dynamic angle of repose"},
    "mixing": {"units": "1", "long_name": "avalanche mixing hypothesis: perfect (w2 from Eq. 9) or none (w2 = w1)"},
    "sigma": {
        "units": "1",
        "long_name": "collisional dispersion constant: std of the extra axial step per unit w1 + w2",
    },
    "length": {"units": "m", "long_name": "periodic cell length L of the DEM drum"},
    "rougheners": {"units": "1", "long_name": "roughener lines on the DEM drum's wall (0: a smooth wall)"},
}


def time_grid(dt_out: float, n: int) -> np.ndarray:
    """The shared time grid t_j = j dt_out [s], j = 0 .. n - 1 (every model computes it this way)."""
    return np.arange(n) * dt_out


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


def canonical_point(point: Mapping, dims: Sequence[str] | None = None) -> dict[str, float | str]:
    """The grid point ``point`` in canonical form, keys in :data:`GRID_DIMS` order.

    ``point`` must have exactly the keys ``dims`` (default: its own keys, each a grid axis; a
    model passes the axes it spans, :data:`MODEL_DIMS`).
    """
    if dims is None:
        dims = _dims_of(point)
    unknown = [d for d in dims if d not in GRID_DIMS]
    if unknown or not dims:
        raise ValueError(f"dims = {list(dims)} must be a non-empty subset of {list(GRID_DIMS)}")
    missing = [d for d in dims if d not in point]
    extra = [k for k in point if k not in dims]
    if missing or extra:
        raise ValueError(f"a grid point needs exactly the keys {list(dims)}; missing {missing}, unexpected {extra}")
    return {d: canonical_value(d, point[d]) for d in GRID_DIMS if d in dims}


def _dims_of(point: Mapping) -> tuple[str, ...]:
    return tuple(d for d in GRID_DIMS if d in point) or tuple(point)


def grid_points(grid: Mapping[str, Sequence], dims: Sequence[str] = MC_DIMS) -> list[dict[str, float | str]]:
    """Every point of the cross product of the value lists in ``grid`` on the axes ``dims``.

    Canonical order: dimensions as in :data:`GRID_DIMS`, values of each sorted ascending.
    Raises ``ValueError`` naming the axis for a missing or empty axis, a repeated value or an
    axis that is not one of ``dims``.
    """
    dims = tuple(d for d in GRID_DIMS if d in dims)
    axes = {}
    for dim in dims:
        values = grid.get(dim)
        if values is None or isinstance(values, (str, bytes)) or len(values) == 0:
            raise ValueError(f"grid.{dim} must be a non-empty list of values, got {values!r}")
        canon = [canonical_value(dim, v) for v in values]
        if len(set(canon)) != len(canon):
            raise ValueError(f"grid.{dim} = {list(values)!r} repeats a value")
        axes[dim] = sorted(canon)
    extra = [k for k in grid if k not in dims]
    if extra:
        raise ValueError(f"unknown grid dimension(s) {extra}; the grid dimensions are {list(dims)}")
    return [dict(zip(dims, combo)) for combo in itertools.product(*axes.values())]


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
    every run and on every machine. The axes of :data:`SEEDLESS_DIMS` are left out of the label.
    """
    if isinstance(base_seed, bool) or int(base_seed) != base_seed or not 0 <= base_seed <= INT64_MAX:
        # the cube stores it as a 64-bit integer attribute (base_seed_<model>)
        raise ValueError(f"base_seed = {shown(base_seed)} must be an integer in [0, 2^63 - 1]")
    seeded = {d: v for d, v in point.items() if d not in SEEDLESS_DIMS}
    digest = hashlib.sha256(point_label(seeded).encode()).digest()
    words = [int.from_bytes(digest[k : k + 4], "little") for k in range(0, 32, 4)]
    state = np.random.SeedSequence([int(base_seed), *words]).generate_state(2, dtype=np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1])) & (2**63 - 1)


def point_name(point: Mapping) -> str:
    """File stem of a grid point, ``fill~0.26_beta~7.5_gamma~28.0_mixing~perfect_sigma~0.0``
    (Snakemake's Paramspace naming: ``<dim>~<value>`` joined by ``_``, floats as ``repr``)."""
    p = canonical_point(point)
    return "_".join(f"{d}~{v}" for d, v in p.items())


def point_from_name(stem: str) -> dict[str, float | str]:
    """The grid point of a file stem written by :func:`point_name` (canonical form)."""
    try:
        pairs = dict(item.split("~", 1) for item in stem.split("_"))
    except ValueError:
        raise ValueError(f"{stem!r} is not a grid point name such as 'fill~0.26_beta~7.5'") from None
    return canonical_point({d: v if d in STRING_DIMS else _number(d, v) for d, v in pairs.items()})


def _number(dim: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{dim} = {text!r} in a grid point name is not a number") from None
