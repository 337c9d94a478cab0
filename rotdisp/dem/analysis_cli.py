"""``rotdisp dem-analyse``: the paper's DEM results from a trajectory file.

Writes one NetCDF file (atomically, with provenance) holding RMSD(t) by segment
averaging, the free-surface angle and angle of repose (Eq. 3), the measured
fill, the bed's mean axial velocity, the Fig. 7 displacement map and the flowing
layer (passages, velocity profile; trajectories with velocities); with
``--figures DIR`` also the PNG figures rmsd.png, surface.png, snapshot.png (Fig. 6)
and displacement_map.png (Fig. 7).
"""

from __future__ import annotations

import argparse

#: figure file names written under --figures
FIGURES = ("rmsd.png", "surface.png", "snapshot.png", "displacement_map.png")


def _analysis_params():
    from rotdisp.dem.analysis import AnalysisParams

    return AnalysisParams


def __getattr__(name: str):
    """``_Defaults``: the defaults of AnalysisParams as attributes (the options are generated from it;
    kept only for tests/test_dem_analysis.py::test_cli_defaults_are_the_analysis_defaults)."""
    if name == "_Defaults":
        from dataclasses import asdict
        from types import SimpleNamespace

        return SimpleNamespace(**asdict(_analysis_params()()))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``rotdisp dem-analyse`` on the sub-parsers ``subparsers`` (:func:`rotdisp.cli.build_parser`)."""
    from rotdisp.validation import INTEGER, add_options

    p = subparsers.add_parser(
        "dem-analyse",
        help="analyse a DEM trajectory: RMSD by segments, angle of repose, fill, Fig. 6/7",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
    )
    p.add_argument("trajectory", help="trajectory NetCDF file written by `rotdisp dem`")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        help="analysis NetCDF file to write (atomically; its directory must exist; not the trajectory)",
    )
    add_options(p, _analysis_params())
    p.add_argument(
        "--figures",
        default=None,
        metavar="DIR",
        help="directory for the PNG figures (" + ", ".join(FIGURES) + "); created if its parent exists",
    )
    p.add_argument(
        "--snapshot-frame",
        type=INTEGER,
        default=-1,
        metavar="N",
        help="frame index of the Fig. 6 snapshot [1], negative from the end; default -1 (the last frame)",
    )
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``rotdisp dem-analyse`` with the parsed ``args``; returns the exit status."""
    from dataclasses import fields
    from pathlib import Path

    from rotdisp import io
    from rotdisp.dem import analysis, plots
    from rotdisp.dem.rmsd import read_frames

    params = analysis.AnalysisParams(**{f.name: getattr(args, f.name) for f in fields(analysis.AnalysisParams)})
    output = io.check_output(args.output, "output", inputs=[args.trajectory])
    fig_dir = None
    if args.figures is not None:
        fig_dir = io.check_output_dir(args.figures, "figures", FIGURES, inputs=[args.trajectory, args.output])
        if Path(args.output).resolve().parent == fig_dir.resolve() and Path(args.output).name in FIGURES:
            raise ValueError(f"output = {args.output!r} is also one of the figures {list(FIGURES)}")
    ds = io.open_netcdf(args.trajectory, "trajectory", decode_times=False, decode_timedelta=False)
    try:
        traj = analysis.open_trajectory(ds)
    except ValueError as err:
        ds.close()
        raise ValueError(f"trajectory = {args.trajectory!r}: {err}") from None
    try:
        analysis.check_params(traj, params)  # everything validated before any work
        plots.check_snapshot(traj, args.snapshot_frame)  # also without --figures: a given option is checked
        if fig_dir is not None:
            for name in ("x", "y", "z"):  # the snapshot's frame, which the analysis may not read
                read_frames(traj, name, args.snapshot_frame)
        io.remove_temporary_files(output)
        try:
            res = analysis.point_dataset(traj, params, source=str(Path(args.trajectory).resolve()))
        except (OSError, RuntimeError) as err:  # netCDF/HDF5 read errors of a damaged file
            reason = " ".join(str(err).split())[:200]
            raise ValueError(f"trajectory = {args.trajectory!r} could not be read to its end ({reason})") from None
        io.write_netcdf(res, output)
        if fig_dir is not None:
            for name in FIGURES:
                io.remove_temporary_files(fig_dir / name)
            plots.plot_rmsd(res, fig_dir / "rmsd.png")
            plots.plot_surface(res, fig_dir / "surface.png")
            plots.plot_snapshot(traj, fig_dir / "snapshot.png", frame=args.snapshot_frame)
            plots.plot_displacement_map(
                res["displacement_map"], fig_dir / "displacement_map.png", radius=float(traj.attrs["radius"])
            )
    finally:
        traj.close()
    print(summary(res))
    return 0


def summary(res) -> str:
    """A few lines with the headline numbers of an analysis Dataset."""
    t_end = float(res["t"].values[-1])
    return "\n".join(
        [
            f"angle of repose gamma = {float(res['gamma']):.2f} degree "
            f"(surface angle psi = {float(res['psi']):.2f} degree)",
            f"fill: {float(res['fill_surface']):.3f} from the surface, {float(res['fill_packing']):.3f} from the "
            f"particle volume at packing fraction {float(res['packing_fraction']):.3f}",
            f"mean axial velocity = {float(res['axial_velocity']):.4g} m/s",
            f"RMSD({t_end:g} s) = {float(res['rmsd'].values[-1]):.4g} +- {float(res['rmsd_se'].values[-1]):.2g} m^2 "
            f"({res.sizes['segment']} segments)",
            layer_summary(res),
        ]
    )


def layer_summary(res) -> str:
    """One line on the flowing layer of an analysis Dataset (rotdisp.dem.passages)."""
    if not res.attrs.get("layer_measured", 0):
        return "flowing layer: not measured (the trajectory has no velocities: rotdisp dem --record velocities)"
    v = {k: float(res[k]) for k in ("passages_dem", "passage_corr_dem", "transit_time_dem", "sigma_passage_dem")}
    return (
        f"flowing layer: {v['passages_dem']:.0f} passages, corr(w1, w2) = {v['passage_corr_dem']:.3f}, "
        f"mean t_s = {v['transit_time_dem']:.3g} s, sigma from passages = {v['sigma_passage_dem']:.4f}, "
        f"u_s = {float(res['surface_velocity_dem']):.3g} m/s, delta_0 = {float(res['layer_thickness_dem']):.3g} m"
    )
