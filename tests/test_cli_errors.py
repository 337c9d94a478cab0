"""Bad input to every command is one line naming the parameter or file, exit status 2, and nothing
written: a table of bad values for every option of every subcommand (generated from the parameter
declarations, plus the cross-field rules by hand), bad output paths and unreadable inputs."""

import os
import warnings

import numpy as np
import pytest
import xarray as xr

from rotdisp.cli import main
from rotdisp.dem.analysis import AnalysisParams
from rotdisp.dem.cli import RunOptions
from rotdisp.dem.params import DEMParams
from rotdisp.dem.simulate import simulate
from rotdisp.io import write_netcdf
from rotdisp.montecarlo.params import MonteCarloParams
from rotdisp.validation import specs

DEM_TINY = [
    "--radius",
    "0.03",
    "--length",
    "0.012",
    "--settle",
    "0.01",
    "--warmup",
    "0",
    "--duration",
    "0.04",
    "--dt-out",
    "0.01",
    "--no-progress",
    "--threads",
    "1",
]
ANALYSIS = ["--segment", "0.02", "--segments", "2", "--observation", "0.02"]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, one_thread_module):
    """A real tiny trajectory (316 spheres, 5 frames) and a small cube-like file, in a directory of their own."""
    d = tmp_path_factory.mktemp("inputs")
    p = DEMParams(radius=0.03, length=0.012, settle=0.01, warmup=0.0, duration=0.04, dt_out=0.01)
    simulate(p, d / "traj.nc", progress=False)
    t = np.arange(11) * 0.12
    cube = xr.Dataset(
        {"rmsd_mc": (("fill", "t"), np.ones((2, 11)), {"units": "m2"})},
        coords={"fill": [0.26, 0.5], "t": t, "tn": ("t", t / 12)},
    )
    write_netcdf(cube, d / "cube.nc")
    return d


def command(name, inputs, out):
    """A command line that works, writing ``out``."""
    return {
        "mc": ["mc", "--fill", "0.26", "--particles", "100", "--t-end", "1.2", "-o", out],
        "dem": ["dem", *DEM_TINY, "-o", out],
        "dem-analyse": ["dem-analyse", str(inputs / "traj.nc"), "-o", out, *ANALYSIS],
        "query": ["query", str(inputs / "cube.nc"), "rmsd_mc", "--sel", "fill=0.26"],
    }[name]


def call(argv, capsys):
    """(exit status, stderr) of ``rotdisp argv``; argparse's own errors end in SystemExit."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    captured = capsys.readouterr()
    return rc, captured.err, captured.out


def set_option(argv, flag, value):
    argv = list(argv)
    if flag in argv:
        argv[argv.index(flag) + 1] = value
    else:
        argv += [flag, value]
    return argv


def bad_values(spec):
    """Values each declaration refuses: not numbers, not finite, outside the float range, past each end."""
    if spec.kind is str:
        return ["other", "x" * 5000]
    values = ["abc", "nan", "inf", "1e400", "1/0", "1" * 300] + (["2.5", "1e30"] if spec.kind is int else [])
    step = 1 if spec.kind is int else None
    for end, is_open, sign in ((spec.lo, spec.lo_open, -1), (spec.hi, spec.hi_open, +1)):
        if end is None:
            continue
        if is_open:
            values.append(repr(end))
        else:
            values.append(str(end + sign * step) if step else repr(end + sign * max(abs(end), 1.0) * 1e-6))
    return values


GENERATED = [
    (cmd, name, v)
    for cmd, classes in [
        ("mc", [MonteCarloParams]),
        ("dem", [DEMParams, RunOptions]),
        ("dem-analyse", [AnalysisParams]),
    ]
    for cls in classes
    for name, (_, spec) in specs(cls).items()
    for v in bad_values(spec)
]


def assert_refused(rc, err, out_text, name, tmp_path, inputs):
    assert rc == 2, (name, err)
    assert name in err, (name, err)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert len(err) <= 300, err  # a short line, whatever was given (a 400-digit integer, 5000 characters)
    assert out_text == ""
    assert list(tmp_path.iterdir()) == [], list(tmp_path.iterdir())  # no output, no directory, no parts
    assert sorted(p.name for p in inputs.iterdir()) == ["cube.nc", "traj.nc"]


@pytest.mark.parametrize("cmd, name, value", GENERATED, ids=[f"{c}-{n}={v[:12]}" for c, n, v in GENERATED])
def test_every_option_refuses_bad_values(tmp_path, inputs, capsys, cmd, name, value):
    flag = "--" + name.replace("_", "-")
    argv = set_option(command(cmd, inputs, tmp_path / "out.nc"), flag, value)
    rc, err, out = call(argv, capsys)
    assert_refused(rc, err, out, flag if "argument" in err else name, tmp_path, inputs)


#: per command, (extra arguments as typed, the name the one-line error must contain); FIGS: a figures
#: directory under tmp_path, CUBE the small cube-like file (a NetCDF file without a landing table)
CROSS_FIELD_CASES = {
    "mc": [
        ("--beta 30 --gamma 28", "gamma"),
        ("--t-end 1.2 --dt-out 2", "dt_out"),
        ("--t-end 1e300 --dt-out 1e-10", "t_end / dt_out"),
        ("--t-end 1e12 --dt-out 1e7", "t_end * rps"),
        ("--fill", "--fill"),
        ("--bogus 1", "--bogus"),
        ("--mixing some", "--mixing"),
        ("--mixing partial", "mixing_p"),
        ("--mixing partial --mixing-p 1.5", "mixing_p"),
        ("--mixing-p 0.5", "mixing_p"),
        ("--mixing tabulated", "landing_table"),
        ("--mixing tabulated --landing-table CUBE", "landing_density"),
        ("--transit-t0 -2000000.0", "transit_t0"),
    ],
    "dem": [
        ("--dt 2e-5", "dt"),
        ("--length 0.013", "length"),
        ("--length 0.006", "length"),
        ("--skin 0.004", "skin"),
        ("--warmup 0.015", "warmup"),
        ("--dt-out 0.0100005", "dt_out"),
        ("--radius 0.01", "radius"),
        ("--radius 1e300", "radius"),
        ("--d 1e-300 --n-particles 10", "d"),
        ("--duration 1e300", "duration"),
        ("--fill 0.9", "fill"),
        ("--n-rougheners 1", "n_rougheners"),
        ("--n-particles 100000", "n_particles"),
        ("--threads 100000", "threads"),
        # finite inputs whose derived quantities (rotdisp.dem.params.derived_quantities) overflow
        ("--k-t 1e300", "k_t = 1e+300 gives k_t_pair = inf"),  # was a segmentation fault
        ("--k-t 1e-300", "k_t_pair = 0"),
        ("--mu 1e300", "mu = 1e+300"),
        ("--g 1e300", "g = 1e+300"),
        ("--rps 1e200", "rps = 1e+200"),
        ("--resume", "checkpoint"),
        ("--resume --overwrite", "--overwrite"),
    ],
    "dem-analyse": [
        ("--segments 50", "segments"),
        ("--segment 0.015", "segment"),
        ("--observation 1", "observation"),
        ("--window-step 0.015", "window_step"),
        ("--bin 0.07", "bin"),
        ("--surface-bin 0.04", "surface_bin"),
        ("--snapshot-frame 5 --figures FIGS", "snapshot_frame"),
        ("--snapshot-frame 5", "snapshot_frame"),  # checked without --figures too
        ("--snapshot-frame x", "--snapshot-frame"),
    ],
    "query": [
        ("--sel fill=,", "--sel"),
        ("--sel fill=0.26,,0.5", "--sel"),
        ("--sel fill=0.3", "fill"),
        ("--sel fill=nan", "fill"),
        ("--at t=nan", "--at"),
        ("--at tn=1e400", "--at"),
        ("--at t=99", "--at"),
        ("--sel fill=" + "1" * 5000, "fill"),
    ],
}
CROSS_FIELD = [(cmd, extra.split(), name) for cmd, cases in CROSS_FIELD_CASES.items() for extra, name in cases]


@pytest.mark.parametrize("cmd, extra, name", CROSS_FIELD, ids=[f"{c}-{' '.join(e)[:40]}" for c, e, _ in CROSS_FIELD])
def test_cross_field_rules_and_selections_are_refused(tmp_path, inputs, capsys, cmd, extra, name):
    argv = command(cmd, inputs, tmp_path / "out.nc")
    for flag, value in zip(extra[::2], extra[1::2]):
        value = {"FIGS": str(tmp_path / "figs"), "CUBE": str(inputs / "cube.nc")}.get(value, value)
        argv = set_option(argv, flag, value)
    if len(extra) % 2:
        argv = [a for a in argv if a != extra[-1]] + [extra[-1]]
        if extra[-1] == "--fill":
            argv.remove("0.26")
    rc, err, out = call(argv, capsys)
    assert_refused(rc, err, out, name, tmp_path, inputs)


def test_the_base_commands_work(tmp_path, inputs, capsys):
    """The table's command lines are valid: each refusal above is due to its bad value."""
    for cmd in ("mc", "dem-analyse", "query"):
        rc, err, _out = call(command(cmd, inputs, tmp_path / f"{cmd}.nc"), capsys)
        assert rc == 0, (cmd, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dem-analyse.nc", "mc.nc"]


def _unwritable():
    if os.geteuid() != 0:
        return "/"
    return "/sys"  # root ignores permission bits; sysfs takes no new files


@pytest.mark.parametrize(
    "cmd, case",
    [
        (c, k)
        for c in ("mc", "dem", "dem-analyse")
        for k in ("directory", "empty", "no-parent", "parent-is-file", "unwritable")
    ]
    + [("dem-analyse", "input")],
)
def test_bad_output_paths_are_refused_before_any_work(tmp_path, inputs, capsys, cmd, case):
    traj = str(inputs / "traj.nc")
    out = {
        "directory": str(tmp_path),
        "empty": "",
        "no-parent": str(tmp_path / "nodir" / "x.nc"),
        "parent-is-file": traj + "/x.nc",
        "unwritable": os.path.join(_unwritable(), "rotdisp-x.nc"),
        "input": traj,
    }[case]
    rc, err, text = call(command(cmd, inputs, out), capsys)
    assert_refused(rc, err, text, "output", tmp_path, inputs)


@pytest.mark.parametrize("cmd", ["mc", "dem", "dem-analyse"])
def test_a_read_only_output_is_not_replaced(tmp_path, inputs, capsys, cmd):
    """A file without write bits was protected by its owner: refused by name before any work, byte for byte
    kept (the atomic writer's rename would replace it, and root's access() ignores the bits)."""
    out = tmp_path / "out.nc"
    out.write_bytes(b"protected")
    out.chmod(0o444)
    rc, err, _ = call(command(cmd, inputs, out), capsys)
    assert rc == 2 and err.count("\n") == 1 and f"output = '{out}' is read-only (mode 0444)" in err, err
    assert out.read_bytes() == b"protected" and sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]


def test_a_second_sel_adds_to_the_first_and_a_dimension_named_twice_is_refused(inputs, capsys):
    """``--sel`` repeated: argparse's last-one-wins dropped the first selection without a word."""
    cube = str(inputs / "cube.nc")
    rc, err, _ = call(["query", cube, "rmsd_mc", "--sel", "fill=0.26", "--sel", "fill=0.5"], capsys)
    assert rc == 2 and err == "rotdisp query: error: --sel names 'fill' twice\n", err
    rc, err, out = call(["query", cube, "rmsd_mc", "--sel", "fill=0.5", "--sel", "t=0.12", "--csv"], capsys)
    assert rc == 0 and out.splitlines()[1:] == ["0.5,0.12,0.01,1.0"], out


@pytest.mark.parametrize("case", ["file", "no-parent", "output-as-figure", "input-as-figure"])
def test_bad_figure_directories_are_refused_before_any_work(tmp_path, inputs, capsys, case):
    out = tmp_path / "analysis.nc"
    figs = {
        "file": inputs / "traj.nc",
        "no-parent": tmp_path / "a" / "b",
        "output-as-figure": tmp_path,
        "input-as-figure": inputs,
    }[case]
    if case == "output-as-figure":
        out = tmp_path / "rmsd.png"
    if case == "input-as-figure":
        (inputs / "snapshot.png").symlink_to(inputs / "traj.nc")
    try:
        argv = [
            "dem-analyse",
            str(inputs / ("snapshot.png" if case == "input-as-figure" else "traj.nc")),
            "-o",
            str(out),
            *ANALYSIS,
            "--figures",
            str(figs),
        ]
        rc, err, _text = call(argv, capsys)
        assert rc == 2 and ("figures" in err or "output" in err) and err.count("\n") == 1, err
        assert list(tmp_path.iterdir()) == []
    finally:
        (inputs / "snapshot.png").unlink(missing_ok=True)


@pytest.mark.parametrize("cmd", ["dem-analyse", "query"])
@pytest.mark.parametrize("case", ["missing", "empty", "truncated", "random", "directory", "wrong-kind"])
def test_unreadable_inputs_are_one_line_errors(tmp_path, inputs, capsys, cmd, case):
    bad = tmp_path / "in" / "bad.nc"
    bad.parent.mkdir()
    data = (inputs / "traj.nc").read_bytes()
    if case == "empty":
        bad.write_bytes(b"")
    elif case == "truncated":
        bad.write_bytes(data[: len(data) // 3])
    elif case == "random":
        bad.write_bytes(np.random.default_rng(3).bytes(5000))
    elif case == "directory":
        bad.mkdir()
    elif case == "wrong-kind":  # readable NetCDF, but not what the command reads
        bad.write_bytes((inputs / "cube.nc").read_bytes() if cmd == "dem-analyse" else data)
    name = "trajectory" if cmd == "dem-analyse" else "cube" if case != "wrong-kind" else "rmsd_mc"
    argv = command(cmd, inputs, tmp_path / "out.nc")
    argv[1] = str(bad)
    rc, err, text = call(argv, capsys)
    assert rc == 2 and name in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert text == "" and sorted(p.name for p in tmp_path.iterdir()) == ["in"]


def _edit_trajectory(ds, case):
    """``ds`` (the real tiny trajectory, loaded) damaged as ``case`` says."""
    if case in ("nan-z", "inf-x", "nan-y-last-frame"):
        name, value, frame = {
            "nan-z": ("z", np.nan, 2),
            "inf-x": ("x", np.inf, 0),
            "nan-y-last-frame": ("y", np.nan, -1),
        }[case]
        a = ds[name].values.copy()
        a[frame, 7] = value
        ds[name] = (ds[name].dims, a, ds[name].attrs)
    elif case in ("nan-diameter", "negative-diameter"):
        a = ds["diameter"].values.copy()
        a[3] = np.nan if case == "nan-diameter" else -1e-3
        ds["diameter"] = (("particle",), a, ds["diameter"].attrs)
    elif case == "zero-particles":
        ds = ds.isel(particle=slice(0, 0))
        for v in ds.variables.values():
            v.encoding = {}  # the original chunk sizes do not fit an empty dimension
    elif case == "transposed":
        ds["x"] = ds["x"].transpose("particle", "time")
    elif case == "diameter-per-frame":
        ds["diameter"] = ds["x"]
    elif case == "z-in-mm":  # a foreign file: the same layout in other units
        ds["z"] = ds["z"] * 1e3
        ds["z"].attrs["units"] = "mm"
    return ds


#: damaged trajectory -> the variable the error names
BAD_DATA = {
    "nan-z": "'z'",
    "inf-x": "'x'",
    "nan-y-last-frame": "'y'",
    "nan-diameter": "'diameter'",
    "negative-diameter": "'diameter'",
    "zero-particles": "0 particles",
    "transposed": "'x'",
    "diameter-per-frame": "'diameter'",
    "z-in-mm": "'z' has units 'mm'",
}


@pytest.mark.parametrize("case", sorted(BAD_DATA))
def test_a_trajectory_with_bad_data_is_refused_naming_the_file_and_variable(tmp_path, inputs, capsys, case):
    """NaN or inf in a position, a bad diameter, no particles, a wrong shape: one line naming the file and
    the variable, exit 2, no numpy warning, nothing written (also no figures: the snapshot's frame, the
    last, is checked though the analysis does not read its x and y)."""
    bad = tmp_path / "in" / "bad.nc"
    bad.parent.mkdir()
    with xr.open_dataset(inputs / "traj.nc") as ds:
        write_netcdf(_edit_trajectory(ds.load(), case), bad)
    argv = command("dem-analyse", inputs, tmp_path / "out.nc") + ["--figures", str(tmp_path / "figs")]
    argv[1] = str(bad)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy RuntimeWarning would fail the test
        rc, err, text = call(argv, capsys)
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err and "Warning" not in err, err
    assert BAD_DATA[case] in err and "bad.nc" in err, err
    assert text == "" and sorted(p.name for p in tmp_path.iterdir()) == ["in"]


def _failing_to_netcdf(monkeypatch, error):
    """Dataset.to_netcdf writes some bytes of its temporary file, then fails as a full disk makes it fail."""

    def to_netcdf(self, path=None, *args, **kwargs):
        with open(path, "wb") as fh:
            fh.write(b"\x89HDF\r\n" + b"\0" * 100)
        raise error

    monkeypatch.setattr(xr.Dataset, "to_netcdf", to_netcdf)


@pytest.mark.parametrize("cmd", ["dem-analyse", "mc"])
@pytest.mark.parametrize(
    "error", [OSError(28, "No space left on device"), RuntimeError("NetCDF: HDF error")], ids=["ENOSPC", "HDF-error"]
)
def test_a_full_disk_keeps_the_old_output_and_is_one_line_naming_the_file(
    tmp_path, inputs, capsys, monkeypatch, cmd, error
):
    """What netCDF raises when the disk is full while it replaces an old output: one line naming the file and
    the cause, exit 1 (a failure during the work, rotdisp --help), the old file byte for byte, no temporary."""
    out = tmp_path / "out.nc"
    out.write_bytes(b"the old output")
    _failing_to_netcdf(monkeypatch, error)
    rc, err, _ = call(command(cmd, inputs, out), capsys)
    assert rc == 1 and err.count("\n") == 1 and "Traceback" not in err, err
    assert f"could not write '{out}'" in err and str(error) in err and "its previous version is kept" in err
    assert out.read_bytes() == b"the old output" and sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]


def test_a_run_that_needs_more_memory_than_the_process_may_use_is_refused_before_any_work(
    tmp_path, inputs, capsys, monkeypatch
):
    import rotdisp.io

    monkeypatch.setattr(rotdisp.io, "memory_limit", lambda: (100 * 2**20, "ulimit -v"))
    rc, err, out = call(command("dem", inputs, tmp_path / "out.nc"), capsys)
    assert_refused(rc, err, out, "n_particles = 316", tmp_path, inputs)
    # 500 MB base + 316 x (4096 + 12 x 5 buffered frames: the whole record, shorter than one checkpoint
    # interval) bytes + 0.1 MB of insertion lattice = 0.467 GiB
    assert "needs about 0.467 GiB of memory" in err
    assert "more than the 0.0977 GiB this process may use (ulimit -v)" in err


def test_the_frames_kept_between_checkpoints_are_named_when_they_are_what_does_not_fit(monkeypatch):
    """A checkpoint interval longer than the record buffers the record (not more): 1e300 s is harmless; a long
    record with a long interval is what needs the memory, and the message says so (it blamed n_particles)."""
    import rotdisp.io
    from rotdisp.dem.params import run_memory_bytes
    from rotdisp.dem.simulate import check_memory

    tiny = DEMParams(radius=0.03, length=0.012, settle=0.01, warmup=0.0, duration=0.04, dt_out=0.01)
    assert run_memory_bytes(tiny, 1e300) == run_memory_bytes(tiny, 0.04) > run_memory_bytes(tiny, 0.02)
    monkeypatch.setattr(rotdisp.io, "memory_limit", lambda: (600 * 2**20, "ulimit -v"))
    check_memory(tiny, 1e300)
    long = DEMParams(radius=0.03, length=0.012, settle=0.01, warmup=0.0, duration=1000.0, dt_out=0.001)
    with pytest.raises(ValueError, match=r"^checkpoint_interval = 1000 s \(the frames kept between checkpoints\)"):
        check_memory(long, 1000.0)  # 316 x 12 x 1e6 frames = 3.8 GB
    with pytest.raises(ValueError, match=r"^n_particles = 316 .*: lower n_particles, fill or the drum's size$"):
        monkeypatch.setattr(rotdisp.io, "memory_limit", lambda: (100 * 2**20, "ulimit -v"))
        check_memory(tiny, 10.0)


def test_running_out_of_memory_during_a_run_is_one_line_with_advice_that_works(tmp_path, inputs, capsys, monkeypatch):
    from rotdisp.dem import simulate as sim

    def no_memory(*args, **kwargs):
        raise MemoryError("Unable to allocate 7.45 TiB for an array with shape (1000000000000,) and data type float64")

    monkeypatch.setattr(sim, "advance", no_memory)
    rc, err, _ = call(command("dem", inputs, tmp_path / "out.nc"), capsys)
    assert rc == 1 and err.count("\n") == 2 and "Traceback" not in err, err  # 'starting afresh', then the error
    assert "out of memory (Unable to allocate 7.45 TiB" in err and "this process may use at most" in err
    assert "--resume" not in err and "run the same command again" in err  # nothing to resume from yet


JOB = """
import sys
from rotdisp.cli import run_job
from rotdisp.io import WriteFailed

def work():
    print("working", file=sys.stderr)
    if sys.argv[2] == "full":
        raise WriteFailed("could not write 'results/rmsd.nc' (No space left on device): its previous version is kept")
    if sys.argv[2] == "bad":
        raise ValueError("cube = 'p.nc' cannot be read as NetCDF")

run_job(sys.argv[1], "cube", work)
"""


@pytest.mark.parametrize(
    "log, case, status, seen",
    [
        ("/dev/full", "full", 1, "working\ncube: error: could not write 'results/rmsd.nc'"),
        ("/dev/full", "bad", 2, "working\ncube: error: cube = 'p.nc' cannot be read"),
        ("job.log", "full", 1, ""),
        ("job.log", "ok", 0, ""),
    ],
)
def test_a_workflow_job_fails_in_one_line_that_a_full_disk_does_not_swallow(tmp_path, log, case, status, seen):
    """A job script's body (rotdisp.cli.run_job): the commands' one-line errors and exit status; its messages go
    to the job's log, and where the disk refuses them (/dev/full: ENOSPC on every write) to the job's own stderr,
    which Snakemake shows: the line that says the disk is full is never lost with the log."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", JOB, log, case], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == status and out.stdout == "" and "Traceback" not in out.stderr, out.stderr
    assert out.stderr.startswith(seen) and out.stderr.count("\n") == (seen.count("\n") + 1 if seen else 0)
    if log == "job.log":
        text = (tmp_path / log).read_text()
        assert text.startswith("working\n") and ("could not write" in text) == (case == "full")


@pytest.mark.parametrize("log", ["/dev/full", "cmd.log"])
def test_the_log_option_takes_output_and_messages_and_a_full_disk_does_not_swallow_the_error(tmp_path, log):
    """``rotdisp --log FILE`` (the DEM rules' logs): the report and the messages into FILE; where the disk
    refuses them (/dev/full), the one-line error on stderr all the same, with the command's exit status."""
    import subprocess
    import sys

    argv = [sys.executable, "-m", "rotdisp", "--log", log, "mc", "--fill", "0.7", "-o", "x.nc"]
    out = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True)
    line = "rotdisp mc: error: fill = 0.7 is out of range"
    assert out.returncode == 2 and out.stdout == "", out.stderr
    seen = out.stderr if log == "/dev/full" else (tmp_path / log).read_text()
    assert seen.startswith(line) and seen.count("\n") == 1, seen
    assert (out.stderr == "") == (log == "cmd.log") and not (tmp_path / "x.nc").exists()
