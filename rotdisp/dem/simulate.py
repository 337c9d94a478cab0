"""A complete DEM run of the drum: bed construction, settling, warm-up, recorded rotation.

Phases (times from :class:`~rotdisp.dem.params.DEMParams`, all multiples of dt):

1. insertion of N spheres at random without overlap (:func:`~rotdisp.dem.insert.insert_bed`);
2. settling under gravity for ``settle`` s with the cylinder at rest;
3. rotation at n rev/s; t = 0 is the start of the rotation; frames are recorded at
   t = warmup, warmup + dt_out, ..., warmup + duration (so ``duration/dt_out + 1`` frames).

Checkpoints every ``checkpoint_interval`` s of simulated time (and the frames recorded
since, see :mod:`~rotdisp.dem.output`), and once more at the end, before the trajectory is
assembled. How a run starts, all decided before any work:

- fresh: refused if ``<output>.ckpt.npz`` or ``<output>.parts/`` of an unfinished run exist,
  unless ``overwrite`` (they are deleted only once the new bed has been built);
- in every mode, a finished ``output`` without a checkpoint is refused unless ``overwrite``
  (hours of a finished run are not redone and replaced by a repeated command; with
  ``overwrite`` it is replaced atomically when the new run is complete);
- ``resume``: continue from the checkpoint, which must be readable, consistent, written with
  the same parameters, with every part it refers to present and readable; the result is the
  same file as an uninterrupted run's;
- ``auto_resume``: as ``resume`` if a checkpoint exists; fresh if there is none or it was
  written with other parameters: then that checkpoint and its parts are not deleted but kept
  aside under the names of the output ``<stem>.kept<k><suffix>`` (:func:`keep_aside`, one line
  says where), so that ``resume`` with their parameters and that output continues them.

The run loop (``_run_loop``) steps in blocks and runs its actions at each block's end:
recording a frame (:class:`Recorder`) and checkpointing (:class:`Checkpointer`), each on a
:class:`Periodic` trigger (HOOMD style); blocks end where a trigger fires and every
``BLOCK_STEPS`` steps. It stops when every frame is recorded, or at ``max_wall``
(:class:`WallLimit`), or after ``stop_after`` steps. The bed figures' running sums are a
named record, :class:`~rotdisp.dem.checkpoint.BedSums`, saved in the checkpoint.

``max_wall`` [s]: checkpoint and return :class:`Stopped` when the next block of steps (plus
a checkpoint write) would pass that many wall seconds since ``wall_start``. If the trajectory
cannot be written at the end, :class:`Unfinished` is raised and the final checkpoint and
parts stay, so that ``resume`` writes it without stepping again; a checkpoint write that fails
keeps the previous checkpoint, and the message advises ``--resume`` only when there is one
(:func:`how_to_go_on`). A run that needs more memory than the process may use is refused before
any work (:func:`check_memory`). Temporary files that killed
runs left for this output are removed once the checks have passed. The bed figures
``fill_measured``, ``surface_angle`` and ``repose_angle``
(:func:`~rotdisp.dem.observables.bed_figures`) are averaged over the recorded frames and
stored as attributes with t_col and restitution.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rotdisp import io
from rotdisp.dem import checkpoint as ckpt
from rotdisp.dem.checkpoint import BedSums
from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance
from rotdisp.dem.insert import insert_bed
from rotdisp.dem.observables import bed_figures, kinetic_energy
from rotdisp.dem.output import FrameBuffer, assemble, check_parts, parts_dir, remove_part_temporaries, remove_parts
from rotdisp.dem.params import MAX_STEPS, RECORD_VALUES, DEMParams, collision_time, restitution, run_memory_bytes
from rotdisp.dem.state import DEMState, make_state
from rotdisp.io import check_output, provenance, remove_temporary_files
from rotdisp.validation import check_range

#: steps per call into the compiled loop between progress updates
BLOCK_STEPS = 2000
#: seconds between progress lines when stderr is not a terminal
LOG_INTERVAL = 5.0
#: bin edge for the bed figures, as the paper's Fig. 7 bins [m]
FIGURE_BIN = 4.0e-3
#: max_wall: the next block is predicted to take this many times the slowest step so far
WALL_SAFETY = 1.5
#: max_wall: write speed assumed for a checkpoint until one has been timed [bytes/s] (a slow disk)
ASSUMED_WRITE_RATE = 50e6


class Stopped(NamedTuple):
    """A run that checkpointed and stopped before its end (``max_wall``)."""

    checkpoint: Path  #: the checkpoint to resume from
    step: int  #: steps done [1]
    total_steps: int  #: steps of the whole run [1]
    time: float  #: simulated time since the rotation started [s]
    wall: float  #: wall seconds since ``wall_start`` [s]


class Unfinished(RuntimeError):
    """The run could not write a file; what it had done is kept on disk (the message says what and how
    to go on: run again with ``resume``)."""


class Schedule:
    """Step numbers of a run: phases, frames and checkpoints (all integers, from ``p``)."""

    def __init__(self, p: DEMParams, checkpoint_interval: float) -> None:
        self.dt = p.dt
        self.n_settle = int(round(p.settle / p.dt))
        self.n_warm = int(round(p.warmup / p.dt))
        self.n_out = int(round(p.dt_out / p.dt))
        self.n_frames = int(round(p.duration / p.dt_out)) + 1
        self.ckpt_steps = max(1, int(round(checkpoint_interval / p.dt)))
        self.last = self.frame_step(self.n_frames - 1)

    def frame_step(self, k: int) -> int:
        """Step count at which frame k is recorded."""
        return self.n_settle + self.n_warm + k * self.n_out

    def frame_time(self, k: int) -> float:
        """Time of frame k [s], computed as the run records it."""
        return (self.frame_step(k) - self.n_settle) * self.dt

    def frames_by(self, step: int) -> int:
        """Frames recorded once the run has reached ``step`` (the frame at ``step`` included)."""
        first = self.frame_step(0)
        return 0 if step < first else min(self.n_frames, (step - first) // self.n_out + 1)


class Progress:
    """tqdm bar on a terminal; elsewhere one plain line every LOG_INTERVAL s (quiet logs)."""

    def __init__(
        self, total_steps: int, done_steps: int, n: int, dt: float, t_rot: int, t_rec: int, enabled: bool = True
    ):
        self.total, self.n, self.dt, self.t_rot, self.t_rec = total_steps, n, dt, t_rot, t_rec
        self.start_steps, self.t0 = done_steps, time.perf_counter()
        self.last_log = self.t0
        self.enabled = enabled
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(
                total=total_steps, initial=done_steps, unit="step", unit_scale=True, dynamic_ncols=True, file=sys.stderr
            )

    def rate(self, steps: int) -> float:
        """Particle-steps per wall second since this object was made."""
        el = time.perf_counter() - self.t0
        return self.n * (steps - self.start_steps) / el if el > 0 else 0.0

    def update(self, steps: int) -> None:
        """Report progress at ``steps`` steps: the bar on a terminal, else a log line every few seconds."""
        if not self.enabled:
            return
        t_sim = (steps - self.t_rot) * self.dt
        phase = "settling" if steps < self.t_rot else "warm-up" if steps < self.t_rec else "recording"
        rate = self.rate(steps)
        if self.bar is not None:
            self.bar.update(steps - self.bar.n)
            self.bar.set_postfix_str(f"{phase}, t={t_sim:.3f} s, {rate:.3g} particle-steps/s", refresh=False)
            return
        now = time.perf_counter()
        if now - self.last_log >= LOG_INTERVAL or steps >= self.total:
            self.last_log = now
            left = (self.total - steps) * self.n / rate if rate > 0 else float("nan")
            print(
                f"rotdisp dem: step {steps}/{self.total} ({100.0 * steps / max(self.total, 1):.1f} %), {phase}, "
                f"t = {t_sim:.3f} s, {rate:.3g} particle-steps/s, ETA {left:.0f} s",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        """Close the progress bar, if any."""
        if self.bar is not None:
            self.bar.close()


def _param_diff(a: dict, b: dict) -> list[str]:
    """Parameters that differ between the JSON ``a`` (a checkpoint's) and ``b``; a field that ``a``
    lacks (written before the field existed) counts as its default."""
    defaults = {f.name: f.default for f in fields(DEMParams)}
    a = {**{k: v for k, v in defaults.items() if k not in a}, **a}
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


# ---------------------------------------------------------------- where a run starts
def how_to_go_on(output: str | os.PathLike) -> str:
    """What to do after a run of ``output`` stopped early: resume if it left a checkpoint, else start again
    (never advise a ``--resume`` that cannot work)."""
    cpath = ckpt.checkpoint_path(output)
    if cpath.is_file():
        return (
            f"its checkpoint {str(cpath)!r} and parts are kept: run the same command with --resume (or "
            "--auto-resume) to continue"
        )
    if parts_dir(output).exists():
        return (
            f"it wrote no checkpoint to continue from: run the same command with --overwrite to discard "
            f"{str(parts_dir(output))!r} and start again"
        )
    return "it wrote no checkpoint to continue from: run the same command again to start afresh"


def kept_aside_name(output: Path) -> Path:
    """The first free ``<stem>.kept<k><suffix>`` beside ``output`` (k = 1, 2, ...): neither its
    checkpoint nor its parts exist."""
    k = 1
    while True:
        aside = output.with_name(f"{output.stem}.kept{k}{output.suffix}")
        if not (ckpt.checkpoint_path(aside).exists() or parts_dir(aside).exists() or aside.exists()):
            return aside
        k += 1


def keep_aside(output: Path, diff: list[str]) -> Path:
    """Rename the checkpoint and parts of ``output`` (written with other parameters) to those of
    :func:`kept_aside_name`, where ``--resume`` with their parameters continues them; one line says where."""
    aside = kept_aside_name(output)
    try:  # the parts first: a kill between the two renames leaves the checkpoint where a rerun finds it
        if parts_dir(output).exists():
            os.rename(parts_dir(output), parts_dir(aside))
        os.rename(ckpt.checkpoint_path(output), ckpt.checkpoint_path(aside))
    except OSError as err:
        raise ValueError(
            f"output = {str(output)!r}: its checkpoint of other parameters ({', '.join(diff)}) could "
            f"not be kept aside as {str(aside)!r} ({err.strerror}); move it yourself, or add "
            "--overwrite to discard it"
        ) from None
    print(
        f"rotdisp dem: the checkpoint of {str(output)!r} was written with other parameters ({', '.join(diff)}): "
        f"kept aside as {str(ckpt.checkpoint_path(aside))!r} (continue it with its parameters, -o {str(aside)!r} "
        "and --resume); starting afresh",
        file=sys.stderr,
        flush=True,
    )
    return aside


class Start(NamedTuple):
    """How a run starts (module docstring): from a checked checkpoint, or afresh."""

    state: DEMState | None  #: the checkpoint's state; None: afresh
    frames: int = 0  #: frames on disk [1]
    sums: BedSums = BedSums()  #: running sums of the bed figures
    aside: list[str] | None = None  #: afresh over a checkpoint of other parameters (these): keep it aside


def _from_checkpoint(p: DEMParams, sched: Schedule, output: Path, cpath: Path, pjson: dict, strict: bool) -> Start:
    """The checkpoint ``cpath`` after every check; afresh (its other parameters in ``aside``) if its
    parameters differ and not ``strict``. ``ValueError`` for anything else wrong."""
    hint = "fix or remove it, or add --overwrite to start the run again"
    try:
        state, meta = ckpt.load(cpath)
    except ValueError as err:
        raise ValueError(f"resume: {err}; {hint}") from None
    diff = _param_diff(meta["params"], pjson)
    if diff:
        if strict:
            raise ValueError(
                f"resume: checkpoint {str(cpath)!r} was written with other parameters "
                f"({', '.join(diff)}): give the same ones, or add --overwrite to start afresh"
            )
        return Start(None, aside=diff)
    frames = meta["frames"]
    if state.n != p.particle_number() or state.step > sched.last or frames != sched.frames_by(state.step):
        raise ValueError(
            f"resume: checkpoint {str(cpath)!r} is inconsistent with its parameters ({state.n} "
            f"particles, step {state.step}, {frames} frames); {hint}"
        )
    try:
        check_parts(output, frames, state.n, sched.frame_time, RECORD_VALUES[p.record])
    except ValueError as err:
        raise ValueError(f"resume: {err}; {hint}") from None
    return Start(state, frames, meta["figures"])


def _start(
    p: DEMParams, sched: Schedule, output: Path, pjson: dict, resume: bool, auto_resume: bool, overwrite: bool
) -> Start:
    """Where the run starts, decided before any work (see the module docstring)."""
    cpath, pdir = ckpt.checkpoint_path(output), parts_dir(output)
    if cpath.is_dir() or (pdir.exists() and not pdir.is_dir()):
        raise ValueError(f"output = {str(output)!r}: {str(cpath)!r} is a directory or {str(pdir)!r} is not one")
    if output.exists() and not cpath.exists() and not overwrite:
        raise ValueError(
            f"output = {str(output)!r} exists (a finished run's trajectory): remove it, or add "
            "--overwrite to replace it once the new run is complete"
        )
    if resume or (auto_resume and cpath.exists()):
        if not cpath.is_file():
            raise ValueError(
                f"resume: no checkpoint {str(cpath)!r} for output {str(output)!r}"
                + (
                    f" ({str(pdir)!r} holds parts of a run that wrote none: add --overwrite to start again)"
                    if pdir.exists()
                    else ""
                )
            )
        return _from_checkpoint(p, sched, output, cpath, pjson, strict=resume)
    if cpath.exists() and not overwrite:
        raise ValueError(
            f"output = {str(output)!r} has {str(cpath)!r} of an unfinished run: add --resume to "
            "continue it or --overwrite to discard it"
        )
    if pdir.exists() and not (overwrite or auto_resume):  # parts without a checkpoint: nothing to resume
        raise ValueError(
            f"output = {str(output)!r} has {str(pdir)!r} of an unfinished run that wrote no "
            "checkpoint: add --overwrite to discard it and start again"
        )
    return Start(None)


# ---------------------------------------------------------------- the backends
#: the engines a run can step with: the CPU engine (numba, threads) and the GPU (numba-cuda, rotdisp.dem.gpu)
BACKENDS = ("cpu", "cuda")


class Stepper:
    """One drum's stepping, whatever the backend: its step count, ``advance(n)``, and its host state as a
    frame needs it (positions, velocities, images: :meth:`frame`) or complete (a checkpoint: :meth:`host`).
    This one is the CPU engine (:func:`~rotdisp.dem.engine.advance`) on the host state itself."""

    def __init__(self, state: DEMState, drum) -> None:
        self.state, self.drum = state, drum

    @property
    def step(self) -> int:
        """Steps taken since t = 0."""
        return self.state.step

    def advance(self, nsteps: int) -> None:
        """Advance by ``nsteps`` steps."""
        advance(self.state, self.drum, nsteps)

    def frame(self) -> DEMState:
        """The host state with current positions, velocities and images."""
        return self.state

    def host(self) -> DEMState:
        """The complete current host state."""
        return self.state


def check_backend(backend: str) -> None:
    """``ValueError`` (one line naming the option) if ``backend`` is unknown or cannot run here."""
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "cuda":
        from rotdisp.dem.gpu import unavailable

        why = unavailable()
        if why:
            raise ValueError(f"backend = 'cuda' cannot run here: {why}; use --backend cpu")


def stepper(state: DEMState, drum, backend: str) -> Stepper:
    """The :class:`Stepper` of one drum on ``backend`` (the cuda one: a batch of one drum)."""
    if backend == "cuda":
        from rotdisp.dem.gpu import CudaBatch, CudaStepper

        return CudaStepper(CudaBatch([state], [drum]), 0)
    return Stepper(state, drum)


# ---------------------------------------------------------------- the run loop and its actions
class Periodic(NamedTuple):
    """A trigger (HOOMD's ``trigger.Periodic``): fires at steps ``phase + k period``, k = 0, 1, ...,
    up to ``last`` (inclusive)."""

    period: int
    phase: int = 0
    last: int = MAX_STEPS

    def __call__(self, step: int) -> bool:
        return self.phase <= step <= self.last and (step - self.phase) % self.period == 0

    def next(self, step: int) -> int:
        """The first step after ``step`` at which it fires (``MAX_STEPS`` + 1 if none)."""
        k = 0 if step < self.phase else (step - self.phase) // self.period + 1
        nxt = self.phase + k * self.period
        return nxt if nxt <= self.last else MAX_STEPS + 1


class Recorder:
    """The frame action: buffers x, y, unwrapped z (and vx, vy, vz with ``record`` velocities) by particle
    identity and adds the frame's bed figures
    to the running sums, at the trigger's steps it has not recorded yet (a resumed run has)."""

    def __init__(self, p: DEMParams, sched: Schedule, buffer: FrameBuffer, sums: BedSums) -> None:
        self.p, self.sched, self.buffer, self.sums = p, sched, buffer, sums
        self.trigger = Periodic(sched.n_out, sched.frame_step(0), sched.last)
        self.recorded = buffer.n_written  #: frames recorded [1]

    @property
    def complete(self) -> bool:
        """Whether every frame of the schedule has been recorded."""
        return self.recorded == self.sched.n_frames

    def __call__(self, run: Stepper) -> None:
        if self.complete or run.step != self.sched.frame_step(self.recorded):
            return
        p = self.p
        state = run.frame()
        zu = state.by_id(state.z_unwrapped(p.length))
        velocity = () if p.record == "positions" else tuple(state.by_id(state.vel[:, k]) for k in range(3))
        self.buffer.add(
            self.sched.frame_time(self.recorded),
            state.by_id(state.pos[:, 0]),
            state.by_id(state.pos[:, 1]),
            zu,
            *velocity,
        )
        self.sums = self.sums.add(
            *bed_figures(state.pos[:, 0], state.pos[:, 1], state.n, p.radius, p.length, p.beta, FIGURE_BIN)
        )
        self.recorded += 1


class Checkpointer:
    """The checkpoint action: the buffered frames as a part, then the state and bookkeeping (atomic),
    at its trigger's steps and on demand; it times itself for ``max_wall``."""

    def __init__(
        self,
        path: Path,
        pjson: dict,
        recorder: Recorder,
        trigger: Periodic,
        state: DEMState,
        clock: Callable[[], float],
    ) -> None:
        self.path, self.pjson, self.recorder, self.trigger, self.clock = path, pjson, recorder, trigger, clock
        self.last = state.step  #: step of the checkpoint on disk (or of the start)
        self.cost = sum(a.nbytes for a in state.arrays().values()) / ASSUMED_WRITE_RATE  #: seconds per write

    def pending(self, run: Stepper) -> bool:
        """The state has moved on since the last checkpoint."""
        return run.step != self.last

    def __call__(self, run: Stepper) -> None:
        if self.trigger(run.step) and self.pending(run):
            self.save(run.host())

    def save(self, state: DEMState) -> None:
        """Write the checkpoint of ``state`` (frames flushed first); a failed write keeps the previous one."""
        t0 = self.clock()
        try:
            frames = self.recorder.buffer.flush()
            ckpt.save(self.path, state, {"params": self.pjson, "frames": frames, "figures": self.recorder.sums})
        except OSError as err:
            reason = " ".join(str(err).split())[:300]
            raise Unfinished(
                f"writing the checkpoint failed ({reason}); {how_to_go_on(self.recorder.buffer.output)}"
            ) from err
        self.cost = self.clock() - t0
        self.last = state.step


class WallLimit:
    """``max_wall``: stop before the next block of steps (plus a checkpoint write) would pass it."""

    def __init__(self, max_wall: float, t_begin: float, clock: Callable[[], float]) -> None:
        self.max_wall, self.t_begin, self.clock = max_wall, t_begin, clock
        self.per_step = 0.0  #: slowest wall seconds per step seen in this call

    def observe(self, steps: int, seconds: float) -> None:
        """Record that ``steps`` steps took ``seconds`` [s] of wall time."""
        self.per_step = max(self.per_step, seconds / max(steps, 1))

    def reached(self, steps: int, checkpoint_cost: float) -> bool:
        """Whether ``steps`` more steps and a checkpoint write [s] would pass ``max_wall``."""
        need = WALL_SAFETY * self.per_step * steps + checkpoint_cost
        return self.clock() - self.t_begin + need > self.max_wall


@dataclass(frozen=True)
class RunControl:
    """How a run starts, checkpoints, shows its progress and stops: the run keywords of :func:`simulate`
    and :func:`simulate_batch` (not the physics: the results do not depend on them). Bad values are a
    ``ValueError`` naming the field, when the record is made (before any work).

    ``resume``, ``auto_resume``, ``overwrite``: how to start (module docstring; at most one of them).
    ``checkpoint_interval`` [s]: simulated time between checkpoints (> 0). ``progress``: a progress bar
    or progress lines. ``max_wall`` [s]: stop at a checkpoint before that many wall seconds since
    ``wall_start`` (default: the start of the call, on ``clock``) and return :class:`Stopped`.
    ``backend``: one of :data:`BACKENDS` (the same checkpoints and trajectory files; a run may continue
    on the other backend).
    """

    resume: bool = False
    auto_resume: bool = False
    overwrite: bool = False
    checkpoint_interval: float = 10.0
    progress: bool = True
    max_wall: float | None = None
    wall_start: float | None = None
    clock: Callable[[], float] = time.monotonic
    backend: str = "cpu"

    def __post_init__(self) -> None:
        check_range("checkpoint_interval", self.checkpoint_interval, 0.0, lo_open=True, unit="s")
        if self.max_wall is not None:
            check_range("max_wall", self.max_wall, 0.0, lo_open=True, unit="s")
        if self.resume + self.auto_resume + self.overwrite > 1:
            raise ValueError("resume, auto_resume and overwrite exclude one another: give at most one")
        check_backend(self.backend)

    @classmethod
    def of(cls, control: RunControl | None, keywords: dict, **defaults) -> RunControl:
        """``control`` with ``keywords`` (field names) replaced, or, without ``control``, the record of
        ``keywords`` over ``defaults``: how :func:`simulate` and :func:`simulate_batch` take either."""
        if control is None:
            return cls(**{**defaults, **keywords})
        return replace(control, **keywords) if keywords else control

    def wall_limit(self) -> WallLimit | None:
        """The :class:`WallLimit` of ``max_wall`` counted from ``wall_start`` (None: now), or None."""
        if self.max_wall is None:
            return None
        t_begin = self.clock() if self.wall_start is None else self.wall_start
        return WallLimit(self.max_wall, t_begin, self.clock)


def _run_loop(
    run: Stepper,
    sched: Schedule,
    recorder: Recorder,
    saver: Checkpointer,
    bar: Progress,
    stop_after: int | None,
    wall: WallLimit | None,
    clock: Callable[[], float],
) -> bool | Stopped:
    """Step until every frame is recorded (True); or stop as if killed after ``stop_after`` steps (False),
    or at a checkpoint before ``wall``'s limit (:class:`Stopped`). Actions run at every block's end, in
    order: record a frame, checkpoint; blocks end where a trigger fires and every BLOCK_STEPS steps."""
    done = 0  # steps of this call
    while True:
        recorder(run)
        if recorder.complete:
            return True
        saver(run)
        target = min(recorder.trigger.next(run.step), saver.trigger.next(run.step), run.step + BLOCK_STEPS)
        if stop_after is not None:
            if done >= stop_after:
                return False
            target = min(target, run.step + stop_after - done)
        if wall is not None and done > 0 and wall.reached(target - run.step, saver.cost if saver.pending(run) else 0.0):
            if saver.pending(run):
                saver.save(run.host())
            return Stopped(
                saver.path, run.step, sched.last, (run.step - sched.n_settle) * sched.dt, clock() - wall.t_begin
            )
        n0, t0 = run.step, clock()
        run.advance(target - run.step)
        done += run.step - n0
        if wall is not None:
            wall.observe(run.step - n0, clock() - t0)
        bar.update(run.step)


def check_memory(p: DEMParams, checkpoint_interval: float) -> None:
    """``ValueError`` before any work if the run needs more memory than this process may use
    (:func:`~rotdisp.dem.params.run_memory_bytes` against :func:`rotdisp.io.memory_limit`)."""
    limit = io.memory_limit()
    need = run_memory_bytes(p, checkpoint_interval)
    if limit is not None and need > limit[0]:
        if need - run_memory_bytes(p, 0.0) > need / 2:  # mostly the frames buffered between checkpoints
            what = f"checkpoint_interval = {checkpoint_interval:g} s (the frames kept between checkpoints)"
            advice = "lower checkpoint_interval"
        else:
            what = f"n_particles = {p.particle_number()} (radius {p.radius:g} m, length {p.length:g} m)"
            advice = "lower n_particles, fill or the drum's size"
        raise ValueError(
            f"{what} needs about {io.gib(need)} of memory, more than the {io.gib(limit[0])} this process may "
            f"use ({limit[1]}): {advice}"
        )


def simulate(
    p: DEMParams,
    output: str | Path,
    *,
    control: RunControl | None = None,
    stop_after: int | None = None,
    **keywords,
) -> Path | Stopped | None:
    """Run the drum and write the trajectory file ``output``; returns its path.

    ``control``: the :class:`RunControl` (how to start, checkpoint, show progress, stop; ``backend``
    default cpu); its fields may be given as keywords instead (``resume=True``,
    ``checkpoint_interval=...``, ``max_wall=...``, ...), or beside it to replace them. With
    ``max_wall``, returns :class:`Stopped` at a checkpoint before the limit. ``stop_after``: stop, as
    if killed, after this many steps of this call and return None (no checkpoint is written; used by
    tests). Bad input is a ``ValueError`` before any work; :class:`Unfinished` if a file cannot be
    written during the run (what was done is kept).
    """
    ctl = RunControl.of(control, keywords)
    wall, clock = ctl.wall_limit(), ctl.clock
    plan = _plan(p, output, ctl)
    job = _begin(plan, clock)
    run = stepper(job.state, job.drum, ctl.backend)
    sched = plan.sched
    bar = Progress(
        sched.last,
        job.state.step,
        job.state.n,
        p.dt,
        sched.n_settle,
        sched.n_settle + sched.n_warm,
        enabled=ctl.progress,
    )
    try:
        ended = _run_loop(run, sched, job.recorder, job.saver, bar, stop_after, wall, clock)
    finally:
        bar.close()
    if isinstance(ended, Stopped):
        return ended
    if not ended:  # stop_after: as if killed
        return None
    return _finish(job, run, ctl.backend)


class Plan(NamedTuple):
    """Where one run starts, decided and checked before any work (``_plan``)."""

    p: DEMParams
    output: Path
    sched: Schedule
    pjson: dict
    start: Start
    state: DEMState  #: the checkpoint's state or the new bed


def _plan(p: DEMParams, output, ctl: RunControl) -> Plan:
    """Every check of one run and its starting state (the bed built, nothing on disk changed yet)."""
    output = check_output(output)
    sched = Schedule(p, ctl.checkpoint_interval)
    check_memory(p, ctl.checkpoint_interval)
    pjson = json.loads(json.dumps(asdict(p)))
    start = _start(p, sched, output, pjson, ctl.resume, ctl.auto_resume, ctl.overwrite)
    if start.state is None:
        pos, diam = insert_bed(p, np.random.default_rng(p.seed))  # may refuse the bed: before anything is moved
        state = make_state(pos, diam, p.rho)
    else:
        state = start.state
    return Plan(p, output, sched, pjson, start, state)


class Job(NamedTuple):
    """A run under way: its plan's pieces, its drum records and its actions."""

    p: DEMParams
    output: Path
    sched: Schedule
    state: DEMState
    drum: object  #: the :class:`~rotdisp.dem.drum.Drum`
    recorder: Recorder
    saver: Checkpointer


def _begin(plan: Plan, clock: Callable[[], float]) -> Job:
    """Act on a :class:`Plan`: keep aside or remove what a fresh start replaces, say how the run starts,
    and set up its frame buffer, recorder and checkpointer."""
    p, output, sched, start, state = plan.p, plan.output, plan.sched, plan.start, plan.state
    cpath = ckpt.checkpoint_path(output)
    if start.state is None:
        if start.aside is not None:
            keep_aside(output, start.aside)
        print(
            f"rotdisp dem: starting {str(output)!r} afresh: {state.n} particles, {sched.last} steps "
            f"({time.strftime('%Y-%m-%d %H:%M:%S %Z')})",
            file=sys.stderr,
            flush=True,
        )
        cpath.unlink(missing_ok=True)  # --overwrite (an aside checkpoint was moved)
        remove_parts(output)
    else:
        print(
            f"rotdisp dem: continuing from checkpoint {str(cpath)!r} at step {state.step} of {sched.last} "
            f"({start.frames} frames on disk)",
            file=sys.stderr,
            flush=True,
        )
    buffer = FrameBuffer(output, first_frame=start.frames)
    buffer.discard_after(start.frames)
    for path in (output, cpath):
        remove_temporary_files(path)
    remove_part_temporaries(output)
    recorder = Recorder(p, sched, buffer, start.sums)
    saver = Checkpointer(cpath, plan.pjson, recorder, Periodic(sched.ckpt_steps), state, clock)
    return Job(p, output, sched, state, drum_of(p, step_rot=sched.n_settle), recorder, saver)


def _finish(job: Job, run: Stepper, backend: str) -> Path:
    """The final checkpoint (a failed assembly is then finished by a resume without stepping) and the trajectory."""
    state = run.host()
    if job.saver.pending(run):
        job.saver.save(state)
    return _write_trajectory(job.p, job.output, job.sched, state, job.recorder.sums, backend)


def simulate_batch(
    runs: list[tuple[DEMParams, str | Path]], *, control: RunControl | None = None, **keywords
) -> list[Path | Stopped]:
    """Several independent runs ``runs`` (parameters, output) stepped together: on ``backend`` cuda one
    :class:`~rotdisp.dem.gpu.CudaBatch` (one launch per kernel and step for all drums), on cpu one drum
    after another within each block. Each run writes its own checkpoints and trajectory, the same files as
    :func:`simulate` of it on that backend (a drum's results do not depend on the others of its batch).

    ``control`` and ``keywords`` as :func:`simulate`'s (``backend`` default cuda), for every run; every
    run is checked before any work. Returns, per run, its trajectory's path or, stopped by ``max_wall``,
    its :class:`Stopped`.
    """
    ctl = RunControl.of(control, keywords, backend="cuda")
    wall, clock, backend = ctl.wall_limit(), ctl.clock, ctl.backend
    if not runs:
        raise ValueError("runs = [] is out of range: allowed at least one run")
    outputs = [check_output(out).resolve() for _, out in runs]
    for k, out in enumerate(outputs):
        if out in outputs[:k]:
            raise ValueError(f"output = {str(out)!r} is given to more than one run of the batch: give each its own")
    plans = [_plan(p, out, ctl) for p, out in runs]
    jobs = [_begin(plan, clock) for plan in plans]
    if backend == "cuda":
        from rotdisp.dem.gpu import CudaBatch, CudaStepper

        batch = CudaBatch([j.state for j in jobs], [j.drum for j in jobs])
        steppers = [CudaStepper(batch, b) for b in range(len(jobs))]
    else:
        batch, steppers = None, [Stepper(j.state, j.drum) for j in jobs]
    results: list[Path | Stopped | None] = [None] * len(jobs)
    live = list(range(len(jobs)))
    total = sum(j.sched.last for j in jobs)
    # one bar over the drums' summed steps: particle-steps from the mean N, the mean simulated time and phase
    nb = len(jobs)
    bar = Progress(
        total,
        sum(j.state.step for j in jobs),
        sum(j.state.n for j in jobs) / nb,
        jobs[0].p.dt / nb,
        sum(j.sched.n_settle for j in jobs),
        sum(j.sched.n_settle + j.sched.n_warm for j in jobs),
        enabled=ctl.progress,
    )
    done = 0
    try:
        while live:
            for b in list(live):
                jobs[b].recorder(steppers[b])
                if jobs[b].recorder.complete:
                    results[b] = _finish(jobs[b], steppers[b], backend)
                    live.remove(b)
                else:
                    jobs[b].saver(steppers[b])
            if not live:
                break
            n = min(
                min(j.recorder.trigger.next(r.step), j.saver.trigger.next(r.step), r.step + BLOCK_STEPS) - r.step
                for j, r in ((jobs[b], steppers[b]) for b in live)
            )
            if wall is not None and done > 0:
                cost = sum(jobs[b].saver.cost for b in live if jobs[b].saver.pending(steppers[b]))
                if wall.reached(n, cost):
                    for b in live:
                        j, r = jobs[b], steppers[b]
                        if j.saver.pending(r):
                            j.saver.save(r.host())
                        results[b] = Stopped(
                            j.saver.path,
                            r.step,
                            j.sched.last,
                            (r.step - j.sched.n_settle) * j.sched.dt,
                            clock() - wall.t_begin,
                        )
                    return results
            t0 = clock()
            if batch is not None:
                active = np.zeros(len(jobs), bool)
                active[live] = True
                batch.advance(n, active)
            else:
                for b in live:
                    steppers[b].advance(n)
            done += n
            if wall is not None:
                wall.observe(n, clock() - t0)
            bar.update(sum(r.step for r in steppers))
    finally:
        bar.close()
    return results


def _write_trajectory(
    p: DEMParams, output: Path, sched: Schedule, state: DEMState, sums: BedSums, backend: str = "cpu"
) -> Path:
    """Assemble the parts into ``output`` with the run's attributes; then remove checkpoint and parts."""
    cpath = ckpt.checkpoint_path(output)
    attrs = provenance(
        p,
        n_particles=state.n,
        t_col=collision_time(p),
        restitution=restitution(p),
        **sums.means(),
        k_n_pair=p.k_n_pair,
        k_t_pair=p.k_t_pair,
        n_frames=sched.n_frames,
        neighbour_builds=state.n_builds,
        backend=backend,
        kinetic_energy_final=kinetic_energy(state),
        comment="rotdisp DEM (paper Section 3). surface_angle psi and repose_angle gamma (Eq. 3) [degree] and "
        "fill_measured are rough per-frame estimates averaged over the frames (observables.bed_figures); "
        "roughener k is at angle roughener_phase0 + 2 pi k / n_rougheners + 2 pi rps t [rad].",
        wall_model="smooth cylinder, infinite mass, particle's k_n and k_t (pair k/2), same mu, eta_n, eta_t",
        gravity="(0, -g cos(beta), +g sin(beta)) in the (x, y, z) frame; Omega = (0, 0, +2 pi rps)",
    )
    try:
        path = assemble(output, sched.n_frames, state.by_id(state.diameter), attrs, RECORD_VALUES[p.record])
    except Exception as err:  # keep the finished run whatever went wrong
        reason = " ".join(str(err).split())[:300]
        raise Unfinished(
            f"the run is complete but writing {str(output)!r} failed ({type(err).__name__}: {reason}); "
            f"its checkpoint {str(cpath)!r} and parts {str(parts_dir(output))!r} are kept: fix the "
            "cause and run the same command with --resume to write the file"
        ) from err
    cpath.unlink(missing_ok=True)  # first the checkpoint, then the parts it refers to
    remove_parts(output)
    return path
