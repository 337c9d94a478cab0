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

    backend: str = param(
        "cpu",
        help="the engine: cpu (numba, --threads) or cuda (one GPU with numba-cuda, the `gpu` extra; the same "
        "checkpoint and trajectory files, so a run may continue on the other backend)",
        kind=str,
        choices=("cpu", "cuda"),
    )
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
    from rotdisp.validation import add_command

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
    add_run_options(p, RunOptions)
    p.set_defaults(func=run)
    add_batch_parser(sub)


def add_run_options(p: argparse.ArgumentParser, cls, defaults: dict | None = None) -> None:
    """The run options of ``rotdisp dem`` and ``rotdisp dem-batch``: the fields of ``cls`` (with
    ``defaults``), how to start (resume, auto-resume, overwrite) and --no-progress."""
    from rotdisp.validation import add_options

    add_options(p, cls, defaults=defaults)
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


def add_batch_parser(sub) -> None:
    """Register ``rotdisp dem-batch``: several drums, each given as its ``rotdisp dem`` options, run together."""
    p = sub.add_parser(
        "dem-batch",
        help="several DEM drums advanced together on one GPU (batched), each writing its own trajectory",
        description="Several independent DEM runs (sweep points) stepped together: with --backend cuda (the "
        "default) all drums advance in one launch of each kernel per step, so one GPU runs a campaign at full "
        "occupancy; with --backend cpu one after another within each block. Each --run is one drum: its "
        "`rotdisp dem` model options and its -o OUTPUT, quoted as one argument. Each drum writes the same "
        "checkpoint and trajectory files as `rotdisp dem` of its options on that backend would (a drum's "
        "results do not depend on the others of the batch). The run options apply to every drum. Exit status "
        "as `rotdisp dem`'s (75: stopped by --max-wall, every unfinished drum at a checkpoint).",
    )
    p.add_argument(
        "--run",
        action="append",
        required=True,
        metavar="OPTIONS",
        help="one drum: its `rotdisp dem` model options and -o OUTPUT as one quoted argument, e.g. "
        '"--fill 0.5 --seed 3 -o b.nc"; repeat for every drum',
    )
    add_run_options(p, RunOptions, defaults={"backend": "cuda"})
    p.set_defaults(func=run_batch)


class _DrumParser(argparse.ArgumentParser):
    """The parser of one --run: errors as ``ValueError`` (the caller names the --run)."""

    def error(self, message: str):
        raise ValueError(message)


def parse_runs(texts: list[str]) -> list[tuple]:
    """(DEMParams, output) of each ``--run`` text; ``ValueError`` naming the --run and what is wrong."""
    import shlex

    from rotdisp.dem.params import DEMParams
    from rotdisp.validation import add_command, clip_quoted

    holder = _DrumParser(prog="--run", add_help=False)
    drum = add_command(
        holder.add_subparsers(parser_class=_DrumParser),
        "run",
        DEMParams,
        help="",
        description="",
        output="output NetCDF trajectory",
    )
    runs = []
    for k, text in enumerate(texts, 1):
        try:
            ns = drum.parse_args(shlex.split(text))
            runs.append((from_args(DEMParams, ns), ns.output))
        except ValueError as err:
            raise ValueError(f"--run {k} ({clip_quoted(repr(text))}): {err}") from None
    return runs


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
    _prepare(opts)
    from rotdisp.dem.simulate import simulate

    return _reported(
        "rotdisp dem",
        [args.output],
        opts,
        lambda: [simulate(params, args.output, control=run_control(args, opts, wall_start))],
    )


def run_batch(args: argparse.Namespace) -> int:
    """Run ``rotdisp dem-batch`` with the parsed ``args``; returns the exit status."""
    wall_start = process_start()
    opts = from_args(RunOptions, args)
    _prepare(opts)
    runs = parse_runs(args.run)
    from rotdisp.dem.simulate import simulate_batch

    return _reported(
        "rotdisp dem-batch",
        [out for _, out in runs],
        opts,
        lambda: simulate_batch(runs, control=run_control(args, opts, wall_start)),
    )


def run_control(args: argparse.Namespace, opts: RunOptions, wall_start: float):
    """The :class:`~rotdisp.dem.simulate.RunControl` of :func:`~rotdisp.dem.simulate.simulate` and
    :func:`~rotdisp.dem.simulate.simulate_batch` from the parsed run options (``--max-wall`` counted
    from ``wall_start``)."""
    from rotdisp.dem.simulate import RunControl

    return RunControl(
        resume=args.resume,
        auto_resume=args.auto_resume,
        overwrite=args.overwrite,
        checkpoint_interval=opts.checkpoint_interval,
        progress=not args.no_progress,
        max_wall=opts.max_wall,
        wall_start=wall_start,
        backend=opts.backend,
    )


def _prepare(opts: RunOptions) -> None:
    """The backend's and the thread count's one-line errors before any work; set the threads."""
    import numba

    from rotdisp.dem.simulate import check_backend

    check_backend(opts.backend)
    if opts.threads is not None:
        if opts.threads > numba.config.NUMBA_NUM_THREADS:
            raise ValueError(
                f"threads = {shown(opts.threads)} is out of range: allowed an integer in "
                f"[1, {numba.config.NUMBA_NUM_THREADS}] (the cores numba sees)"
            )
        numba.set_num_threads(opts.threads)


def _reported(prog: str, outputs: list, opts: RunOptions, work) -> int:
    """Exit status of ``work()`` (a list of :func:`~rotdisp.dem.simulate.simulate` results, one per output),
    with the module docstring's messages for failures and stops."""
    from rotdisp.dem.simulate import Stopped, Unfinished, how_to_go_on
    from rotdisp.io import out_of_memory

    advice = lambda: "; ".join(how_to_go_on(out) for out in outputs)  # noqa: E731
    try:
        results = work()
    except Unfinished as err:
        print(f"{prog}: error: {err}", file=sys.stderr)
        return 1
    except MemoryError as err:
        print(f"{prog}: error: {out_of_memory(err)}; {advice()}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; {advice()}", file=sys.stderr)
        return 130
    stopped = [(out, r) for out, r in zip(outputs, results) if isinstance(r, Stopped)]
    for out, result in stopped:
        print(
            f"{prog}: stopped before --max-wall {opts.max_wall:g} s, after {result.wall:.1f} s: checkpointed at "
            f"simulated time t = {result.time:.6g} s since the rotation started (step {result.step} of "
            f"{result.total_steps}); {how_to_go_on(out)}",
            file=sys.stderr,
        )
    return EX_TEMPFAIL if stopped else 0
