"""A tiny drum end to end through ``rotdisp dem``; its --help; bad input; the --max-wall clock.

Kills, stops and resumes: tests/test_dem_resume.py."""

import time

import numpy as np
import pytest
import xarray as xr
from helpers import TINY_DEM

from rotdisp.cli import main
from rotdisp.dem.params import DEMParams

pytestmark = pytest.mark.usefixtures("one_thread")


TINY = TINY_DEM


def test_tiny_drum_through_the_command_line(tmp_path):
    out = tmp_path / "traj.nc"
    assert main(["dem", *TINY, "-o", str(out), "--no-progress", "--checkpoint-interval", "0.05"]) == 0
    ds = xr.open_dataset(out)
    assert ds.sizes == {"time": 6, "particle": 316}
    assert ds.time.values == pytest.approx(0.04 + 0.02 * np.arange(6))
    for name in ("x", "y", "z", "diameter", "time", "particle"):
        assert "units" in ds[name].attrs and "long_name" in ds[name].attrs
    assert ds.x.dims == ("time", "particle") and ds.diameter.dims == ("particle",)
    for key in (
        "t_col",
        "restitution",
        "fill_measured",
        "roughener_phase0",
        "n_particles",
        "k_n",
        "beta",
        "n_rougheners",
        "roughener_diameter",
        "dt",
        "seed",
        "parameters",
        "rotdisp_version",
    ):
        assert key in ds.attrs
    assert ds.attrs["n_particles"] == 316 and ds.attrs["t_col"] == pytest.approx(3.677e-4, rel=1e-3)
    r = np.hypot(ds.x, ds.y)
    assert float(r.max()) < 0.03 - 1.4e-3  # inside the rougheners
    assert float(ds.y.mean()) < -0.01  # a bed at the bottom
    assert float(np.abs(ds.z.diff("time")).max()) < 0.006  # unwrapped: no jumps by L
    assert 0.1 < ds.attrs["fill_measured"] < 0.4
    assert np.all((ds.diameter >= 2.85e-3) & (ds.diameter <= 3.15e-3))
    assert not list(tmp_path.glob("*.parts")) and not list(tmp_path.glob("*.ckpt*"))


def test_help_lists_every_parameter_with_unit_range_and_table1_default(capsys):
    """The options are generated from DEMParams: every field is an option, named as before."""
    with pytest.raises(SystemExit) as exc:
        main(["dem", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split("options:", 1)[1].split())
    for flag, unit, default in [
        ("--fill", "[1]", "0.26"),
        ("--beta", "[degree]", "7.5"),
        ("--rps", "[rev/s]", "1/12"),
        ("--k-n", "[N/m]", "2000"),
        ("--eta-n", "[1]", "0.22"),
        ("--dt", "[s]", "1e-05"),
        ("--n-particles", "[1]", "from fill and L"),
        ("--rho", "[kg/m^3]", "2500"),
        ("--roughener-phase0", "[rad]", "0"),
        ("--checkpoint-interval", "[s]", "10"),
        ("--max-wall", "[s]", "no limit"),
    ]:
        help_text = text.split(flag + " ", 1)[1].split(" --", 1)[0]
        assert unit in help_text and f"default {default}" in help_text, (flag, help_text)
    assert "allowed [0, 1/sqrt(2))" in text.split("--eta-n ", 1)[1]
    for name in DEMParams.__dataclass_fields__:
        assert "--" + name.replace("_", "-") + " " in text
    for flag in ("-o OUTPUT", "--resume", "--auto-resume", "--overwrite", "--threads", "--no-progress"):
        assert flag in text


def test_bad_input_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "bad.nc"
    assert main(["dem", *TINY, "--dt", "2e-5", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "dt = 2e-05" in err and "t_col/30" in err
    assert main(["dem", *TINY, "--length", "0.013", "-o", str(out)]) == 2
    assert "length" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


_IMPORTED = time.monotonic()


def test_max_wall_counts_from_the_start_of_the_process():
    """The process began before this module was imported, so its age is at least the time since then."""
    from rotdisp.dem.cli import process_start

    age = time.monotonic() - process_start()
    assert time.monotonic() - _IMPORTED <= age + 0.02 < 7 * 86400  # /proc's start time has 10 ms ticks


#: 20 spheres, 100 steps of settling and 100 of rotation, 11 frames
SMALL = (
    "--radius 0.016 --length 0.012 --n-particles 20 --n-rougheners 16 --settle 0.001 --warmup 0 --duration 0.001 "
    "--dt-out 0.0001"
)


def test_dem_batch_on_the_cpu_writes_the_files_of_the_single_runs(tmp_path, capsys):
    """`rotdisp dem-batch --backend cpu` of two drums (two seeds) writes each drum's trajectory with the data
    of its single `rotdisp dem` run, bit for bit; a bad --run is refused naming it, before any work."""
    for k in (1, 2):
        assert main(["dem", *f"{SMALL} --seed {k}".split(), "--no-progress", "-o", str(tmp_path / f"s{k}.nc")]) == 0
    runs = [arg for k in (1, 2) for arg in ("--run", f"{SMALL} --seed {k} -o {tmp_path / f'b{k}.nc'}")]
    assert main(["dem-batch", "--backend", "cpu", "--no-progress", *runs]) == 0
    for k in (1, 2):
        with xr.open_dataset(tmp_path / f"s{k}.nc") as single, xr.open_dataset(tmp_path / f"b{k}.nc") as batched:
            assert single.sizes == batched.sizes == {"time": 11, "particle": 20}
            assert batched.attrs["backend"] == "cpu" and batched.attrs["seed"] == k
            for name in single.variables:
                assert np.array_equal(single[name].values, batched[name].values), name
    before = sorted(tmp_path.iterdir())
    capsys.readouterr()
    bad = ["--run", f"{SMALL} -o {tmp_path / 'c1.nc'}", "--run", f"{SMALL} --mu -1 -o {tmp_path / 'c2.nc'}"]
    assert main(["dem-batch", "--backend", "cpu", *bad]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--run 2" in err and "mu = -1.0 is out of range" in err, err
    same = ["--run", f"{SMALL} -o {tmp_path / 'c1.nc'}", "--run", f"{SMALL} --seed 3 -o {tmp_path / 'c1.nc'}"]
    assert main(["dem-batch", "--backend", "cpu", *same]) == 2
    assert "more than one run" in capsys.readouterr().err and sorted(tmp_path.iterdir()) == before
