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


# ---------------------------------------------------------------- the one atomic writer
def test_every_writer_syncs_then_renames_and_returns_the_path(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from rotdisp import io

    synced = []
    monkeypatch.setattr(io, "_sync", lambda fd: synced.append(os.readlink(f"/proc/self/fd/{fd}")))
    fig = Figure()
    fig.add_subplot().plot([0, 1])
    assert io.save_figure(fig, tmp_path / "f.png", dpi=20) == tmp_path / "f.png"
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert io.save_npz(tmp_path / "a.npz", v=np.arange(3)) == tmp_path / "a.npz"
    assert np.load(tmp_path / "a.npz")["v"].tolist() == [0, 1, 2]
    # the temporary file is synced before the rename (it is gone now), then the directory after it
    assert [os.path.basename(s)[:7] for s in synced] == [".f.png.", tmp_path.name[:7], ".a.npz.", tmp_path.name[:7]]
    assert synced[1] == synced[3] == str(tmp_path) and synced[0].endswith(".tmp")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz", "f.png"]


def test_temporary_files_match_only_our_own_names_for_that_path(tmp_path):
    from rotdisp.io import remove_temporary_files, temporary_files, temporary_name

    ours = [tmp_path / ".x.nc.abcd1234.tmp", tmp_path / ".x.nc.k_9zq0ab.tmp", temporary_name(tmp_path / "x.nc")]
    others = [
        ".x.nc.ABCD1234.tmp",
        ".x.nc.abc.tmp",
        ".x.nc.ckpt.npz.abcd1234.tmp",
        "x.nc.abcd1234.tmp",
        ".y.nc.abcd1234.tmp",
        ".x.nc.abcd1234.tmp.png",
        "x.nc",
    ]
    for p in ours + [tmp_path / o for o in others]:
        p.write_bytes(b"")
    (tmp_path / ".x.nc.dddd1234.tmp").mkdir()  # not a file: left alone
    assert temporary_files(tmp_path / "x.nc") == sorted(ours)
    assert remove_temporary_files(tmp_path / "x.nc") == sorted(ours)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(others + [".x.nc.dddd1234.tmp"])
    assert temporary_files(tmp_path / "missing" / "x.nc") == []


def test_a_write_killed_before_its_rename_keeps_the_old_file_and_leaves_a_temporary_we_clean(tmp_path):
    """SIGKILL inside write_netcdf, after the new content is complete and before the rename."""
    import subprocess
    import sys

    out = tmp_path / "x.nc"
    write_netcdf(xr.Dataset({"a": ("t", [1.0])}), out)
    script = (
        "import os, signal, sys, xarray as xr; from rotdisp import io\n"
        "io._sync = lambda fd: os.kill(os.getpid(), signal.SIGKILL)\n"
        "io.write_netcdf(xr.Dataset({'a': ('t', [2.0, 3.0])}), sys.argv[1])\n"
    )
    proc = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True)
    assert proc.returncode == -9
    from rotdisp.io import remove_temporary_files, temporary_files

    with xr.open_dataset(out) as ds:
        assert ds.a.values.tolist() == [1.0]  # the old file, whole
    assert len(temporary_files(out)) == 1
    write_netcdf(xr.Dataset({"a": ("t", [4.0])}), out)  # the next write of that path removes it
    assert sorted(tmp_path.iterdir()) == [out] and remove_temporary_files(out) == []


# ---------------------------------------------------------------- paths checked before work
def _unwritable_dir(tmp_path):
    if os.geteuid() != 0:
        d = tmp_path / "ro"
        d.mkdir(mode=0o500)
        return d
    if os.path.isdir("/sys") and _cannot_create("/sys"):
        return "/sys"  # root ignores modes; /sys takes no new files even for root
    pytest.skip("no unwritable directory as root")


def _cannot_create(d):
    try:
        os.close(os.open(os.path.join(d, ".probe-rotdisp"), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except OSError:
        return True
    os.unlink(os.path.join(d, ".probe-rotdisp"))
    return False


@pytest.mark.parametrize(
    "case, words",
    [
        ("empty", "an empty path is no file name"),
        ("dir", "is a directory"),
        ("no-parent", "does not exist"),
        ("parent-is-file", "is not a directory"),
        ("unwritable", "cannot create files in directory"),
        ("same-as-input", "is also an input"),
        ("input-via-symlink", "is also an input"),
        ("input-relative", "is also an input"),
        ("fifo", "is not a regular file"),
    ],
)
def test_check_output_refuses_and_leaves_nothing(tmp_path, monkeypatch, case, words):
    from rotdisp.io import check_output

    monkeypatch.chdir(tmp_path)
    (tmp_path / "in.nc").write_bytes(b"x")
    os.symlink(tmp_path / "in.nc", tmp_path / "link.nc")
    os.mkfifo(tmp_path / "fifo")
    path, inputs = {
        "empty": ("", ()),
        "dir": (str(tmp_path), ()),
        "no-parent": ("nodir/x.nc", ()),
        "parent-is-file": ("in.nc/x.nc", ()),
        "unwritable": (os.path.join(str(_unwritable_dir(tmp_path)), "x.nc"), ()),
        "same-as-input": ("in.nc", ["in.nc"]),
        "input-via-symlink": ("in.nc", ["link.nc"]),
        "input-relative": (str(tmp_path / "in.nc"), ["./in.nc"]),
        "fifo": ("fifo", ()),
    }[case]
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(ValueError) as err:
        check_output(path, "output", inputs)
    assert str(err.value).startswith(f"output = {path!r}") and words in str(err.value)
    assert sorted(os.listdir(tmp_path)) == before
    assert check_output(tmp_path / "new.nc") == tmp_path / "new.nc" and sorted(os.listdir(tmp_path)) == before


def test_inputs_that_are_not_readable_netcdf_are_one_line_errors(tmp_path):
    from rotdisp.io import open_netcdf

    good = tmp_path / "good.nc"
    write_netcdf(xr.Dataset({"a": ("t", np.arange(1000.0))}), good)
    data = good.read_bytes()
    (tmp_path / "empty.nc").write_bytes(b"")
    (tmp_path / "trunc.nc").write_bytes(data[: len(data) // 2])
    (tmp_path / "random.nc").write_bytes(np.random.default_rng(1).bytes(4000))
    (tmp_path / "text.nc").write_text("not a NetCDF file\n")
    for name, words in [
        ("missing.nc", "is not an existing file"),
        ("empty.nc", "is empty"),
        ("trunc.nc", "is not a readable NetCDF file"),
        ("random.nc", "is not a readable NetCDF file"),
        ("text.nc", "is not a readable NetCDF file"),
        ("", "an empty path"),
        (".", "is a directory"),
    ]:
        path = str(tmp_path / name) if name not in ("", ".") else name
        with pytest.raises(ValueError) as err:
            open_netcdf(path, "cube")
        assert str(err.value).startswith(f"cube = {path!r}") and words in str(err.value), str(err.value)
        assert "\n" not in str(err.value)
    with open_netcdf(good, "cube") as ds:
        assert ds.a.size == 1000


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), RuntimeError("NetCDF: HDF error")])
def test_a_write_failing_like_a_full_disk_is_one_line_naming_the_file_and_keeps_the_old_one(tmp_path, error):
    from rotdisp.io import WriteFailed, atomic_write

    out = tmp_path / "x.nc"
    out.write_bytes(b"old")

    def write(tmp):
        tmp.write_bytes(b"half")
        raise error

    with pytest.raises(WriteFailed) as info:
        atomic_write(out, write)
    message = str(info.value)
    assert "\n" not in message and f"could not write '{out}'" in message and str(error) in message
    assert "bytes free on its file system" in message and "its previous version is kept" in message
    assert isinstance(info.value.__cause__, type(error))
    assert list(tmp_path.iterdir()) == [out] and out.read_bytes() == b"old"
    with pytest.raises(WriteFailed, match="nothing was written"):
        atomic_write(tmp_path / "new.nc", write)


# ---------------------------------------------------------------- room for copies, a job's log
def _free_space(monkeypatch, free):
    """os.statvfs as rotdisp.io reads it, with ``free`` bytes available to the user (f_bavail x f_frsize)."""
    from rotdisp import io

    real = os.statvfs

    def statvfs(path):
        st = real(path)
        return os.statvfs_result((st.f_bsize, 1, st.f_blocks, free, free, *tuple(st)[5:]))

    monkeypatch.setattr(io.os, "statvfs", statvfs)


def test_copies_take_whole_blocks_and_a_block_each_for_their_entry(tmp_path):
    from rotdisp.io import copies_bytes

    (tmp_path / "a").write_bytes(b"x")  # 1 byte: one block of data, one for the entry
    (tmp_path / "b").write_bytes(b"y" * 4097)  # two blocks of data
    assert copies_bytes([tmp_path / "a", tmp_path / "b", tmp_path / "missing"]) == 2 * 4096 + 3 * 4096
    assert copies_bytes([tmp_path / "missing"]) == 0


def test_no_room_for_copies_is_one_line_naming_the_files_and_both_numbers(tmp_path, monkeypatch):
    """What the workflow checks before Snakemake backs up update() outputs: the backup directory need not
    exist yet (its nearest existing parent's file system counts); the files are left as they were."""
    from rotdisp.io import WriteFailed, check_room_for_copies, copies_bytes

    files = [tmp_path / f"p{i}.nc" for i in range(3)]
    for f in files:
        f.write_bytes(b"old" * 1000)
    need = copies_bytes(files)
    backups = tmp_path / ".snakemake" / "backups"
    _free_space(monkeypatch, need - 1)
    with pytest.raises(WriteFailed) as info:
        check_room_for_copies(files, backups, "back up the outputs of job x")
    message = str(info.value)
    assert "\n" not in message and message.startswith("no room to back up the outputs of job x")
    assert f"'{files[0]}' and 2 more take {need} bytes in '{backups}'" in message
    assert f"has {need - 1} bytes free" in message and "the old files are kept" in message
    assert [f.read_bytes() for f in files] == [b"old" * 1000] * 3 and not backups.parent.exists()
    _free_space(monkeypatch, need)
    assert check_room_for_copies(files, backups, "x") == need
    assert check_room_for_copies([tmp_path / "none.nc"], backups, "x") == 0  # nothing to copy: no check


def test_a_job_log_on_a_full_disk_sends_the_lines_to_the_fallback(tmp_path):
    """/dev/full refuses every write with ENOSPC, as a full disk does; a log that takes the lines keeps them."""
    import io as stdio

    from rotdisp.io import JobLog

    seen = stdio.StringIO()
    log = JobLog("/dev/full", fallback=seen)
    print("cube: error: could not write 'results/rmsd.nc' (...)", file=log)
    assert seen.getvalue() == "cube: error: could not write 'results/rmsd.nc' (...)\n"
    log.close()
    seen = stdio.StringIO()
    with JobLog(tmp_path / "job.log", fallback=seen) as log:
        log.write("one line\n")
    assert (tmp_path / "job.log").read_text() == "one line\n" and seen.getvalue() == ""
    assert stat.S_IMODE(os.stat(tmp_path / "job.log").st_mode) == 0o666 & ~_umask()
    with JobLog(tmp_path / "no" / "dir.log", fallback=seen) as log:  # the log cannot be created at all
        log.write("still seen\n")
    assert seen.getvalue() == "still seen\n"
