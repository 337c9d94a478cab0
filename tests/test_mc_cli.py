"""``rotdisp mc`` and ``python -m rotdisp``: options, output file, errors."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from helpers import perfect_table, write_table

from rotdisp import montecarlo as mc
from rotdisp.cli import main

ARGS = [
    "mc",
    "--fill",
    "0.26",
    "--beta",
    "7.5",
    "--gamma",
    "28",
    "--mixing",
    "perfect",
    "--sigma",
    "0.055",
    "--particles",
    "2000",
    "--seed",
    "5",
    "--t-end",
    "12",
    "--dt-out",
    "0.12",
]


def test_mc_writes_the_same_numbers_as_the_api(tmp_path):
    out = tmp_path / "out.nc"
    assert main(ARGS + ["-o", str(out), "--rps", "1/12"]) == 0
    ds = xr.open_dataset(out)
    ref = mc.simulate(0.26, 7.5, 28.0, "perfect", 0.055, 2000, 5, 12.0, 0.12)
    for name in ["rmsd", "mean_dz", "rmsd_se", "mean_dz_se"]:
        np.testing.assert_array_equal(ds[name].values, ref[name].values)
        assert ds[name].attrs["units"] == ref[name].attrs["units"]
    assert ds.t.attrs["units"] == "s"
    assert ds.attrs["tan_alpha"] == pytest.approx(ref.attrs["tan_alpha"])
    assert ds.attrs["seed"] == 5 and ds.attrs["mixing"] == "perfect"
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left behind


def test_bad_option_is_a_clear_error_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out.nc"
    bad = ARGS.copy()
    bad[bad.index("--gamma") + 1] = "5"
    assert main(bad + ["-o", str(out)]) == 2
    assert "gamma" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_help_lists_every_option_with_its_unit(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["mc", "--help"])
    assert exc.value.code == 0
    options = " ".join(capsys.readouterr().out.split("options:", 1)[1].split())
    for option, unit in [
        ("--fill", "1"),
        ("--beta", "degree"),
        ("--gamma", "degree"),
        ("--sigma", "1"),
        ("--t-end", "s"),
        ("--dt-out", "s"),
        ("--radius", "m"),
        ("--rps", "rev/s"),
        ("--particles", "1"),
        ("--seed", "1"),
        ("--mixing-p", "1"),
        ("--transit-t0", "s"),
        ("--transit-slope", "s/m"),
    ]:
        help_text = options.split(option + " ", 1)[1].split(" --", 1)[0]
        assert f"[{unit}]" in help_text, (option, help_text)
    assert "--mixing {perfect,none,partial,tabulated}" in options and "--landing-table LANDING_TABLE" in options
    top = subprocess.run([sys.executable, "-m", "rotdisp", "--help"], capture_output=True, text=True)
    assert top.returncode == 0 and "mc" in top.stdout


def test_mc_runs_the_new_mixing_models_and_the_layer_time_as_the_api(tmp_path):
    table = write_table(tmp_path / "table.nc", perfect_table(20))
    for extra, kw in (
        (["--mixing", "partial", "--mixing-p", "1/3"], dict(mixing="partial", mixing_p=1 / 3)),
        (["--mixing", "tabulated", "--landing-table", table], dict(mixing="tabulated", landing_table=table)),
        (["--transit-t0", "0.5", "--transit-slope", "4"], dict(mixing="perfect", transit_t0=0.5, transit_slope=4.0)),
    ):
        out = tmp_path / "out.nc"
        assert main(ARGS + extra + ["-o", str(out)]) == 0
        ref = mc.simulate(0.26, 7.5, 28.0, sigma=0.055, particles=2000, seed=5, t_end=12.0, dt_out=0.12, **kw)
        with xr.open_dataset(out) as ds:
            np.testing.assert_array_equal(ds["rmsd"].values, ref["rmsd"].values)
            assert ds.attrs["mixing"] == kw["mixing"]
        out.unlink()
