"""Several Monte Carlo runs in one process (rotdisp.montecarlo.batch), and the source stamp that
makes the workflow rerun them when their code changes (rotdisp.kernelcache.sources_stamp)."""

import io
import re

import numpy as np
import pytest
import xarray as xr

from rotdisp import kernelcache
from rotdisp.montecarlo import simulate
from rotdisp.montecarlo.batch import command_line, run_points

RUN = dict(fill=0.26, beta=7.5, gamma=28.0, mixing="perfect", sigma=0.055, particles=300, seed=3, t_end=2.0, dt_out=0.5)


def test_each_run_is_written_as_simulate_returns_it_and_logged_as_a_command(tmp_path):
    runs = [RUN, dict(RUN, beta=5.0, seed=4)]
    outs = [tmp_path / "a.nc", tmp_path / "b.nc"]
    log = io.StringIO()
    run_points(runs, outs, log=log)
    for run, out in zip(runs, outs):
        with xr.open_dataset(out) as ds:
            np.testing.assert_array_equal(ds["rmsd"].values, simulate(**run)["rmsd"].values)
        assert command_line(run, out) in log.getvalue()
    assert "rotdisp mc --fill 0.26 --beta 5.0 --gamma 28.0 --mixing perfect" in log.getvalue()


@pytest.mark.parametrize(
    "runs, outs, word",
    [
        ([RUN, dict(RUN, gamma=5.0)], ["a.nc", "b.nc"], "gamma"),
        ([RUN, RUN], ["a.nc", "a.nc"], "same output"),
        ([RUN], ["a.nc", "b.nc"], "one output per run"),
        ([RUN, RUN], ["a.nc", "missing_dir/b.nc"], "existing directory"),
        ([RUN, dict(RUN, colour=1)], ["a.nc", "b.nc"], "colour"),
    ],
)
def test_bad_runs_or_paths_are_refused_before_any_run(tmp_path, runs, outs, word):
    with pytest.raises(ValueError, match=word):
        run_points(runs, [tmp_path / o for o in outs])
    assert list(tmp_path.iterdir()) == []


def test_a_bad_landing_table_is_refused_before_any_run(tmp_path):
    table = tmp_path / "table.nc"
    x = (np.arange(4) + 0.5) / 4
    xr.Dataset(
        {"landing_density": (("w1_frac", "w2_frac"), -np.ones((4, 4)))}, coords={"w1_frac": x, "w2_frac": x}
    ).to_netcdf(table)
    bad = dict(RUN, mixing="tabulated", landing_table=str(table))
    with pytest.raises(ValueError, match=r"b.nc.*landing_density\[0, 0\] = -1.0 is out of range"):
        run_points([RUN, bad], [tmp_path / "a.nc", tmp_path / "b.nc"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.nc"]


def test_a_file_with_the_same_run_and_code_is_kept_and_any_change_reruns_it(tmp_path):
    out = tmp_path / "a.nc"
    run_points([RUN], [out], code="c1")
    first = out.stat().st_ino, out.stat().st_mtime_ns
    log = io.StringIO()
    run_points([RUN], [out], code="c1", log=log)
    assert (out.stat().st_ino, out.stat().st_mtime_ns) == first and "kept" in log.getvalue()
    for run, code in ((RUN, "c2"), (dict(RUN, particles=301), "c2"), (dict(RUN, seed=5), "c2")):
        log = io.StringIO()
        run_points([run], [out], code=code, log=log)
        assert "kept" not in log.getvalue() and "same as" in log.getvalue()
        with xr.open_dataset(out) as ds:
            assert ds.attrs["code_sha256"] == code and ds.attrs["particles"] == run["particles"]
    out.write_bytes(b"not netcdf")  # a damaged file is never kept
    log = io.StringIO()
    run_points([dict(RUN, seed=5)], [out], code="c2", log=log)
    assert "same as" in log.getvalue()


def test_sources_stamp_follows_every_source_file_of_the_named_parts(tmp_path, monkeypatch):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 1\n")
    monkeypatch.setattr(kernelcache, "_ROOT", tmp_path)
    before = kernelcache.sources_stamp("pkg", "b.py")
    assert kernelcache.sources_stamp("pkg", "b.py") == before
    (tmp_path / "pkg" / "a.py").write_text("x = 2\n")
    assert kernelcache.sources_stamp("pkg", "b.py") != before
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "pkg" / "c.py").write_text("")  # a new module counts too
    assert kernelcache.sources_stamp("pkg", "b.py") != before
    with pytest.raises(ValueError, match=re.escape("nothing.py")):
        kernelcache.sources_stamp("nothing.py")
