"""``rotdisp query``: selections of a results cube, printed as a table or CSV, and its error messages."""

import csv
import io

import numpy as np
import pytest
import xarray as xr

from rotdisp import cube
from rotdisp.cli import main
from rotdisp.cube import query
from rotdisp.io import write_netcdf
from rotdisp.montecarlo import simulate

GRID = dict(fill=[0.26, 0.5], beta=[5.0, 7.5], gamma=[28.0], mixing=["perfect", "none"], sigma=[0.0, 0.055])


@pytest.fixture(scope="module")
def cube_file(tmp_path_factory):
    runs = [
        (p, simulate(**p, particles=300, seed=cube.point_seed(5, p), t_end=12.0, dt_out=0.12))
        for p in cube.grid_points(GRID)
    ]
    path = tmp_path_factory.mktemp("query") / "rmsd.nc"
    write_netcdf(cube.combine({"mc": cube.gather(runs, "mc")}), path)
    return str(path)


@pytest.fixture(scope="module")
def ds(cube_file):
    with xr.open_dataset(cube_file) as d:
        return d.load()


def run_cli(capsys, *argv):
    rc = main(["query", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_csv_at_a_time_gives_the_cube_value_at_that_time(capsys, cube_file, ds):
    rc, out, _ = run_cli(
        capsys,
        cube_file,
        "rmsd_mc",
        "--sel",
        "fill=0.26",
        "mixing=perfect",
        "beta=7.5",
        "gamma=28",
        "sigma=0.055",
        "--at",
        "tn=0.5",
        "--csv",
    )
    assert rc == 0
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0] == ["fill", "beta", "gamma", "mixing", "sigma", "t", "tn", "rmsd_mc [m2]"]
    assert len(rows) == 2
    fill, beta, _gamma, mixing, _sigma, t, _tn, value = rows[1]
    assert (float(fill), float(beta), mixing, float(t)) == (0.26, 7.5, "perfect", 6.0)  # tn 0.5 = 6 s at n = 1/12
    want = ds["rmsd_mc"].sel(fill=0.26, mixing="perfect", beta=7.5, gamma=28.0, sigma=0.055, t=6.0).item()
    assert float(value) == want  # CSV keeps every digit (repr)


def test_table_has_one_row_per_unselected_combination(capsys, cube_file, ds):
    rc, out, _ = run_cli(capsys, cube_file, "mean_dz_mc", "--sel", "fill=0.5", "beta=5,7.5", "--at", "t=12")
    assert rc == 0
    lines = out.splitlines()
    assert lines[0].split() == ["fill", "beta", "gamma", "mixing", "sigma", "t", "tn", "mean_dz_mc", "[m]"]
    assert len(lines) == 1 + 2 * 2 * 2  # beta x mixing x sigma
    widths = {len(line) for line in lines}
    assert len(widths) == 1  # aligned columns
    last = lines[-1].split()
    want = (
        ds["mean_dz_mc"]
        .sel(fill=0.5, beta=float(last[1]), gamma=28.0, mixing=last[3], sigma=float(last[4]), t=12.0)
        .item()
    )
    assert float(last[-1]) == pytest.approx(want, rel=1e-5)  # table: 6 significant digits


def test_without_at_every_output_time_is_a_row(cube_file, ds):
    da = query.select(ds, "rmsd_mc", query.parse_selection(["fill=0.5", "beta=5", "mixing=none", "sigma=0"]))
    header, rows = query.table(da)
    assert len(rows) == ds.sizes["t"]
    np.testing.assert_array_equal([r[-1] for r in rows], da.values.ravel())
    np.testing.assert_array_equal([r[header.index("tn")] for r in rows], ds["tn"].values)


def test_variable_without_time(capsys, cube_file, ds):
    _rc, out, _ = run_cli(capsys, cube_file, "tan_alpha", "--csv")
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0] == ["beta", "gamma", "tan_alpha [1]"] and len(rows) == 3
    assert float(rows[2][2]) == ds["tan_alpha"].sel(beta=7.5, gamma=28.0).item()


def test_listing_names_every_variable_and_coordinate(capsys, cube_file, ds):
    rc, out, _ = run_cli(capsys, cube_file)
    assert rc == 0
    for name in list(ds.data_vars) + list(ds.coords):
        assert f"  {name}(" in out
    assert "0.26, 0.5" in out and "none, perfect" in out


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["rmsd"], "variable 'rmsd' is not in the cube; it has "),
        (["rmsd_mc", "--sel", "fill=0.3"], "fill = 0.3 is not in the cube; fill has values 0.26, 0.5"),
        (["rmsd_mc", "--sel", "mixing=partial"], "mixing has values none, perfect"),
        (
            ["rmsd_mc", "--sel", "omega=1"],
            "no dimension 'omega'; its dimensions are fill, beta, gamma, mixing, sigma, t",
        ),
        (["rmsd_mc", "--sel", "beta=abc"], "beta = 'abc' is not a number"),
        (["rmsd_mc", "--sel", "fill"], "must look like NAME=VALUE"),
        (["rmsd_mc", "--sel", "fill=0.26", "fill=0.5"], "twice"),
        (["rmsd_mc", "--at", "tn=2"], "outside the output times: tn runs from 0 to 1"),
        (["rmsd_mc", "--at", "s=2"], "must be t [s] or tn [revolutions]"),
        (["tan_alpha", "--at", "t=1"], "does not depend on time"),
    ],
)
def test_bad_names_and_values_are_errors_that_list_what_is_there(capsys, cube_file, argv, needle):
    rc, out, err = run_cli(capsys, cube_file, *argv)
    assert rc == 2 and out == ""
    assert needle in err
    if argv == ["rmsd"]:
        assert "mean_dz_mc, mean_dz_se_mc, rmsd_mc, rmsd_se_mc, seed_mc, tan_alpha" in err


def test_at_picks_the_nearest_output_time_within_half_a_step(ds):
    da = query.select(ds, "rmsd_mc", {}, ("t", 6.05))  # 6.05 s is nearest 6.0 s (grid 0.12 s)
    assert da["t"].values.tolist() == [6.0]
    da = query.select(ds, "rmsd_mc", {}, ("t", 12.06))  # within half a step of the last time
    assert da["t"].values.tolist() == [12.0]
    with pytest.raises(ValueError, match="outside"):
        query.select(ds, "rmsd_mc", {}, ("t", 12.07))


def test_numbers_match_to_a_relative_1e9():
    coord = xr.DataArray([5.0, 7.5], dims="beta")
    assert query._match(coord, ["5", "7.50000000001"], "beta") == [5.0, 7.5]
    with pytest.raises(ValueError, match="not in the cube"):
        query._match(coord, ["7.5001"], "beta")


def test_a_closed_stdout_ends_quietly(cube_file, capsys, monkeypatch):
    """``rotdisp query ... | head -1``: the reader goes away; no traceback, status 1."""
    import os
    import sys

    read_end, write_end = os.pipe()

    class Gone(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def fileno(self):
            return write_end

    monkeypatch.setattr(sys, "stdout", Gone())
    assert main(["query", cube_file]) == 1
    assert capsys.readouterr().err == ""
    os.close(read_end)
    os.close(write_end)


def test_empty_selections_and_unusable_times_are_refused(capsys, cube_file):
    for argv, needle in [
        (["rmsd_mc", "--sel", "fill=,"], "an empty value"),
        (["rmsd_mc", "--sel", "beta=5,,7.5"], "an empty value"),
        (["rmsd_mc", "--at", "t=nan"], "is not a number"),
        (["rmsd_mc", "--at", "t=1e400"], "float range"),
        (["rmsd_mc", "--sel", "beta=inf"], "beta = 'inf' is not a number"),
    ]:
        rc, out, err = run_cli(capsys, cube_file, *argv)
        assert rc == 2 and out == "" and needle in err and err.count("\n") == 1, (argv, err)
    rc, out, _ = run_cli(
        capsys, cube_file, "rmsd_mc", "--sel", "fill=13/50", "mixing=none", "beta=5", "sigma=0", "--at", "tn=1/2"
    )
    assert rc == 0 and len(out.splitlines()) == 2  # fractions are numbers too: fill 0.26 at 6 s
