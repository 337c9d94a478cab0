"""Several Monte Carlo runs in one process: a slice of the sweep's grid (one workflow job).

Start-up (interpreter, imports, loading the compiled kernel) costs about 2 s per process and a
run of the default sweep about 0.1 s, so the workflow runs the points of one (fill, mixing,
sigma) slice in one job. Every run and every output path is checked before the first run; each
file is written atomically as soon as its run is done, so a job killed half-way keeps the files
it finished. With ``code`` (a stamp of the sources, stored as the attribute ``code_sha256``), a
point whose existing file holds the same parameters and code is kept instead of run again: adding
a value to one axis of the grid runs only the new points.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from os import PathLike
from pathlib import Path
from typing import TextIO

import xarray as xr

from rotdisp.io import write_netcdf
from rotdisp.montecarlo.kiln import ResidenceParams
from rotdisp.montecarlo.landing import read_landing_cdf
from rotdisp.montecarlo.model import run
from rotdisp.montecarlo.params import MonteCarloParams
from rotdisp.montecarlo.rtd import residence


def command_line(run: Mapping, output: str | PathLike) -> str:
    """The ``rotdisp mc`` command that repeats ``run`` (keyword arguments of ``simulate``) alone."""
    opts = " ".join(
        f"--{k.replace('_', '-')} {v!r}" if not isinstance(v, str) else f"--{k.replace('_', '-')} {v}"
        for k, v in run.items()
    )
    return f"rotdisp mc {opts} -o {output}"


#: what a job runs, by kind: the parameter class and the function from its parameters to the point
#: file's Dataset (``mc``: RMSD(t), :func:`rotdisp.montecarlo.model.run`; ``rtd``: the residence
#: times of the kilns, :func:`rotdisp.montecarlo.rtd.residence`)
KINDS = {"mc": (MonteCarloParams, run), "rtd": (ResidenceParams, residence)}


def check_runs(
    runs: Sequence[Mapping], outputs: Sequence[str | PathLike], kind: str = "mc"
) -> list[MonteCarloParams | ResidenceParams]:
    """Validate every run (parameters of :data:`KINDS`' class for ``kind``) and its output path;
    ``ValueError`` naming the first bad one."""
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r} is not one of {sorted(KINDS)}")
    cls = KINDS[kind][0]
    if len(runs) != len(outputs):
        raise ValueError(f"{len(runs)} runs but {len(outputs)} output files; one output per run")
    if len({str(Path(o).resolve()) for o in outputs}) != len(outputs):
        raise ValueError("two runs write the same output file")
    params = []
    for kwargs, out in zip(runs, outputs):
        try:
            params.append(cls(**kwargs))
            if isinstance(params[-1], MonteCarloParams) and params[-1].mixing == "tabulated":
                read_landing_cdf(params[-1].landing_table, params[-1].landing_variable)  # its content, before any run
        except (TypeError, ValueError) as err:
            raise ValueError(f"run for {str(out)!r}: {err}") from None
        parent = Path(out).parent
        if Path(out).is_dir() or not parent.is_dir():
            raise ValueError(f"output = {str(out)!r}: must be a file in an existing directory")
    return params


def is_current(path: str | PathLike, p: MonteCarloParams | ResidenceParams, code: str) -> bool:
    """True if ``path`` is a readable Monte Carlo point file of exactly ``p`` written by ``code``."""
    try:
        with xr.open_dataset(path) as ds:
            attrs = dict(ds.attrs)
    except (OSError, ValueError, RuntimeError):
        return False
    try:
        stored = json.loads(attrs.get("parameters", ""))
    except ValueError:
        return False
    return attrs.get("code_sha256") == code and stored == json.loads(json.dumps(asdict(p)))


def run_points(
    runs: Sequence[Mapping],
    outputs: Sequence[str | PathLike],
    *,
    code: str | None = None,
    log: TextIO = sys.stderr,
    kind: str = "mc",
) -> None:
    """Run the Monte Carlo model for each of ``runs`` (keyword arguments of
    :func:`rotdisp.montecarlo.simulate`, or of :class:`~rotdisp.montecarlo.rtd.ResidenceParams`
    for ``kind="rtd"``) and write its Dataset atomically to the matching output.

    Every run and path is validated first (nothing runs if one is bad). With ``code``, an output
    that already holds the same run of the same code (:func:`is_current`) is kept. ``log``
    receives, per run, its wall time and the equivalent ``rotdisp mc`` command (for ``rtd``: its
    parameters).
    """
    params = check_runs(runs, outputs, kind)
    model = KINDS[kind][1]
    for p, spec, out in zip(params, runs, outputs):
        if code is not None and is_current(out, p, code):
            print(f"[  kept   ] {out}: same parameters and code", file=log, flush=True)
            continue
        t0 = time.perf_counter()
        ds = model(p)
        if code is not None:
            ds.attrs["code_sha256"] = code
        write_netcdf(ds, out)
        what = f"same as: {command_line(spec, out)}" if kind == "mc" else f"{out}: {json.dumps(dict(spec))}"
        print(f"[{time.perf_counter() - t0:7.3f} s] {what}", file=log, flush=True)
