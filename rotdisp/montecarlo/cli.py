"""``rotdisp mc``: run the Monte Carlo model and write RMSD(t) to a NetCDF file.

The options are the fields of :class:`~rotdisp.montecarlo.params.MonteCarloParams` (unit,
range and help declared there once); :data:`DEFAULTS` are the paper's conditions.
"""

from __future__ import annotations

import argparse

#: defaults of the command line (the paper's conditions); the dataclass itself requires them
DEFAULTS = dict(beta=7.5, gamma=28.0, mixing="perfect", sigma=0.0, particles=100_000, seed=1, t_end=120.0, dt_out=0.12)


def add_parser(sub) -> None:
    """Register ``rotdisp mc`` on the sub-parsers ``sub`` (:func:`rotdisp.cli.build_parser`)."""
    from rotdisp.montecarlo.params import MonteCarloParams
    from rotdisp.validation import add_command

    p = add_command(
        sub,
        "mc",
        MonteCarloParams,
        defaults=DEFAULTS,
        help="event-driven Monte Carlo model (paper Section 2)",
        description="Event-driven Monte Carlo model of avalanching in rolling mode (paper Section 2). "
        "Writes rmsd [m^2] and mean_dz [m] with their sampling standard errors on the time grid "
        "t = 0, dt_out, ..., t_end [s] to a NetCDF file. Defaults are the paper's conditions. "
        "Numbers may be written as fractions (1/12).",
        output="output NetCDF file (written atomically; its directory must exist)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``rotdisp mc`` with the parsed ``args``; returns the exit status."""
    from dataclasses import asdict

    from rotdisp.io import check_output, remove_temporary_files, write_netcdf
    from rotdisp.montecarlo import MonteCarloParams, simulate
    from rotdisp.validation import from_args

    p = from_args(MonteCarloParams, args)
    output = check_output(args.output)
    remove_temporary_files(output)
    ds = simulate(**asdict(p))
    write_netcdf(ds, output)
    return 0
