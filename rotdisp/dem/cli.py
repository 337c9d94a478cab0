"""``rotdisp dem``: run the soft-sphere DEM of the drum and write its trajectory file."""
from __future__ import annotations

import argparse
from fractions import Fraction


def _number(text: str) -> float:
    """A float, also written as a fraction (``1/12``)."""
    try:
        return float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


#: (option, field, type, help) for the DEMParams fields; defaults come from DEMParams (Table 1)
OPTIONS = (
    ("--fill", "fill", _number, "requested fraction of the cross-section filled by the bed [1]"),
    ("--beta", "beta", _number, "inclination of the cylinder axis to the horizontal [degree]"),
    ("--length", "length", _number, "periodic cell length L, a multiple of the roughener diameter [m]"),
    ("--warmup", "warmup", _number, "rotation before the first frame (paper 40) [s]"),
    ("--duration", "duration", _number, "recorded time after the warm-up (paper 900) [s]"),
    ("--dt-out", "dt_out", _number, "output interval, a multiple of dt [s]"),
    ("--radius", "radius", _number, "cylinder radius R [m]"),
    ("--rps", "rps", _number, "rotation speed n, e.g. 1/12 [rev/s]"),
    ("--n-particles", "n_particles", int, "number of particles [1]; default: from fill and L (paper: 15360 at "
                                          "fill 0.26, 31460 at fill 0.5, L = 0.21 m)"),
    ("--d", "d", _number, "nominal particle diameter [m]"),
    ("--size-spread", "size_spread", _number, "half width of the uniform size distribution, relative [1]"),
    ("--rho", "rho", _number, "particle density [kg/m^3]"),
    ("--k-n", "k_n", _number, "normal spring stiffness per particle (pair: half) [N/m]"),
    ("--k-t", "k_t", _number, "tangential spring stiffness per particle (pair: half) [N/m]"),
    ("--eta-n", "eta_n", _number, "normal damping factor [1]"),
    ("--eta-t", "eta_t", _number, "tangential damping factor [1]"),
    ("--mu", "mu", _number, "coefficient of friction [1]"),
    ("--g", "g", _number, "gravitational acceleration [m/s^2]"),
    ("--dt", "dt", _number, "time step, <= t_col/30 [s]"),
    ("--settle", "settle", _number, "settling time with the cylinder at rest, before rotation [s]"),
    ("--seed", "seed", int, "random seed of sizes and insertion (same seed, same numbers) [1]"),
    ("--n-rougheners", "n_rougheners", int, "number of roughener lines on the wall [1]"),
    ("--roughener-diameter", "roughener_diameter", _number, "diameter of the roughener spheres [m]"),
    ("--roughener-phase0", "roughener_phase0", _number, "angle of roughener line 0 at rotation start [rad]"),
    ("--skin", "skin", _number, "Verlet skin of the neighbour list (numerics only) [m]"),
)


def add_parser(sub) -> None:
    from rotdisp.dem.params import DEMParams  # light module (no numba kernels)

    defaults = DEMParams()
    p = sub.add_parser(
        "dem", help="soft-sphere DEM of the rotating cylinder (paper Section 3)",
        description="Soft-sphere DEM of the inclined rotating cylinder (paper Section 3, Table 1 defaults): "
        "insertion, settling, warm-up, then x, y, unwrapped z [m] of every particle every dt-out written to a "
        "chunked NetCDF trajectory. z is along the axis, downhill positive; x horizontal; gravity "
        "(0, -g cos beta, g sin beta); the cylinder turns about +z.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    for flag, name, typ, text in OPTIONS:
        p.add_argument(flag, dest=name, type=typ, default=getattr(defaults, name), help=text)
    p.add_argument("-o", "--output", required=True, help="output NetCDF trajectory (written atomically)")
    p.add_argument("--checkpoint-interval", type=_number, default=10.0,
                   help="simulated time between checkpoints (<output>.ckpt.npz) [s]")
    p.add_argument("--resume", action="store_true",
                   help="continue from the checkpoint of --output (same parameters required)")
    p.add_argument("--threads", type=int, default=None, help="numba threads (default: all cores) [1]")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotdisp.dem.params import DEMParams

    params = DEMParams(**{name: getattr(args, name) for _, name, _, _ in OPTIONS})
    if args.threads is not None:
        import numba

        if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
            raise ValueError(f"threads = {args.threads} is out of range: allowed 1..{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(args.threads)
    from rotdisp.dem.simulate import simulate

    simulate(params, args.output, resume=args.resume, checkpoint_interval=args.checkpoint_interval,
             progress=not args.no_progress)
    return 0
