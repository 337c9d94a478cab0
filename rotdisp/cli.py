"""Command line interface: ``rotdisp <command> [options]`` (also ``python -m rotdisp``).

Each command lives in its own module, which exposes ``add_parser(subparsers)``
registering the sub-command and setting ``func`` (called with the parsed
arguments, returns an exit status). Heavy imports (numba kernels) happen inside
``func`` where the module allows it.

Exit status: 0 done; 2 bad input (one line naming the parameter or file, its value and
what is allowed; nothing written); 75 (EX_TEMPFAIL) ``rotdisp dem --max-wall`` stopped at a
checkpoint; 130 interrupted; 1 a failure during the work, with what was kept and how to go
on. Tracebacks only for bugs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Callable, Sequence

import rotdisp
from rotdisp.io import JobLog, WriteFailed, out_of_memory
from rotdisp.validation import clip_quoted

#: modules that contribute a sub-command, in the order ``--help`` lists them
COMMAND_MODULES = (
    "rotdisp.montecarlo.cli",
    "rotdisp.montecarlo.kiln_cli",
    "rotdisp.dem.cli",
    "rotdisp.dem.analysis_cli",
    "rotdisp.cube.query",
)
#: exit status of bad input (argparse's own)
EXIT_USAGE = 2
#: exit status of a failure during the work (a file that could not be written, memory)
EXIT_FAILURE = 1
#: exit status after an interrupt (128 + SIGINT)
EXIT_INTERRUPTED = 130


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2); sub-commands get the same class."""

    def error(self, message: str):
        """Print ``message`` as one line and exit with status :data:`EXIT_USAGE` (no usage block)."""
        self.exit(EXIT_USAGE, f"{self.prog}: error: {clip_quoted(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``rotdisp`` parser with every sub-command of :data:`COMMAND_MODULES` (also the docs' command-line page)."""
    parser = Parser(
        prog="rotdisp",
        description="Axial dispersion in inclined rotating cylinders (rolling mode): "
        "Monte Carlo model, DEM and result queries. SI units unless an option says otherwise.",
    )
    parser.add_argument("--version", action="version", version=f"rotdisp {rotdisp.__version__}")
    parser.add_argument(
        "--log",
        metavar="FILE",
        help="write the command's output and messages to FILE (a workflow job's log); a line the disk "
        "refuses (a full disk) goes to stderr instead, so the one line saying so is never lost",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``rotdisp`` with ``argv`` (default: ``sys.argv[1:]``); returns the exit status (module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.log is not None:
        sys.stdout = sys.stderr = JobLog(args.log, fallback=sys.__stderr__)
    return run_reported(f"rotdisp {args.command}", lambda: args.func(args))


def run_reported(prog: str, work: Callable[[], int | None]) -> int:
    """``work()``'s exit status, with the commands' one-line errors on stderr, each starting ``prog``:
    bad input (``ValueError``) 2, a full disk or a quota (:class:`~rotdisp.io.WriteFailed`) and
    too little memory 1, an interrupt 130; a traceback only for a bug."""
    try:
        status = int(work() or 0)
        sys.stdout.flush()
        return status
    except ValueError as err:  # bad input: one clear line, no traceback
        print(f"{prog}: error: {clip_quoted(str(err))}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except WriteFailed as err:  # a full disk, a quota: one line naming the file; the old file is kept
        print(f"{prog}: error: {err}", file=sys.stderr)
        return EXIT_FAILURE
    except MemoryError as err:
        print(f"{prog}: error: {out_of_memory(err)}", file=sys.stderr)
        return EXIT_FAILURE
    except BrokenPipeError:  # the reader of stdout went away (``| head``): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def run_job(log: str | os.PathLike, prog: str, work: Callable[[], object]) -> None:
    """The body of a workflow job's script: its messages into the job's ``log`` (a
    :class:`~rotdisp.io.JobLog`: a line a full disk refuses goes to the job's stderr, which Snakemake
    shows), ``work()`` run as the commands run (:func:`run_reported`), the process ended with
    ``work``'s status where that is not 0."""
    sys.stderr = JobLog(log, fallback=sys.__stderr__)
    status = run_reported(prog, work)
    if status:
        raise SystemExit(status)


if __name__ == "__main__":
    raise SystemExit(main())
