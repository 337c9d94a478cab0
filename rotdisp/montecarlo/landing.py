r"""The landing table of ``mixing = "tabulated"``: a conditional density of w2/W given w1/W, read and checked.

The table is the NetCDF variable ``landing_density`` [1] on the dimensions ``w1_frac`` and
``w2_frac`` (what the DEM analysis measures, one per DEM point): the bin centres of x1 = w1/W
and x2 = w2/W, n1 and n2 uniform bins of [0, 1] (centres (k + 1/2)/n), and in row i the density
f_i(x2) of x2 given that x1 falls in bin i, constant within a bin (each row integrates to 1 over
x2; a row without data is NaN). The Monte Carlo draws from it by the exact inverse of the
piecewise-linear CDF (:func:`rotdisp.montecarlo.kernel.tabulated_landing`):

    C_i[0] = 0,   C_i[k] = sum_{j < k} f_i(x2_j) / n2,   normalised so that C_i[n2] = 1.

A row without data (NaN, or all zero) takes the row of the nearest bin with data (the lower of
two equally near): the DEM has few passages where the surface flux Omega w is small, near the
surface centre, and a particle there lands as its nearest measured neighbours do. Any negative
or infinite density, a table with no row of data, or bins that are not uniform on [0, 1] is an
error naming the file.

The table's stationary start (``start = "stationary"``, :func:`start_table`). The landing points
are a Markov chain on the n2 bins, P[i, k] = C_i[k + 1] - C_i[k] (a point is uniform within its
bin), with the stationary law pi = pi P (unique if the chain has one closed class; else an
error). A particle in steady rolling is on the rigid arc of the circle it landed on, for the time
T(w) = 2 atan2(w, d) / Omega of that arc, so its half-chord has the density

    p(w) ~ pi_k T(w)   for w in bin k,

and its position along the arc is uniform in time. (With Eq. 9's landing, pi_k ~ the integral of
2 w / W^2 over bin k, this is the bed's area element, T(w) w dw: the uniform start over the bed.)
The table gives the cumulative weights of the bins, pi_k T(w_k+), w_k+ = W (k + 1) / n2 the bin's
top, with which the kernel draws a bin and a w uniform in it, kept with probability
T(w) / T(w_k+) (rejection: exact, T grows with w).
"""

from __future__ import annotations

from os import PathLike

import numpy as np

#: the table's variable and dimensions (the DEM analysis writes them)
VARIABLE = "landing_density"
DIMS = ("w1_frac", "w2_frac")
#: bin centres must be (k + 1/2)/n to this absolute tolerance
CENTRE_ATOL = 1e-9
#: a row must integrate to 1 to this tolerance before it is normalised (a looser row is not a density)
ROW_RTOL = 1e-3


def uniform_centres(n: int) -> np.ndarray:
    """Centres (k + 1/2)/n, k = 0 .. n - 1, of n uniform bins of [0, 1]."""
    return (np.arange(n) + 0.5) / n


def landing_cdf(density, x1=None, x2=None, source: str = "table") -> np.ndarray:
    """The (n1, n2 + 1) cumulative table of the conditional density ``density`` (n1, n2) (module
    docstring); ``x1``, ``x2`` the bin centres (checked uniform when given). ``ValueError``
    naming ``source`` for a table that is not a conditional density."""
    f = np.array(density, dtype=np.float64)
    if f.ndim != 2 or min(f.shape) < 1:
        raise ValueError(f"{source}: {VARIABLE} must be a 2-d table (w1_frac, w2_frac), got shape {f.shape}")
    for name, centres, n in (("w1_frac", x1, f.shape[0]), ("w2_frac", x2, f.shape[1])):
        if centres is not None and not np.allclose(centres, uniform_centres(n), rtol=0.0, atol=CENTRE_ATOL):
            raise ValueError(f"{source}: {name} is not the centres (k + 1/2)/{n} of {n} uniform bins of [0, 1]")
    nan_row = np.isnan(f).all(axis=1)
    bad = ~nan_row[:, None] & ~(np.isfinite(f) & (f >= 0.0))
    if bad.any():
        i, k = np.argwhere(bad)[0]
        raise ValueError(
            f"{source}: {VARIABLE}[{i}, {k}] = {float(f[i, k])!r} is out of range: a density is finite and >= 0 "
            "(only a whole row may be NaN: no data)"
        )
    total = np.where(nan_row, 0.0, np.nansum(f, axis=1)) / f.shape[1]
    data = total > 0.0
    if not data.any():
        raise ValueError(f"{source}: {VARIABLE} has no row with data")
    off = data & ~np.isclose(total, 1.0, rtol=ROW_RTOL, atol=0.0)
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise ValueError(
            f"{source}: {VARIABLE} row {i} integrates to {total[i]:.6g} over w2_frac, not 1: not a conditional density"
        )
    rows = np.flatnonzero(data)
    nearest = rows[np.argmin(np.abs(np.arange(f.shape[0])[:, None] - rows[None, :]), axis=1)]
    f = f[nearest]
    cdf = np.zeros((f.shape[0], f.shape[1] + 1))
    cdf[:, 1:] = np.cumsum(f, axis=1)
    cdf /= cdf[:, -1:]
    cdf[:, -1] = 1.0
    return cdf


def stationary_law(cdf: np.ndarray, source: str = "table") -> np.ndarray:
    """The stationary law pi (n2,) of the landing chain of the cumulative table ``cdf`` (n1 = n2
    bins; module docstring); ``ValueError`` naming ``source`` where it is not unique."""
    P = np.diff(np.asarray(cdf, dtype=np.float64), axis=1)
    if P.shape[0] != P.shape[1]:
        raise ValueError(f"{source}: a stationary start needs as many w1_frac as w2_frac bins, got {P.shape}")
    values, vectors = np.linalg.eig(P.T)
    ones = np.flatnonzero(np.abs(values - 1.0) < 1e-9)
    if ones.size != 1:
        raise ValueError(
            f"{source}: the landing chain has {ones.size} stationary laws (closed classes of bins), "
            "so no stationary start: use start = bed"
        )
    pi = np.abs(np.real(vectors[:, ones[0]]))
    return pi / pi.sum()


def start_table(cdf: np.ndarray, d: float, W: float, source: str = "table") -> np.ndarray:
    """The cumulative bin weights (n2 + 1,) of the stationary start (module docstring) of the landing
    table ``cdf`` in a bed whose surface lies d [m] from the axis with half-chord W [m]."""
    pi = stationary_law(cdf, source)
    n = pi.size
    weights = pi * np.arctan2(W * (np.arange(n) + 1.0) / n, d)
    out = np.zeros(n + 1)
    out[1:] = np.cumsum(weights) / weights.sum()
    out[-1] = 1.0
    return out


def renewal_table(cdf: np.ndarray, d: float, W: float, source: str = "table") -> np.ndarray:
    """The cumulative stationary law (n2 + 1,) of the landing points of ``cdf``, from which the renewal start
    draws a cycle's w1 (:func:`rotdisp.montecarlo.kernel.renewal_position`; ``d``, ``W`` as :func:`start_table`
    takes them, unused)."""
    pi = stationary_law(cdf, source)
    out = np.zeros(pi.size + 1)
    out[1:] = np.cumsum(pi)
    out[-1] = 1.0
    return out


def read_landing_cdf(path: str | PathLike, variable: str = VARIABLE) -> np.ndarray:
    """:func:`landing_cdf` of the table ``variable`` (default ``landing_density``; a DEM point file also
    has the cycles' ``cycle_landing_density``, :mod:`rotdisp.dem.cycles`) in the NetCDF file ``path``."""
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            if variable not in ds.variables:
                raise ValueError(
                    f"{str(path)!r}: variable {variable!r} missing (the landing table of mixing tabulated)"
                )
            table = ds[variable].load()
    except (OSError, RuntimeError) as err:
        raise ValueError(f"{str(path)!r} cannot be read as NetCDF: {err}") from None
    if table.dims != DIMS:
        raise ValueError(f"{str(path)!r}: {variable} has dims {table.dims}, expected {DIMS}")
    return landing_cdf(table.values, table[DIMS[0]].values, table[DIMS[1]].values, source=str(path))
