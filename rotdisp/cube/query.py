"""``rotdisp query``: print a selection of a results cube (``results/rmsd.nc``) as a table or CSV.

    rotdisp query results/rmsd.nc                         # what the cube holds
    rotdisp query results/rmsd.nc rmsd_mc --sel fill=0.26 mixing=perfect beta=7.5 gamma=28 sigma=0 --at tn=2.5
    rotdisp query results/rmsd.nc tan_alpha --csv

``--sel DIM=VALUE[,VALUE...]`` picks coordinate values exactly (numbers compared as floats, to a
relative 1e-9, so ``gamma=28`` finds 28.0); ``--at t=SECONDS`` or ``--at tn=REVOLUTIONS`` picks
the nearest output time, which must lie within half an output interval. Every dimension left
unselected becomes a column; one row per remaining combination. A name or value not in the cube
is a ``ValueError`` listing what is there.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from collections.abc import Sequence

import numpy as np

from rotdisp.io import open_netcdf
from rotdisp.validation import parse_number

#: relative tolerance for matching a typed number with a coordinate value
RTOL = 1e-9


def add_parser(sub) -> None:
    """Register ``rotdisp query`` on the sub-parsers ``sub`` (:func:`rotdisp.cli.build_parser`)."""
    p = sub.add_parser(
        "query",
        help="print a selection of a results cube (results/rmsd.nc) as a table or CSV",
        description="Print a selection of a variable of a results cube as a table (or CSV): one row per "
        "combination of the dimensions left unselected. Without VARIABLE, list the cube's variables, "
        "dimensions and coordinate values.",
    )
    p.add_argument("cube", help="results cube NetCDF file, e.g. results/rmsd.nc")
    p.add_argument(
        "variable", nargs="?", help="data variable to print, e.g. rmsd_mc [its units]; omit to list the cube"
    )
    p.add_argument(
        "--sel",
        nargs="+",
        action="extend",  # a second --sel adds to the first (a dimension named twice is refused)
        default=[],
        metavar="DIM=VALUE[,VALUE...]",
        help="keep only these coordinate values, in the coordinate's units "
        "(fill [1], beta and gamma [degree], mixing, sigma [1], t [s])",
    )
    p.add_argument(
        "--at",
        metavar="t=SECONDS|tn=REVOLUTIONS",
        help="read at the output time nearest to t [s] or to tn [revolutions]",
    )
    p.add_argument("--csv", action="store_true", help="write CSV instead of an aligned table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``rotdisp query`` with the parsed ``args``; returns the exit status."""
    sel, at = parse_selection(args.sel), parse_at(args.at)  # the arguments first, then the file
    with open_netcdf(args.cube, "cube") as ds:
        if args.variable is None:
            sys.stdout.write(describe(ds))
            return 0
        da = select(ds, args.variable, sel, at)
        try:
            da = da.load()
        except (OSError, RuntimeError) as err:  # a damaged file whose header was readable
            reason = " ".join(str(err).split())[:200]
            raise ValueError(f"cube = {args.cube!r}: {args.variable} could not be read ({reason})") from None
    header, rows = table(da)
    sys.stdout.write(format_csv(header, rows) if args.csv else format_table(header, rows))
    return 0


def _split_pair(text: str, what: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name or not value:
        raise ValueError(f"{what} {text!r} must look like NAME=VALUE")
    return name.strip(), value.strip()


def parse_selection(items: Sequence[str]) -> dict[str, list[str]]:
    """``["fill=0.26", "beta=5,7.5"]`` -> ``{"fill": ["0.26"], "beta": ["5", "7.5"]}``."""
    out: dict[str, list[str]] = {}
    for item in items:
        name, value = _split_pair(item, "--sel")
        if name in out:
            raise ValueError(f"--sel names {name!r} twice")
        values = [v.strip() for v in value.split(",")]
        if not all(values):
            raise ValueError(f"--sel {item!r}: an empty value; give DIM=VALUE[,VALUE...]")
        out[name] = values
    return out


def parse_at(text: str | None) -> tuple[str, float] | None:
    """``"tn=2.5"`` -> ``("tn", 2.5)``; the coordinate must be t or tn."""
    if text is None:
        return None
    name, value = _split_pair(text, "--at")
    if name not in ("t", "tn"):
        raise ValueError(f"--at {text!r}: the time coordinate must be t [s] or tn [revolutions], got {name!r}")
    try:
        return name, parse_number(value)
    except ValueError as err:
        raise ValueError(f"--at {text!r}: {err}") from None


def _listing(values: np.ndarray) -> str:
    shown = [str(v) if isinstance(v, str) else f"{v:g}" for v in values[:20]]
    more = f", ... ({values.size} values)" if values.size > 20 else ""
    return ", ".join(shown) + more


def _match(coord, texts: list[str], dim: str) -> list:
    """The coordinate values of ``coord`` named by ``texts``, or ``ValueError`` listing the values."""
    values = coord.values
    chosen = []
    for text in texts:
        if values.dtype.kind in "fiu":
            try:
                x = parse_number(text)
            except ValueError:
                raise ValueError(f"{dim} = {text!r} is not a number; {dim} has values {_listing(values)}") from None
            hit = np.flatnonzero(np.isclose(values.astype(float), x, rtol=RTOL, atol=0.0))
        else:
            hit = np.flatnonzero(values.astype(str) == text)
        if hit.size == 0:
            units = coord.attrs.get("units", "")
            raise ValueError(
                f"{dim} = {text} is not in the cube; {dim} has values {_listing(values)}"
                + (f" [{units}]" if units else "")
            )
        chosen.append(values[hit[0]])
    return chosen


def select(ds, variable: str, sel: dict[str, list[str]], at: tuple[str, float] | None = None):
    """``ds[variable]`` restricted to the values in ``sel`` and to the output time ``at``."""
    if variable not in ds.data_vars:
        raise ValueError(f"variable {variable!r} is not in the cube; it has {', '.join(sorted(ds.data_vars))}")
    da = ds[variable]
    for dim, texts in sel.items():
        if dim not in da.dims:
            raise ValueError(f"{variable} has no dimension {dim!r}; its dimensions are {', '.join(da.dims)}")
        da = da.sel({dim: _match(da[dim], texts, dim)})
    if at is not None:
        name, x = at
        if "t" not in da.dims:
            raise ValueError(f"--at: {variable} does not depend on time; its dimensions are {', '.join(da.dims)}")
        if name not in da.coords:
            raise ValueError(f"--at: the cube has no coordinate {name!r} on t")
        axis = da[name].values.astype(float)
        k = int(np.argmin(np.abs(axis - x)))
        half_step = 0.5 * float(np.min(np.diff(axis))) if axis.size > 1 else 0.0
        if abs(axis[k] - x) > half_step * (1 + 1e-9):
            raise ValueError(
                f"--at {name}={x:g} is outside the output times: {name} runs from "
                f"{axis[0]:g} to {axis[-1]:g} in steps of {2 * half_step:g}"
            )
        da = da.isel(t=[k])
    return da


def table(da) -> tuple[list[str], list[list]]:
    """Header and rows of ``da``: one column per dimension (plus tn beside t), then the value."""
    units = da.attrs.get("units")
    header = []
    columns = []
    for dim in da.dims:
        header.append(dim)
        columns.append(dim)
        if dim == "t" and "tn" in da.coords:
            header.append("tn")
            columns.append("tn")
    header.append(f"{da.name} [{units}]" if units else str(da.name))
    values = np.asarray(da.values).ravel()
    index = np.unravel_index(np.arange(values.size), da.shape) if da.ndim else ()
    picks = [(da[col].values, index[da.dims.index("t" if col == "tn" else col)]) for col in columns]
    rows = [[coord[at[r]] for coord, at in picks] + [values[r]] for r in range(values.size)]
    return header, rows


def _text(v, precise: bool) -> str:
    if isinstance(v, (str, np.str_)):
        return str(v)
    if isinstance(v, (np.integer, int)):
        return str(int(v))
    return repr(float(v)) if precise else f"{float(v):.6g}"


def format_csv(header: list[str], rows: list[list]) -> str:
    """CSV with full float precision (``repr``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([_text(v, precise=True) for v in row])
    return buf.getvalue()


def format_table(header: list[str], rows: list[list]) -> str:
    """Right-aligned columns, floats to 6 significant digits."""
    cells = [header] + [[_text(v, precise=False) for v in row] for row in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(header))]
    return "".join("  ".join(c.rjust(w) for c, w in zip(r, widths)) + "\n" for r in cells)


def describe(ds) -> str:
    """A listing of the cube: variables with dimensions and units, coordinate values."""
    lines = ["variables:"]
    for name, var in ds.data_vars.items():
        lines.append(
            f"  {name}({', '.join(var.dims)}) [{var.attrs.get('units', '?')}]  {var.attrs.get('long_name', '')}"
        )
    lines.append("coordinates:")
    for name, coord in ds.coords.items():
        lines.append(f"  {name}({', '.join(coord.dims)}) [{coord.attrs.get('units', '?')}]: {_listing(coord.values)}")
    return "\n".join(lines) + "\n"
