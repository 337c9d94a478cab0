#!/usr/bin/env python
"""Hand-run science check of the DEM (paper Section 3): angle of repose, fill, RMSD shape.

Runs a small drum at Table 1 values through the command line
(``rotdisp dem ... -o traj.nc``), analyses the trajectory with
``rotdisp.dem.analysis`` and prints the measured dynamic angle of repose (the
paper found gamma = 28 degrees), the fill the bed actually has, the bed's mean
axial velocity and the shape of RMSD(t): the least-squares line and parabola
through it, and the dominant period of the oscillation about the line (the
paper, Fig. 4a: at fill 0.26 RMSD oscillates about a linear increase, the
oscillation damping out at larger times).

This is not a test and is not run in CI: at the defaults (L = 0.021 m, i.e. about
1536 particles at fill 0.26, 20 s warm-up + 120 s record at dt = 1e-5 s, i.e.
1.4e7 steps) it takes of the order of an hour or more on two cores; record what
it prints (with the machine, the date and the commit) in validation/README.md.
``--trajectory FILE`` analyses an existing trajectory instead of running the engine.

    python validation/dem_validation.py --out validation/out            # run + analyse
    python validation/dem_validation.py --trajectory traj.nc --segment 60 --segments 15
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

#: the paper's measured dynamic angle of repose [degree] (Section 3)
PAPER_GAMMA = 28.0


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--trajectory", help="analyse this trajectory file instead of running the engine")
    p.add_argument("--out", default="validation/out", help="directory for traj.nc, analysis.nc, figures")
    p.add_argument("--fill", type=float, default=0.26, help="requested fill [1] (paper: 0.26, 0.5)")
    p.add_argument("--beta", type=float, default=7.5, help="inclination [degree] (Table 1: 7.5)")
    p.add_argument(
        "--length", type=float, default=0.021, help="periodic cell length [m] (paper 0.21; a multiple of 3 mm)"
    )
    p.add_argument("--warmup", type=float, default=20.0, help="rotation before the first frame [s] (paper 40)")
    p.add_argument("--duration", type=float, default=120.0, help="recorded time [s] (paper 900)")
    p.add_argument("--dt-out", type=float, default=0.1, help="frame interval [s]")
    p.add_argument("--segment", type=float, default=20.0, help="RMSD segment length [s] (paper 60)")
    p.add_argument("--segments", type=int, default=6, help="number of RMSD segments [1] (paper 15)")
    p.add_argument("--observation", type=float, default=40.0, help="Fig. 7 observation time [s] (paper 200)")
    p.add_argument("--engine-args", default="", help="extra options passed to `rotdisp dem`, quoted as one string")
    p.add_argument("--record", help="also write the printed figures as JSON to this file")
    return p.parse_args(argv)


def run_engine(a: argparse.Namespace, traj: Path) -> float:
    """Run ``rotdisp dem`` with the issue's options; returns the wall time [s]."""
    cmd = [
        sys.executable,
        "-m",
        "rotdisp",
        "dem",
        "--fill",
        str(a.fill),
        "--beta",
        str(a.beta),
        "--length",
        str(a.length),
        "--warmup",
        str(a.warmup),
        "--duration",
        str(a.duration),
        "--dt-out",
        str(a.dt_out),
        "-o",
        str(traj),
        *a.engine_args.split(),
    ]
    if subprocess.run([sys.executable, "-m", "rotdisp", "dem", "--help"], capture_output=True).returncode != 0:
        raise SystemExit(
            "`rotdisp dem` is not available (the DEM engine's command); "
            "pass --trajectory FILE to analyse an existing trajectory"
        )
    print("running:", " ".join(cmd), flush=True)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t0


def rmsd_shape(res) -> dict:
    """Line and parabola through RMSD(t), and the dominant period of the residual about the line."""
    t = res["t"].values
    r = res["rmsd"].values
    lin = np.polyfit(t, r, 1)
    quad = np.polyfit(t, r, 2)
    resid = r - np.polyval(lin, t)
    spec = np.abs(np.fft.rfft(resid - resid.mean())) ** 2
    freq = np.fft.rfftfreq(t.size, t[1] - t[0])
    k = int(np.argmax(spec[1:]) + 1) if spec.size > 1 else 0
    period = 1.0 / freq[k] if k else float("nan")
    rps = float(res["tn"].values[-1] / t[-1]) if "tn" in res.coords else float("nan")
    return {
        "rmsd_end_m2": float(r[-1]),
        "rmsd_se_end_m2": float(res["rmsd_se"].values[-1]),
        "linear_slope_m2_per_s": float(lin[0]),
        "D_ax_equivalent_m2_per_s": float(lin[0] / 2.0),
        "quadratic_term_share_at_end": float(quad[0] * t[-1] ** 2 / r[-1]) if r[-1] else float("nan"),
        "oscillation_rms_about_line_m2": float(np.sqrt(np.mean(resid**2))),
        "dominant_period_s": float(period),
        "dominant_period_revolutions": float(period * rps),
    }


def main(argv=None) -> int:
    a = parse_args(argv)
    from rotdisp.dem import analysis, plots
    from rotdisp.io import provenance, write_netcdf

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    wall = float("nan")
    if a.trajectory:
        traj = Path(a.trajectory)
    else:
        traj = out / "traj.nc"
        wall = run_engine(a, traj)
    ds = analysis.open_trajectory(traj)
    params = analysis.AnalysisParams(segment=a.segment, segments=a.segments, observation=a.observation)
    analysis.check_params(ds, params)
    t0 = time.perf_counter()
    res = analysis.analyse(ds, params)
    t_analysis = time.perf_counter() - t0
    res.attrs = provenance(params, source=str(traj.resolve()))
    write_netcdf(res, out / "analysis.nc")
    plots.plot_rmsd(res, out / "rmsd.png")
    plots.plot_surface(res, out / "surface.png")
    plots.plot_snapshot(ds, out / "snapshot.png")
    plots.plot_displacement_map(res["displacement_map"], out / "displacement_map.png", radius=float(ds.attrs["radius"]))
    summary = {
        "trajectory": str(traj),
        "particles": int(ds.sizes["particle"]),
        "frames": int(ds.sizes["time"]),
        "engine_wall_s": wall,
        "analysis_wall_s": t_analysis,
        "fill_requested": float(ds.attrs.get("fill", math.nan)),
        "fill_measured_engine": float(ds.attrs.get("fill_measured", math.nan)),
        "fill_surface": float(res["fill_surface"]),
        "fill_packing": float(res["fill_packing"]),
        "packing_fraction": float(res["packing_fraction"]),
        "psi_deg": float(res["psi"]),
        "gamma_deg": float(res["gamma"]),
        "gamma_paper_deg": PAPER_GAMMA,
        "surface_rms_residual_m": float(res["surface_rms_residual"]),
        "axial_velocity_m_per_s": float(res["axial_velocity"]),
        **rmsd_shape(res),
    }
    ds.close()
    width = max(map(len, summary))
    for key, value in summary.items():
        print(f"{key:<{width}}  {value:.6g}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    if a.record:
        Path(a.record).write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
