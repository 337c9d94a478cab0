"""Every file and directory the commands write gets the user's umask (0666 / 0777 & ~umask), like any
other program's output; mkstemp's private 0600 once leaked into the figures."""

import os
import stat

import numba
import pytest
from matplotlib.figure import Figure

from rotdisp.cli import main
from rotdisp.cube import figures
from rotdisp.dem.params import DEMParams
from rotdisp.dem.simulate import simulate

#: 316 spheres, 5000 steps: 5 frames 0.01 s apart after 0.01 s of settling
TINY = dict(radius=0.03, length=0.012, settle=0.01, warmup=0.0, duration=0.04, dt_out=0.01, seed=1)


def mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture(params=[0o027])
def umask(request):
    old = os.umask(request.param)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield request.param
    numba.set_num_threads(before)
    os.umask(old)


def test_every_command_writes_with_the_umask(tmp_path, umask, capsys):
    file_mode, dir_mode = 0o666 & ~umask, 0o777 & ~umask
    mc = tmp_path / "mc.nc"
    assert main(["mc", "--fill", "0.26", "--particles", "200", "--t-end", "1.2", "-o", str(mc)]) == 0
    assert mode(mc) == file_mode

    traj = tmp_path / "traj.nc"
    p = DEMParams(**TINY)
    assert simulate(p, traj, progress=False, checkpoint_interval=0.01, stop_after=3500) is None
    parts = tmp_path / "traj.nc.parts"
    assert mode(tmp_path / "traj.nc.ckpt.npz") == file_mode and mode(parts) == dir_mode
    assert [mode(q) for q in parts.iterdir()] == [file_mode] * len(list(parts.iterdir())) and any(parts.iterdir())
    assert simulate(p, traj, resume=True, progress=False, checkpoint_interval=0.01) == traj
    assert mode(traj) == file_mode

    out, figs = tmp_path / "analysis.nc", tmp_path / "figs"
    options = "--segment 0.02 --segments 2 --observation 0.02".split()
    assert main(["dem-analyse", str(traj), "-o", str(out), *options, "--figures", str(figs)]) == 0
    capsys.readouterr()
    assert mode(out) == file_mode and mode(figs) == dir_mode
    assert sorted(q.name for q in figs.iterdir()) == sorted(
        ["rmsd.png", "surface.png", "snapshot.png", "displacement_map.png"]
    )
    assert {mode(q) for q in figs.iterdir()} == {file_mode}

    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    assert mode(figures.save(fig, tmp_path / "cube_figure.png")) == file_mode
