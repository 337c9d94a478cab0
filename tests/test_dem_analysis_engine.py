"""A tiny drum end to end: ``rotdisp dem`` writes a trajectory, ``rotdisp dem-analyse`` reads it.

This checks the contract between the engine and the analysis on a real (if tiny and
far from steady) trajectory; the science (gamma near 28 degrees, RMSD shape) needs
long runs and lives in validation/dem_validation.py.
"""

import math

import numpy as np
import pytest
import xarray as xr
from helpers import TINY_DEM

from rotdisp.cli import main

TINY = [*TINY_DEM, "--seed", "5"]


def test_tiny_drum_through_engine_and_analysis(tmp_path, capsys):
    traj, out, figs = tmp_path / "traj.nc", tmp_path / "analysis.nc", tmp_path / "figs"
    assert main(["dem", *TINY, "-o", str(traj), "--no-progress"]) == 0
    options = "--segment 0.04 --segments 2 --observation 0.06 --bin 0.004".split()
    assert main(["dem-analyse", str(traj), "-o", str(out), *options, "--figures", str(figs)]) == 0
    assert "angle of repose" in capsys.readouterr().out
    with xr.open_dataset(traj) as t, xr.open_dataset(out) as res:
        assert res.sizes["t"] == 3 and res.sizes["segment"] == 2
        assert res.attrs["source_parameters"] == t.attrs["parameters"]
        # independent evaluation of Eq. 2 on the first segment, straight from the file
        z = t["z"].values.astype(np.float64)
        np.testing.assert_allclose(res["rmsd_segment"].values[0], np.var(z[0:3] - z[0], axis=1), rtol=1e-10)
        # a bed at the bottom of a barely turned drum: a surface is found, the angles are angles
        assert 0.0 <= float(res["psi"]) < 45.0
        assert float(res["gamma"]) == pytest.approx(
            math.degrees(math.acos(math.cos(math.radians(float(res["psi"]))) * math.cos(math.radians(7.5))))
        )
        assert 0.05 < float(res["fill_surface"]) < 0.5 and 0.05 < float(res["fill_packing"]) < 0.5
        assert 0.3 < float(res["packing_fraction"]) < 0.74  # a granular bed, below close packing
        assert int(res["displacement_count"].sum()) == t.sizes["particle"]  # one window of 0.06 s in 0.1 s
    for name in ("rmsd.png", "surface.png", "snapshot.png", "displacement_map.png"):
        assert (figs / name).stat().st_size > 10_000
