"""Output helpers shared by every model: provenance attributes and atomic NetCDF writes.

Every file rotdisp writes goes through :func:`write_netcdf`, which writes to a
temporary file in the destination directory and renames it into place, so an
interrupted run never leaves a truncated file under the final name.
"""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import xarray as xr

import rotdisp

CONVENTIONS = "CF-1.8"


def provenance(params: Any = None, **extra: Any) -> dict[str, Any]:
    """Global attributes that make an output file self-describing.

    ``params`` (a dataclass or mapping) is stored both as individual
    attributes (numbers and strings only) and as one JSON string
    ``parameters``; ``extra`` entries are added as they are.
    """
    attrs: dict[str, Any] = {"Conventions": CONVENTIONS, "rotdisp_version": rotdisp.__version__}
    if params is not None:
        mapping = asdict(params) if is_dataclass(params) else dict(params)
        attrs["parameters"] = json.dumps(mapping, sort_keys=True, default=str)
        for key, value in mapping.items():
            if isinstance(value, bool):
                attrs[key] = int(value)
            elif isinstance(value, (int, float, str)):
                attrs[key] = value
    attrs.update(extra)
    return attrs


def write_netcdf(ds: xr.Dataset, path: str | os.PathLike, **to_netcdf_kwargs: Any) -> Path:
    """Write ``ds`` to ``path`` atomically (temporary file in the same directory, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, **to_netcdf_kwargs)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
