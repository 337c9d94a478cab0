"""A tiny drum end to end through ``rotdisp dem``; exact restart; bad input."""
import numpy as np
import pytest
import xarray as xr

from rotdisp.cli import main
from rotdisp.dem.params import DEMParams
from rotdisp.dem.simulate import simulate


pytestmark = pytest.mark.usefixtures("one_thread")


#: a few hundred spheres (R = 3 cm, L = 12 mm: 316), a fraction of a second
TINY = ["--radius", "0.03", "--length", "0.012", "--settle", "0.1", "--warmup", "0.04", "--duration", "0.1",
        "--dt-out", "0.02"]


def test_tiny_drum_through_the_command_line(tmp_path):
    out = tmp_path / "traj.nc"
    assert main(["dem", *TINY, "-o", str(out), "--no-progress", "--checkpoint-interval", "0.05"]) == 0
    ds = xr.open_dataset(out)
    assert ds.sizes == {"time": 6, "particle": 316}
    assert ds.time.values == pytest.approx(0.04 + 0.02 * np.arange(6))
    for name in ("x", "y", "z", "diameter", "time", "particle"):
        assert "units" in ds[name].attrs and "long_name" in ds[name].attrs
    assert ds.x.dims == ("time", "particle") and ds.diameter.dims == ("particle",)
    for key in ("t_col", "restitution", "fill_measured", "roughener_phase0", "n_particles", "k_n", "beta",
                "n_rougheners", "roughener_diameter", "dt", "seed", "parameters", "rotdisp_version"):
        assert key in ds.attrs
    assert ds.attrs["n_particles"] == 316 and ds.attrs["t_col"] == pytest.approx(3.677e-4, rel=1e-3)
    r = np.hypot(ds.x, ds.y)
    assert float(r.max()) < 0.03 - 1.4e-3  # inside the rougheners
    assert float(ds.y.mean()) < -0.01  # a bed at the bottom
    assert float(np.abs(ds.z.diff("time")).max()) < 0.006  # unwrapped: no jumps by L
    assert 0.1 < ds.attrs["fill_measured"] < 0.4
    assert np.all((ds.diameter >= 2.85e-3) & (ds.diameter <= 3.15e-3))
    assert not list(tmp_path.glob("*.parts")) and not list(tmp_path.glob("*.ckpt*"))


def test_restart_reproduces_uninterrupted_run(tmp_path):
    """A run stopped (as if killed) mid-warm-up and again mid-record, then resumed twice,
    writes exactly the same numbers as an uninterrupted run."""
    p = DEMParams(radius=0.03, length=0.012, settle=0.02, warmup=0.02, duration=0.04, dt_out=0.01, seed=3)
    ref = simulate(p, tmp_path / "ref.nc", progress=False, checkpoint_interval=0.01)
    out = tmp_path / "cut.nc"
    assert simulate(p, out, progress=False, checkpoint_interval=0.01, stop_after=3333) is None
    assert simulate(p, out, progress=False, checkpoint_interval=0.01, stop_after=2500, resume=True) is None
    assert simulate(p, out, progress=False, checkpoint_interval=0.01, resume=True) == out
    a, b = xr.open_dataset(ref), xr.open_dataset(out)
    for name in ("x", "y", "z", "diameter", "time"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    assert a.attrs["fill_measured"] == b.attrs["fill_measured"]
    with pytest.raises(ValueError, match="checkpoint"):
        simulate(p, out, resume=True, progress=False)


def test_bad_input_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "bad.nc"
    assert main(["dem", *TINY, "--dt", "2e-5", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "dt = 2e-05" in err and "t_col/30" in err
    assert main(["dem", *TINY, "--length", "0.013", "-o", str(out)]) == 2
    assert "length" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
