"""A default DEM point (beta 7.5, L = 0.012 m) with a longer record: a test of issue 18's band goal that the
default's two segments cannot give (docs/validation.md, "What the band can test").

Usage:
    python validation/long_record/long_record.py RESULTS WORKDIR FILL [SEGMENTS] > fill_FILL.txt

RESULTS is a finished default run (`make run`), WORKDIR a folder for this script's files. Steps, each skipped when
its file exists (the DEM run resumes from its checkpoint when stopped):

1. `rotdisp dem` of the default's point at FILL (0.26 or 0.5), beta 7.5, L = 0.012 m with the same parameters and
   seed (rotdisp.sweep.dem.run_params of config.yaml), the record SEGMENTS x 20.16 s instead of 2 x 20.16 s (its first
   two segments are the default's; 8 segments: 1.45e10 particle-steps at fill 0.26, about 45 min on one core here,
   3.0e10 at fill 0.5, about 105 min);
2. `rotdisp dem-analyse` with the default's analysis options and SEGMENTS segments;
3. the measured Monte Carlo of that point (rotdisp.sweep.calibrate.write_measured, the workflow's settings; sigma from
   the default run's horizontal drum);
4. printed: the band's probability of holding the exact curve (rotdisp.dem.rmsd.band_coverage), the crossings of
   the segments' curves, and the share of the window inside +-2 s.e. for the measured Monte Carlo, for the default
   run's measured Monte Carlo and for the DEM's own mean of its segments; the RMS deviations.
"""

import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from rotdisp.cube.figures import BAND_SE
from rotdisp.dem.rmsd import band_coverage
from rotdisp.sweep.calibrate import write_measured
from rotdisp.sweep.dem import analysis_options, analysis_params, options, run_params

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "validation" / "cycles"))
from inputs import agreement  # noqa: E402  (the band fraction and RMS deviation of validation/cycles)

BETA, LENGTH = 7.5, 0.012


def rotdisp(args: str) -> None:
    """``rotdisp ARGS`` with this interpreter's package."""
    cmd = f"{shlex.quote(sys.executable)} -m rotdisp {args}"
    print(f"# {cmd}", file=sys.stderr)
    subprocess.run(cmd, shell=True, check=True)


def at(t, y) -> str:
    """RMSD y [m^2] at 5, 10 and 20 s in mm^2."""
    return " / ".join(f"{np.interp(s, t, y) * 1e6:.1f}" for s in (5.04, 10.08, 20.16))


def main(results: str, workdir: str, fill: str, segments: str = "8") -> None:
    results, work, fill = Path(results), Path(workdir), float(fill)
    point_of = {"fill": fill, "beta": BETA, "length": LENGTH}
    name = f"fill~{fill:g}_beta~{BETA:.1f}_length~{LENGTH:g}.nc"
    horizontal = f"fill~{fill:g}_beta~0.0_length~{LENGTH:g}.nc"
    work.mkdir(parents=True, exist_ok=True)
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    dem = config["dem"]
    dem["analysis"]["segments"] = int(segments)
    dt_out = float(config["time"]["dt_out"])
    traj, point, measured = work / "traj.nc", work / name, work / "measured.nc"
    if not traj.exists():  # written when complete; a stopped run left its checkpoint beside it
        p = run_params(dem, point_of, dt_out, cylinder=config["cylinder"])
        rotdisp(f"dem {options(p)} --threads 1 --auto-resume --no-progress -o {traj}")
    if not point.exists():
        rotdisp(f"dem-analyse {traj} -o {point} {analysis_options(analysis_params(dem, dt_out))}")
    if not measured.exists():
        settings = dict(
            particles=int(config["mc"]["particles"]),
            base_seed=int(config["mc"]["base_seed"]),
            radius=float(config["cylinder"]["radius"]),
            rps=float(config["cylinder"]["rps"]),
            t_end=float(config["time"]["t_end"]),
        )
        write_measured(point, measured, horizontal_point=results / "points" / "dem" / horizontal, **settings)
    with xr.open_dataset(point) as long, xr.open_dataset(measured) as mc:
        t = long.t.values
        ok = t > 0.0
        seg = long.rmsd_segment.transpose("segment", "t").values[:, ok]
        dem_rmsd, err = long.rmsd.values[ok], long.rmsd_se.values[ok]
        y = mc.rmsd.sel(t=t[ok]).values
    with xr.open_dataset(results / "rmsd.nc") as cube:
        default_mc = cube.rmsd_mc_measured.sel(fill=fill, beta=BETA, length=LENGTH).sel(t=t[ok]).values
    k = seg.shape[0]
    crossings = sum(int(np.sum(np.diff(np.sign(a - b)) != 0)) for i, a in enumerate(seg) for b in seg[i + 1 :])
    rel = err / dem_rmsd
    print(
        f"fill {fill:g}, beta {BETA:g}, L = {LENGTH:g} m, {k} segments of 20.16 s: the band +-{BAND_SE:g} s.e. "
        f"holds the exact curve at each t with p = {band_coverage(k, BAND_SE):.3f}; {crossings} crossings among "
        f"the {k * (k - 1) // 2} pairs of segment curves; s.e. / RMSD median {np.median(rel):.3f}, min {rel.min():.3f}"
    )
    print(f"   DEM: RMSD at 5, 10, 20 s {at(t[ok], dem_rmsd)} mm^2")
    for name, curve in (
        ("measured Monte Carlo of this record", y),
        ("the default run's measured Monte Carlo (2 segments)", default_mc),
        ("the DEM's mean of its segments", seg.mean(axis=0)),
        ("the DEM's first two segments (the default's record)", seg[:2].mean(axis=0)),
    ):
        inside, rms = agreement(t[ok], curve, dem_rmsd, err)
        print(
            f"   {name}: inside the band on {inside:.1%} of the window, RMS deviation "
            f"{rms:.1%}, RMSD at 5, 10, 20 s {at(t[ok], curve)} mm^2"
        )

    figure(work / f"fill_{fill:g}.png", fill, k, t[ok], dem_rmsd, err, seg[:2].mean(axis=0), y, default_mc)


def figure(path: Path, fill: float, k: int, t, dem, err, first_two, mc, default_mc) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    mm2 = 1e6
    ax.fill_between(t, (dem - BAND_SE * err) * mm2, (dem + BAND_SE * err) * mm2, color="0.75", linewidth=0)
    ax.plot(t, dem * mm2, "k", label=f"DEM, {k} segments, band +-{BAND_SE:g} s.e. (p = {band_coverage(k):.2f})")
    ax.plot(t, first_two * mm2, "k:", label="DEM, its first 2 segments (the default's record)")
    ax.plot(t, mc * mm2, "C3", label=f"measured Monte Carlo from the {k}-segment record")
    ax.plot(t, default_mc * mm2, "C3--", label="measured Monte Carlo of the default run")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("RMSD (mm$^2$)")
    ax.set_title(f"fill {fill:g}, beta {BETA:g} deg, L = {LENGTH * 1e3:g} mm")
    ax.legend(loc="upper left", fontsize="x-small")
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main(*sys.argv[1:])
