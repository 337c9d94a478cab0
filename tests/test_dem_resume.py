"""Nothing lost, nothing half-done: a tiny DEM run killed, stopped by --max-wall, refused, damaged and
resumed, always ending in the same bytes as an uninterrupted run, or in a one-line error that leaves
every file as it was.

The drum: 316 spheres (R = 3 cm, L = 12 mm), 8000 steps (0.02 s settling, 0.02 s warm-up, 0.04 s
recorded, 5 frames); a checkpoint every 1000 steps. The reference file is written by one uninterrupted
call, and a resumed run must give the same file byte for byte (NetCDF4 files carry no time stamps).
"""

import shutil
import subprocess
import sys

import numpy as np
import pytest

from rotdisp.cli import main
from rotdisp.dem import simulate as sim
from rotdisp.dem.params import DEMParams
from rotdisp.dem.simulate import RunControl, Stopped, simulate

P = DEMParams(radius=0.03, length=0.012, settle=0.02, warmup=0.02, duration=0.04, dt_out=0.01, seed=3)
CI = 0.01  #: checkpoint interval [s]: 1000 steps
ARGS = [
    "dem",
    "--radius",
    "0.03",
    "--length",
    "0.012",
    "--settle",
    "0.02",
    "--warmup",
    "0.02",
    "--duration",
    "0.04",
    "--dt-out",
    "0.01",
    "--seed",
    "3",
    "--checkpoint-interval",
    str(CI),
    "--no-progress",
    "--threads",
    "1",
]
TOTAL_STEPS = 8000


@pytest.fixture(scope="module", autouse=True)
def _serial(one_thread_module):
    """Every test and module fixture here on one thread (conftest.one_thread_module)."""


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    path = tmp_path_factory.mktemp("ref") / "ref.nc"
    assert simulate(P, path, progress=False, checkpoint_interval=CI) == path
    return path.read_bytes()


@pytest.fixture(scope="module")
def unfinished(tmp_path_factory):
    """A run stopped (as if killed) at step 5500: its checkpoint (step 5000, frames 0-1) and parts."""
    d = tmp_path_factory.mktemp("unfinished")
    assert simulate(P, d / "out.nc", progress=False, checkpoint_interval=CI, stop_after=5500) is None
    return d


def test_run_control_is_the_record_of_the_run_keywords(tmp_path, reference):
    """simulate's run keywords build one RunControl (the record the CLI hands over); keywords beside a
    record replace its fields: killed and resumed that way, the run ends in the reference bytes."""
    control = RunControl(checkpoint_interval=CI, progress=False)
    assert RunControl.of(None, {"checkpoint_interval": CI, "progress": False}) == control
    assert RunControl.of(control, {"resume": True}) == RunControl(resume=True, checkpoint_interval=CI, progress=False)
    assert RunControl.of(None, {}, backend="cpu", resume=True).resume
    out = tmp_path / "out.nc"
    assert simulate(P, out, control=control, stop_after=5500) is None
    assert simulate(P, out, control=control, resume=True) == out
    assert out.read_bytes() == reference


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"checkpoint_interval": 0.0}, r"^checkpoint_interval = 0.0 s is outside the allowed range \(0, inf\) s"),
        ({"max_wall": -1.0}, r"^max_wall = -1.0 s is outside the allowed range \(0, inf\) s"),
        ({"resume": True, "overwrite": True}, r"^resume, auto_resume and overwrite exclude one another"),
        ({"backend": "tpu"}, r"^backend = 'tpu' is not one of cpu, cuda"),
    ],
)
def test_run_control_refuses_bad_fields_when_made(fields, message):
    with pytest.raises(ValueError, match=message):
        RunControl(**fields)
    with pytest.raises(ValueError, match=message):
        RunControl.of(RunControl(), fields)


def copy_unfinished(unfinished, tmp_path):
    for q in unfinished.iterdir():
        (shutil.copytree if q.is_dir() else shutil.copy)(q, tmp_path / q.name)
    return tmp_path / "out.nc"


def snapshot(d):
    """Every file under d with its bytes (to show that a refused command changed nothing)."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def run_cli(capsys, out, *extra):
    rc = main([*ARGS, "-o", str(out), *extra])
    return rc, capsys.readouterr().err


def test_killed_at_random_points_and_resumed_gives_the_same_bytes(tmp_path, reference):
    """Stops after a random number of steps (fixed-seed generator), as a kill would: nothing is written
    at the stop, each call goes on from the last regular checkpoint."""
    rng = np.random.default_rng(20240607)
    out = tmp_path / "out.nc"
    stops = []
    for _ in range(20):
        k = int(rng.integers(1000, 2600))
        result = simulate(P, out, auto_resume=True, progress=False, checkpoint_interval=CI, stop_after=k)
        if result is not None:
            break
        stops.append(k)
    assert result == out and len(stops) >= 3, stops
    assert out.read_bytes() == reference
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]  # checkpoint and parts removed


KILLER = """
import os, signal, sys
from rotdisp import io
n, calls, real = int(sys.argv[1]), [0], io._sync
def sync(fd):  # the n-th fsync of this process is its last moment
    calls[0] += 1
    if calls[0] == n:
        os.kill(os.getpid(), signal.SIGKILL)
    real(fd)
io._sync = sync
from rotdisp.cli import Parser  # only `rotdisp dem` (the other commands' imports cost seconds)
from rotdisp.dem import cli
parser = Parser(prog="rotdisp")
cli.add_parser(parser.add_subparsers(dest="command"))
args = parser.parse_args(sys.argv[2:])
sys.exit(args.func(args))
"""


def test_sigkill_inside_checkpoint_and_part_writes_then_resume_gives_the_same_bytes(tmp_path, reference, capsys):
    """Real kills (SIGKILL) of `rotdisp dem --auto-resume` inside a write: at an fsync chosen by a
    fixed-seed generator, either before a rename (a whole temporary file stays behind) or after it.
    The next run cleans the temporaries and goes on; the end is the reference, byte for byte."""
    rng = np.random.default_rng(7)
    out = tmp_path / "out.nc"
    left_behind = 0
    for n in (int(rng.integers(3, 8)), int(rng.integers(2, 10))):  # 3 and 9 with this seed
        proc = subprocess.run(
            [sys.executable, "-c", KILLER, str(n), *ARGS, "-o", str(out), "--auto-resume"],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == -9, (n, proc.stderr)
        left_behind += len(list(tmp_path.glob(".out.nc.ckpt.npz.*.tmp")) + list(tmp_path.glob("out.nc.parts/.*.tmp")))
        assert not out.exists()
    assert left_behind >= 1  # at least one kill hit a write before its rename
    rc, err = run_cli(capsys, out, "--auto-resume")
    assert rc == 0, err
    assert out.read_bytes() == reference
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]  # temporaries gone too


def test_max_wall_stops_at_checkpoints_and_auto_resume_continues_to_the_same_bytes(tmp_path, reference, capsys):
    """A limit below any block's time: every call does one block (progress is always made), writes a
    checkpoint there (off the regular grid: --checkpoint-interval 1 s is longer than the run), exits 75.
    Blocks end every BLOCK_STEPS = 2000 steps and at the frames (steps 4000, 5000, ..., 8000)."""
    out = tmp_path / "out.nc"
    codes, steps = [], []
    for _ in range(15):
        rc, err = run_cli(capsys, out, "--auto-resume", "--max-wall", "1e-9", "--checkpoint-interval", "1")
        codes.append(rc)
        if rc != 75:
            break
        # one line for the stop, and before it one saying how the call started: afresh, then continuing
        assert "checkpointed at simulated time t = " in err and "--resume" in err
        assert err.count("\n") == 2 and ("continuing from checkpoint" in err) == bool(steps) != ("afresh" in err)
        steps.append(int(err.split("(step ")[1].split()[0]))
        assert not out.exists() and (tmp_path / "out.nc.ckpt.npz").is_file()
    assert codes[-1] == 0 and len(codes) >= 4, codes
    assert steps == [2000, 4000, 5000, 6000, 7000]  # settling, warm-up, and three stops while recording
    assert out.read_bytes() == reference


def test_max_wall_stops_before_the_limit(tmp_path, reference, monkeypatch):
    """With a clock on which every step takes 1 ms (8 s for the run), a 3.5 s limit stops the run at a
    checkpoint before 3.5 s have passed, not after; the continued run is the reference."""
    now = [0.0]
    real_advance = sim.advance

    def timed_advance(state, drum, n):
        now[0] += 1e-3 * n
        real_advance(state, drum, n)

    monkeypatch.setattr(sim, "advance", timed_advance)
    out = tmp_path / "out.nc"
    result = simulate(P, out, progress=False, checkpoint_interval=CI, max_wall=3.5, clock=lambda: now[0])
    assert isinstance(result, Stopped) and result.wall <= 3.5 and 2500 <= result.step <= 3500, result
    assert result.total_steps == TOTAL_STEPS and result.time == pytest.approx((result.step - 2000) * 1e-5)
    assert simulate(P, out, auto_resume=True, progress=False, checkpoint_interval=CI) == out
    assert out.read_bytes() == reference


def test_a_rerun_without_resume_is_refused_and_overwrite_starts_afresh(tmp_path, unfinished, reference, capsys):
    out = copy_unfinished(unfinished, tmp_path)
    before = snapshot(tmp_path)
    rc, err = run_cli(capsys, out)
    assert rc == 2 and "--resume" in err and "--overwrite" in err and "out.nc.ckpt.npz" in err
    assert err.count("\n") == 1 and snapshot(tmp_path) == before
    rc, err = run_cli(capsys, out, "--overwrite")
    assert rc == 0 and out.read_bytes() == reference
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]


@pytest.mark.parametrize("mode", [[], ["--resume"], ["--auto-resume"]])
def test_a_finished_trajectory_is_not_redone_and_replaced_without_overwrite(tmp_path, reference, capsys, mode):
    out = tmp_path / "out.nc"
    out.write_bytes(reference)
    rc, err = run_cli(capsys, out, *mode)
    assert rc == 2 and "exists (a finished run's trajectory)" in err and "--overwrite" in err
    assert err.count("\n") == 1 and sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]
    assert out.read_bytes() == reference


def _damage(out, how, rng):
    ckpt, part = out.with_name("out.nc.ckpt.npz"), out.with_name("out.nc.parts") / "part_00000001.npz"
    data = ckpt.read_bytes()
    if how == "checkpoint truncated":
        ckpt.write_bytes(data[: len(data) // 2])
    elif how == "checkpoint empty":
        ckpt.write_bytes(b"")
    elif how == "checkpoint random bytes":
        ckpt.write_bytes(rng.bytes(len(data)))
    elif how.startswith("checkpoint byte flipped"):
        b = bytearray(data)
        b[int(rng.integers(len(b)))] ^= 1 << int(rng.integers(8))
        ckpt.write_bytes(bytes(b))
    elif how == "checkpoint is a directory":
        ckpt.unlink()
        ckpt.mkdir()
    elif how == "part missing":
        part.unlink()
    elif how == "part truncated":
        part.write_bytes(part.read_bytes()[:-50])
    elif how == "part byte flipped":
        b = bytearray(part.read_bytes())
        b[len(b) // 2] ^= 0x04
        part.write_bytes(bytes(b))
    elif how == "parts directory missing":
        shutil.rmtree(part.parent)
    return "part" if how.startswith("part") else "checkpoint"


@pytest.mark.parametrize(
    "how",
    [
        "checkpoint truncated",
        "checkpoint empty",
        "checkpoint random bytes",
        "checkpoint byte flipped 1",
        "checkpoint byte flipped 2",
        "checkpoint byte flipped 3",
        "checkpoint is a directory",
        "part missing",
        "part truncated",
        "part byte flipped",
        "parts directory missing",
    ],
)
def test_a_damaged_checkpoint_or_part_is_refused_before_any_work(tmp_path, unfinished, capsys, how):
    out = copy_unfinished(unfinished, tmp_path)
    what = _damage(out, how, np.random.default_rng(list(how.encode())))  # a fixed generator per case
    before = snapshot(tmp_path)
    for flag in ("--resume", "--auto-resume"):
        rc, err = run_cli(capsys, out, flag)
        assert rc == 2, (flag, err)
        assert err.count("\n") == 1 and "Traceback" not in err
        assert "part" in err if what == "part" else "out.nc.ckpt.npz" in err, err
        assert snapshot(tmp_path) == before  # nothing written, nothing removed


def test_resume_needs_a_checkpoint_with_the_same_parameters(tmp_path, unfinished, reference, capsys):
    out = copy_unfinished(unfinished, tmp_path)
    before = snapshot(tmp_path)
    rc, err = run_cli(capsys, out, "--resume", "--mu", "0.5")
    assert rc == 2 and "other parameters (mu)" in err and snapshot(tmp_path) == before
    rc, err = run_cli(capsys, tmp_path / "other.nc", "--resume")
    assert rc == 2 and "no checkpoint" in err and snapshot(tmp_path) == before
    # auto-resume starts afresh when the parameters differ, and keeps the old checkpoint aside, saying where
    rc, err = run_cli(capsys, out, "--auto-resume", "--duration", "0.01")
    assert rc == 0 and "other parameters (duration)" in err and "starting afresh" in err
    assert "kept aside as '" + str(tmp_path / "out.kept1.nc.ckpt.npz") + "'" in err and err.count("\n") == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.kept1.nc.ckpt.npz", "out.kept1.nc.parts", "out.nc"]
    kept = {k.replace("out.kept1.nc", "out.nc"): v for k, v in snapshot(tmp_path).items() if "kept1" in k}
    assert kept == {k: v for k, v in before.items()}  # renamed, not changed
    # ... and it goes on under its new name to the uninterrupted run's bytes, as the note says
    rc, err = run_cli(capsys, tmp_path / "out.kept1.nc", "--resume")
    assert rc == 0, err
    assert (tmp_path / "out.kept1.nc").read_bytes() == reference
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.kept1.nc", "out.nc"]


def test_a_second_checkpoint_of_other_parameters_is_kept_aside_under_the_next_free_name(tmp_path, unfinished, capsys):
    out = copy_unfinished(unfinished, tmp_path)
    (tmp_path / "out.kept1.nc").write_bytes(b"a finished run of that name")
    rc, err = run_cli(capsys, out, "--auto-resume", "--duration", "0.01", "--checkpoint-interval", "1")
    assert rc == 0 and "out.kept2.nc.ckpt.npz" in err
    assert (tmp_path / "out.kept1.nc").read_bytes() == b"a finished run of that name"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "out.kept1.nc",
        "out.kept2.nc.ckpt.npz",
        "out.kept2.nc.parts",
        "out.nc",
    ]


def test_a_finished_run_whose_assembly_fails_keeps_everything_and_resume_writes_it(
    tmp_path, reference, capsys, monkeypatch
):
    out = tmp_path / "out.nc"

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sim, "assemble", disk_full)
    rc, err = run_cli(capsys, out)
    assert rc == 1 and err.count("\n") == 2 and err.index("afresh") < err.index("the run is complete")
    assert "the run is complete" in err and "No space left on device" in err and "--resume" in err
    assert not out.exists() and (tmp_path / "out.nc.ckpt.npz").is_file()
    assert len(list((tmp_path / "out.nc.parts").glob("part_*.npz"))) >= 1
    monkeypatch.undo()

    def no_stepping(*args, **kwargs):
        raise AssertionError("the final checkpoint holds the end of the run: no step is needed")

    monkeypatch.setattr(sim, "advance", no_stepping)
    rc, err = run_cli(capsys, out, "--resume")
    assert rc == 0, err
    assert out.read_bytes() == reference
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]


def _as_format_1(ckpt, fbuf_value):
    """Rewrite a checkpoint as rotdisp's format 1 wrote it: with per-chunk force buffers (2, N, 6)."""
    import json

    from rotdisp.io import save_npz

    with np.load(ckpt) as z:
        arrays = {k: z[k] for k in z.files if k != "fbuf"}
    head = json.loads(bytes(arrays.pop("_head")).decode())
    head["format"] = 1
    n = arrays["pos"].shape[0]
    save_npz(
        ckpt, _head=np.frombuffer(json.dumps(head).encode(), np.uint8), fbuf=np.full((2, n, 6), fbuf_value), **arrays
    )


def test_a_format_1_checkpoint_resumes_and_one_with_force_sums_left_in_it_is_refused(
    tmp_path, unfinished, reference, capsys
):
    """Format 1 held the force buffers, zero between steps: dropped on reading, the run goes on to the
    same bytes (the state is the same). Non-zero buffers mean a damaged file: refused, nothing written."""
    out = copy_unfinished(unfinished, tmp_path)
    ckpt = out.with_name(out.name + ".ckpt.npz")
    _as_format_1(ckpt, 1.0)
    before = snapshot(tmp_path)
    rc, err = run_cli(capsys, out, "--resume")
    assert rc == 2 and "force buffers are not zero" in err and snapshot(tmp_path) == before
    _as_format_1(ckpt, 0.0)
    rc, err = run_cli(capsys, out, "--resume")
    assert rc == 0, err
    assert out.read_bytes() == reference


def full_disk(monkeypatch, fails):
    """Every .npz write for which ``fails(arrays, k)`` is true (k counts the checkpoint writes) writes some
    bytes and then fails as a full disk does (ENOSPC), inside the one atomic writer."""
    import errno

    real, calls = np.savez, [0]

    def savez(fh, **arrays):
        if "_head" in arrays:
            calls[0] += 1
        if fails(arrays, calls[0]):
            fh.write(b"\0" * 100)
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fh, **arrays)

    monkeypatch.setattr(np, "savez", savez)


def test_a_checkpoint_write_on_a_full_disk_keeps_the_previous_one_and_resume_continues(
    tmp_path, reference, capsys, monkeypatch
):
    out = tmp_path / "out.nc"
    full_disk(monkeypatch, lambda arrays, k: "_head" in arrays and k == 6)  # the 6th checkpoint, step 6000
    rc, err = run_cli(capsys, out)
    assert rc == 1 and err.count("\n") == 2 and "No space left on device" in err, err
    assert "out.nc.ckpt.npz" in err and "--resume" in err and "Traceback" not in err
    kept = snapshot(tmp_path)
    # no temporary left; part 2 was flushed before the failed write and is beyond the kept checkpoint's frames
    assert sorted(kept) == ["out.nc.ckpt.npz"] + [f"out.nc.parts/part_0000000{k}.npz" for k in range(3)]
    monkeypatch.undo()
    rc, err = run_cli(capsys, out, "--resume")
    assert rc == 0 and "at step 5000" in err, err
    assert out.read_bytes() == reference


@pytest.mark.parametrize("interval", [CI, 1.0])  # the first of many checkpoints; the final one, the only one
def test_a_run_whose_only_checkpoint_fails_never_advises_a_resume_that_cannot_work(
    tmp_path, reference, capsys, monkeypatch, interval
):
    """The final checkpoint's write failed with nothing before it (issue 20): parts were left and the advised
    --resume failed with 'no checkpoint'. Now the message says what works, and that works."""
    out = tmp_path / "out.nc"
    full_disk(monkeypatch, lambda arrays, k: "_head" in arrays)
    rc, err = run_cli(capsys, out, "--checkpoint-interval", str(interval))
    assert rc == 1 and "No space left on device" in err and "--resume" not in err, err
    assert not (tmp_path / "out.nc.ckpt.npz").exists()
    advice = "--overwrite" if (tmp_path / "out.nc.parts").exists() else "run the same command again"
    assert advice in err and err.count("\n") == 2, err
    assert (tmp_path / "out.nc.parts").exists() == (interval == 1.0)  # frames flushed before the checkpoint
    monkeypatch.undo()
    rc, err = run_cli(capsys, out, "--resume")
    assert rc == 2 and "no checkpoint" in err and ("--overwrite" in err) == (interval == 1.0)
    rc, err = run_cli(capsys, out, *(["--overwrite"] if interval == 1.0 else []))
    assert rc == 0, err
    assert out.read_bytes() == reference


def test_a_checkpoint_with_the_bed_sums_by_position_resumes_to_the_same_bytes(tmp_path, unfinished, reference, capsys):
    """Checkpoints written before the sums were named kept them as the list [fill, psi, gamma, frames]."""
    import json

    from rotdisp.io import save_npz

    out = copy_unfinished(unfinished, tmp_path)
    cpath = out.with_name(out.name + ".ckpt.npz")
    with np.load(cpath) as z:
        arrays = {k: z[k] for k in z.files}
    head = json.loads(bytes(arrays.pop("_head")).decode())
    named = head["meta"]["figures"]
    assert sorted(named) == ["fill", "frames", "repose_angle", "surface_angle"] and named["frames"] == 2
    head["meta"]["figures"] = [named["fill"], named["surface_angle"], named["repose_angle"], named["frames"]]
    save_npz(cpath, _head=np.frombuffer(json.dumps(head).encode(), np.uint8), **arrays)
    rc, err = run_cli(capsys, out, "--resume")
    assert rc == 0, err
    assert out.read_bytes() == reference
    for bad in ([1.0, 2.0, 3.0], [1.0, 2.0, 3.0, -1], {"fill": 1.0}):  # and what is neither form is refused
        from rotdisp.dem.checkpoint import BedSums

        assert BedSums.from_meta(bad) is None


@pytest.mark.slow  # a fresh interpreter: about 5 s on 2 busy cores
def test_sigkill_after_a_checkpoint_was_kept_aside_loses_neither_run(tmp_path, unfinished, reference, capsys):
    """`--auto-resume` with other parameters keeps the old checkpoint aside, starts afresh and is killed
    (SIGKILL) inside its own first checkpoint write: the kept checkpoint still continues to the reference
    bytes under its new name, and the new run goes on from where it was killed."""
    out = copy_unfinished(unfinished, tmp_path)
    other = ["--duration", "0.01"]
    proc = subprocess.run(
        [sys.executable, "-c", KILLER, "2", *ARGS, *other, "-o", str(out), "--auto-resume"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == -9 and "kept aside as" in proc.stderr, proc.stderr
    rc, err = run_cli(capsys, tmp_path / "out.kept1.nc", "--resume")
    assert rc == 0, err
    assert (tmp_path / "out.kept1.nc").read_bytes() == reference
    rc, err = run_cli(capsys, out, *other, "--auto-resume")
    # killed at its 2nd fsync, that of the directory after its first checkpoint's rename: it continues
    assert rc == 0 and "continuing from checkpoint" in err and "kept aside" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.kept1.nc", "out.nc"]


def test_a_record_with_velocities_keeps_the_positions_and_resumes_to_the_same_bytes(tmp_path, reference):
    """record="velocities" adds vx, vy, vz and changes nothing else: the same x, y, z as the default
    record, bit for bit; killed and resumed it gives the bytes of an uninterrupted run; the velocities
    are those of the motion (central differences of the positions over two frames agree with them)."""
    import dataclasses

    import xarray as xr

    pv = dataclasses.replace(P, record="velocities")
    ref_v = tmp_path / "ref_v.nc"
    assert simulate(pv, ref_v, progress=False, checkpoint_interval=CI) == ref_v
    out = tmp_path / "out.nc"
    assert simulate(pv, out, progress=False, checkpoint_interval=CI, stop_after=5500) is None
    assert simulate(pv, out, resume=True, progress=False, checkpoint_interval=CI) == out
    assert out.read_bytes() == ref_v.read_bytes()
    (tmp_path / "ref.nc").write_bytes(reference)
    with xr.open_dataset(tmp_path / "ref.nc") as a, xr.open_dataset(ref_v) as b:
        for v in ("x", "y", "z"):
            np.testing.assert_array_equal(a[v].values, b[v].values)
        assert "vx" not in a and all(
            b[v].attrs["units"] == "m s-1" and b[v].attrs["long_name"] for v in ("vx", "vy", "vz")
        )
        # 0.73 (x) and 0.89 (y) measured on this bed (particles rattle within the 0.02 s of a central difference); a
        # component stored in the wrong place or at the wrong frame would give about 0
        for p, v in (("x", "vx"), ("y", "vy")):
            fd = (b[p].values[2:] - b[p].values[:-2]) / (2 * P.dt_out)
            assert np.corrcoef(fd.ravel(), b[v].values[1:-1].ravel())[0, 1] > 0.6, v
