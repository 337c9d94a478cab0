"""Command line interface: ``rotdisp <command> [options]`` (also ``python -m rotdisp``).

Each command lives in its own module, which exposes ``add_parser(subparsers)``
registering the sub-command and setting ``func`` (called with the parsed
arguments, returns an exit status). Heavy imports (numba kernels) happen inside
``func`` so that ``--help`` is instant.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import rotdisp

#: modules that contribute a sub-command, in the order ``--help`` lists them
COMMAND_MODULES = ("rotdisp.montecarlo.cli", "rotdisp.dem.cli", "rotdisp.dem.analysis_cli", "rotdisp.cube.query")


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = argparse.ArgumentParser(
        prog="rotdisp",
        description="Axial dispersion in inclined rotating cylinders (rolling mode): "
        "Monte Carlo model, DEM and result queries. SI units unless an option says otherwise.",
    )
    parser.add_argument("--version", action="version", version=f"rotdisp {rotdisp.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as err:  # bad input: one clear line, no traceback
        print(f"rotdisp {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
