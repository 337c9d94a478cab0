"""Atomic NetCDF writes and provenance attributes."""
import os
import stat

import numpy as np
import pytest
import xarray as xr

import rotdisp
from rotdisp.io import provenance, write_netcdf


def test_write_is_atomic_and_leaves_no_temporary(tmp_path):
    ds = xr.Dataset({"a": ("t", np.arange(3.0), {"units": "m", "long_name": "a"})})
    out = write_netcdf(ds, tmp_path / "sub" / "x.nc")
    assert list(out.parent.iterdir()) == [out]
    assert stat.S_IMODE(os.stat(out).st_mode) == 0o666 & ~_umask()
    xr.testing.assert_identical(xr.open_dataset(out).load(), ds)


def test_failed_write_keeps_the_old_file_and_cleans_up(tmp_path):
    out = tmp_path / "x.nc"
    write_netcdf(xr.Dataset({"a": ("t", [1.0])}), out)
    bad = xr.Dataset({"a": ("t", [object()])})  # netCDF cannot store a Python object
    with pytest.raises(ValueError):
        write_netcdf(bad, out)
    assert list(tmp_path.iterdir()) == [out]
    assert xr.open_dataset(out).a.values.tolist() == [1.0]


def test_provenance_records_version_and_parameters():
    attrs = provenance({"fill": 0.26, "mixing": "none", "flag": True, "grid": [1, 2]}, seed=3)
    assert attrs["rotdisp_version"] == rotdisp.__version__ and attrs["Conventions"].startswith("CF")
    assert attrs["fill"] == 0.26 and attrs["mixing"] == "none" and attrs["flag"] == 1 and attrs["seed"] == 3
    assert "grid" not in attrs and '"grid": [1, 2]' in attrs["parameters"]


def _umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
