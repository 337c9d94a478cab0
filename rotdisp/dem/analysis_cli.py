"""``rotdisp dem-analyse``: the paper's DEM results from a trajectory file.

Writes one NetCDF file (atomically, with provenance) holding RMSD(t) by segment
averaging, the free-surface angle and angle of repose (Eq. 3), the measured
fill, the bed's mean axial velocity and the Fig. 7 displacement map; with
``--figures DIR`` also the PNG figures rmsd.png, surface.png, snapshot.png (Fig. 6)
and displacement_map.png (Fig. 7).
"""
from __future__ import annotations

import argparse

#: figure file names written under --figures
FIGURES = ("rmsd.png", "surface.png", "snapshot.png", "displacement_map.png")


class _Defaults:
    """The defaults of ``rotdisp.dem.analysis.AnalysisParams``, repeated here so that ``--help``
    does not import xarray (a test checks that the two agree)."""

    segment = 60.0
    segments = 15
    observation = 200.0
    bin = 0.004
    surface_frames = 200
    surface_fraction = 0.6
    max_bytes = 64 * 2**20


def add_parser(subparsers) -> argparse.ArgumentParser:
    p0 = _Defaults
    p = subparsers.add_parser(
        "dem-analyse",
        help="analyse a DEM trajectory: RMSD by segments, angle of repose, fill, Fig. 6/7",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
    )
    p.add_argument("trajectory", help="trajectory NetCDF file written by `rotdisp dem`")
    p.add_argument("-o", "--output", required=True, help="analysis NetCDF file to write")
    p.add_argument("--segment", type=float, default=p0.segment,
                   help=f"length of one RMSD segment [s] (default {p0.segment:g}, paper)")
    p.add_argument("--segments", type=int, default=p0.segments,
                   help=f"number of RMSD segments [1] (default {p0.segments}, paper)")
    p.add_argument("--observation", type=float, default=p0.observation,
                   help=f"observation time of the displacement map [s] (default {p0.observation:g}, paper Fig. 7)")
    p.add_argument("--bin", type=float, default=p0.bin,
                   help=f"side of the square bins of the displacement map [m] (default {p0.bin:g}, paper Fig. 7)")
    p.add_argument("--window-step", type=float, default=None,
                   help="spacing of the displacement-map windows [s] (default: the observation time)")
    p.add_argument("--surface-frames", type=int, default=p0.surface_frames,
                   help=f"frames averaged to find the free surface [1] (default {p0.surface_frames})")
    p.add_argument("--surface-fraction", type=float, default=p0.surface_fraction,
                   help=f"central fraction of the surface chord used in the line fit [1] "
                        f"(default {p0.surface_fraction:g})")
    p.add_argument("--surface-bin", type=float, default=None,
                   help="cell side for the surface detection [m] (default: median particle diameter)")
    p.add_argument("--max-bytes", type=int, default=p0.max_bytes,
                   help=f"memory budget of one slab of frames read at a time [bytes] (default {p0.max_bytes})")
    p.add_argument("--figures", default=None, metavar="DIR",
                   help="directory for the PNG figures (" + ", ".join(FIGURES) + ")")
    p.add_argument("--snapshot-frame", type=int, default=-1,
                   help="frame index of the Fig. 6 snapshot [1] (default -1: the last frame)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from rotdisp.dem import analysis, plots
    from rotdisp.io import provenance, write_netcdf

    params = analysis.AnalysisParams(
        segment=args.segment, segments=args.segments, observation=args.observation, bin=args.bin,
        window_step=args.window_step, surface_frames=args.surface_frames,
        surface_fraction=args.surface_fraction, surface_bin=args.surface_bin, max_bytes=args.max_bytes,
    )
    traj = analysis.open_trajectory(args.trajectory)
    try:
        analysis.check_params(traj, params)  # everything validated before any work
        if args.figures is not None:
            plots.check_snapshot(traj, args.snapshot_frame)
        res = analysis.analyse(traj, params)
        res.attrs = provenance(params, source=str(Path(args.trajectory).resolve()),
                               source_parameters=traj.attrs.get("parameters", json.dumps(
                                   {k: v for k, v in traj.attrs.items() if isinstance(v, (int, float, str))},
                                   default=str)),
                               source_rotdisp_version=str(traj.attrs.get("rotdisp_version", "unknown")),
                               beta=float(traj.attrs["beta"]), radius=float(traj.attrs["radius"]),
                               length=float(traj.attrs["length"]),
                               fill_requested=float(traj.attrs.get("fill", float("nan"))),
                               fill_measured_engine=float(traj.attrs.get("fill_measured", float("nan"))))
        write_netcdf(res, args.output)
        if args.figures is not None:
            fig_dir = Path(args.figures)
            plots.plot_rmsd(res, fig_dir / "rmsd.png")
            plots.plot_surface(res, fig_dir / "surface.png")
            plots.plot_snapshot(traj, fig_dir / "snapshot.png", frame=args.snapshot_frame)
            plots.plot_displacement_map(res["displacement_map"], fig_dir / "displacement_map.png",
                                        radius=float(traj.attrs["radius"]))
    finally:
        traj.close()
    print(summary(res))
    return 0


def summary(res) -> str:
    """A few lines with the headline numbers of an analysis Dataset."""
    t_end = float(res["t"].values[-1])
    return "\n".join([
        f"angle of repose gamma = {float(res['gamma']):.2f} degree (surface angle psi = {float(res['psi']):.2f} degree)",
        f"fill: {float(res['fill_surface']):.3f} from the surface, {float(res['fill_packing']):.3f} from the "
        f"particle volume at packing fraction {float(res['packing_fraction']):.3f}",
        f"mean axial velocity = {float(res['axial_velocity']):.4g} m/s",
        f"RMSD({t_end:g} s) = {float(res['rmsd'].values[-1]):.4g} +- {float(res['rmsd_sem'].values[-1]):.2g} m^2 "
        f"({res.sizes['segment']} segments)",
    ])
