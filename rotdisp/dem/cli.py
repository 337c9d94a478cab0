"""``rotdisp dem``: run the soft-sphere DEM of the drum and write its trajectory file.

The model options are the fields of :class:`~rotdisp.dem.params.DEMParams` (unit, range,
help and the Table 1 default declared there once); the run options those of
:class:`RunOptions`. Exit status: 0 done, 2 bad input (nothing written), 75 (EX_TEMPFAIL)
stopped at a checkpoint by ``--max-wall``, 1 a file could not be written during the run or memory
ran out (what was done is kept; the message says how to go on, --resume only where a checkpoint
is), 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass

from rotdisp.validation import check_fields, from_args, param, shown

#: exit status of a run stopped by --max-wall at a checkpoint (sysexits.h EX_TEMPFAIL: try again)
EX_TEMPFAIL = 75


@dataclass(frozen=True)
class RunOptions:
    """How a run is carried out (not the physics: results do not depend on these)."""

    checkpoint_interval: float = param(
        10.0, help="simulated time between checkpoints (<output>.ckpt.npz)", unit="s", lo=0.0, lo_open=True
    )
    threads: int | None = param(
        None, help="numba threads, at most the cores numba sees", kind=int, lo=1, nullable=True, none_text="all cores"
    )
    max_wall: float | None = param(
        None,
        help="wall time limit: checkpoint and exit with status 75 when the next "
        "block of steps would pass it, counted from the start of the process",
        unit="s",
        lo=0.0,
        lo_open=True,
        nullable=True,
        none_text="no limit",
    )

    def __post_init__(self) -> None:
        check_fields(self)


def add_parser(sub) -> None:
    """Register ``rotdisp dem`` on the sub-parsers ``sub`` (:func:`rotdisp.cli.build_parser`)."""
    from rotdisp.dem.params import DEMParams  # light module (no numba kernels)
    from rotdisp.validation import add_command, add_options

    p = add_command(
        sub,
        "dem",
        DEMParams,
        help="soft-sphere DEM of the rotating cylinder (paper Section 3)",
        description="Soft-sphere DEM of the inclined rotating cylinder (paper Section 3, Table 1 defaults): "
        "insertion, settling, warm-up, then x, y, unwrapped z [m] of every particle every dt-out written to a "
        "chunked NetCDF trajectory. z is along the axis, downhill positive; x horizontal; gravity "
        "(0, -g cos beta, g sin beta); the cylinder turns about +z. Numbers may be written as fractions (1/12). "
        "Exit status: 0 done, 2 bad input, 75 stopped by --max-wall (continue with --resume or --auto-resume), "
        "1 a file could not be written or memory ran out (the last checkpoint is kept; the message says how to go on).",
        output="output NetCDF trajectory (written atomically; its directory must exist); the run keeps "
        "<output>.ckpt.npz and <output>.parts/ until it is complete",
    )
    add_options(p, RunOptions)
    start = p.add_mutually_exclusive_group()
    start.add_argument(
        "--resume", action="store_true", help="continue from the checkpoint of --output (same parameters required)"
    )
    start.add_argument(
        "--auto-resume",
        action="store_true",
        help="continue from the checkpoint of --output if there is one with the same parameters, "
        "else start afresh (for workflows that retry a job)",
    )
    start.add_argument(
        "--overwrite",
        action="store_true",
        help="start afresh: discard the checkpoint and parts of an unfinished run of --output, "
        "and replace a finished --output (atomically, once the new run is complete)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")
    p.set_defaults(func=run)


def process_start() -> float:
    """When this process started, on the ``time.monotonic`` clock (Linux: /proc/self/stat, so that
    --max-wall counts Python's start-up and imports too, as a scheduler does); elsewhere: now."""
    now = time.monotonic()
    try:
        with open("/proc/self/stat") as fh:
            start_ticks = int(fh.read().rsplit(")", 1)[1].split()[19])  # field 22, starttime
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return now
    return now - age if 0.0 <= age else now


def run(args: argparse.Namespace) -> int:
    """Run ``rotdisp dem`` with the parsed ``args``; returns the exit status."""
    from rotdisp.dem.params import DEMParams

    wall_start = process_start()
    params, opts = from_args(DEMParams, args), from_args(RunOptions, args)
    import numba

    if opts.threads is not None:
        if opts.threads > numba.config.NUMBA_NUM_THREADS:
            raise ValueError(
                f"threads = {shown(opts.threads)} is out of range: allowed an integer in "
                f"[1, {numba.config.NUMBA_NUM_THREADS}] (the cores numba sees)"
            )
        numba.set_num_threads(opts.threads)
    from rotdisp.dem.simulate import Stopped, Unfinished, how_to_go_on, simulate
    from rotdisp.io import out_of_memory

    try:
        result = simulate(
            params,
            args.output,
            resume=args.resume,
            auto_resume=args.auto_resume,
            overwrite=args.overwrite,
            checkpoint_interval=opts.checkpoint_interval,
            progress=not args.no_progress,
            max_wall=opts.max_wall,
            wall_start=wall_start,
        )
    except Unfinished as err:
        print(f"rotdisp dem: error: {err}", file=sys.stderr)
        return 1
    except MemoryError as err:
        print(f"rotdisp dem: error: {out_of_memory(err)}; {how_to_go_on(args.output)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"rotdisp dem: interrupted; {how_to_go_on(args.output)}", file=sys.stderr)
        return 130
    if isinstance(result, Stopped):
        print(
            f"rotdisp dem: stopped before --max-wall {opts.max_wall:g} s, after {result.wall:.1f} s: checkpointed at "
            f"simulated time t = {result.time:.6g} s since the rotation started (step {result.step} of "
            f"{result.total_steps}); {how_to_go_on(args.output)}",
            file=sys.stderr,
        )
        return EX_TEMPFAIL
    return 0
