"""``rotdisp mc``: run the Monte Carlo model and write RMSD(t) to a NetCDF file."""
from __future__ import annotations

import argparse
from fractions import Fraction


def number(text: str) -> float:
    """A float, also written as a fraction (``1/12``)."""
    try:
        return float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def add_parser(sub) -> None:
    p = sub.add_parser(
        "mc", help="event-driven Monte Carlo model (paper Section 2)",
        description="Event-driven Monte Carlo model of avalanching in rolling mode (paper Section 2). "
        "Writes rmsd [m^2] and mean_dz [m] with their sampling standard errors on the time grid "
        "t = 0, dt_out, ..., t_end [s] to a NetCDF file. Defaults are the paper's conditions.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--fill", type=number, required=True, help="fraction of the cross-section filled, (0, 0.5] [1]")
    p.add_argument("--beta", type=number, default=7.5, help="inclination of the cylinder axis [degree]")
    p.add_argument("--gamma", type=number, default=28.0, help="dynamic angle of repose, > beta [degree]")
    p.add_argument("--mixing", choices=("perfect", "none"), default="perfect",
                   help="avalanche mixing: perfect (w2 drawn from Eq. 9) or none (w2 = w1)")
    p.add_argument("--sigma", type=number, default=0.0,
                   help="collisional dispersion: std of the extra axial step per unit (w1 + w2); paper 0.055 [1]")
    p.add_argument("--particles", type=int, default=100_000, help="number of particles N [1]")
    p.add_argument("--seed", type=int, default=1, help="random seed (same seed, same numbers) [1]")
    p.add_argument("--t-end", type=number, default=120.0, help="last output time [s]")
    p.add_argument("--dt-out", type=number, default=0.12, help="output interval [s]")
    p.add_argument("--radius", type=number, default=0.05, help="cylinder radius R [m]")
    p.add_argument("--rps", type=number, default=1.0 / 12.0, help="rotation speed n, e.g. 1/12 [rev/s]")
    p.add_argument("-o", "--output", required=True, help="output NetCDF file (written atomically)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotdisp.io import write_netcdf
    from rotdisp.montecarlo import simulate

    ds = simulate(args.fill, args.beta, args.gamma, args.mixing, args.sigma, args.particles, args.seed,
                  args.t_end, args.dt_out, radius=args.radius, rps=args.rps)
    write_netcdf(ds, args.output)
    return 0
