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
  written with other parameters (a notice says so).

``max_wall`` [s]: checkpoint and return :class:`Stopped` when the next block of steps (plus
a checkpoint write) would pass that many wall seconds since ``wall_start``. If the trajectory
cannot be written at the end, :class:`Unfinished` is raised and the final checkpoint and
parts stay, so that ``resume`` writes it without stepping again. Temporary files that killed
runs left for this output are removed once the checks have passed. The bed figures
``fill_measured``, ``surface_angle`` and ``repose_angle``
(:func:`~rotdisp.dem.observables.bed_figures`) are averaged over the recorded frames and
stored as attributes with t_col and restitution.
"""
from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rotdisp.dem import checkpoint as ckpt
from rotdisp.dem.drum import drum_of
from rotdisp.dem.engine import advance
from rotdisp.dem.insert import insert_bed
from rotdisp.dem.observables import bed_figures, kinetic_energy
from rotdisp.dem.output import FrameBuffer, assemble, check_parts, parts_dir, remove_part_temporaries, remove_parts
from rotdisp.dem.params import DEMParams, collision_time, restitution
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

    def __init__(self, total_steps: int, done_steps: int, n: int, dt: float, t_rot: int, t_rec: int,
                 enabled: bool = True):
        self.total, self.n, self.dt, self.t_rot, self.t_rec = total_steps, n, dt, t_rot, t_rec
        self.start_steps, self.t0 = done_steps, time.perf_counter()
        self.last_log = self.t0
        self.enabled = enabled
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total_steps, initial=done_steps, unit="step", unit_scale=True,
                            dynamic_ncols=True, file=sys.stderr)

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
            print(f"rotdisp dem: step {steps}/{self.total} ({100.0 * steps / max(self.total, 1):.1f} %), {phase}, "
                  f"t = {t_sim:.3f} s, {rate:.3g} particle-steps/s, ETA {left:.0f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Close the progress bar, if any."""
        if self.bar is not None:
            self.bar.close()


def _param_diff(a: dict, b: dict) -> list[str]:
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def _from_checkpoint(p: DEMParams, sched: Schedule, output: Path, cpath: Path, pjson: dict,
                     strict: bool) -> tuple[DEMState, int, list] | None:
    """(state, frames on disk, figure sums) of ``cpath`` after every check; None if its parameters
    differ and not ``strict`` (auto-resume starts afresh). ``ValueError`` for anything else wrong."""
    hint = "fix or remove it, or add --overwrite to start the run again"
    try:
        state, meta = ckpt.load(cpath)
    except ValueError as err:
        raise ValueError(f"resume: {err}; {hint}") from None
    diff = _param_diff(meta["params"], pjson)
    if diff:
        if strict:
            raise ValueError(f"resume: checkpoint {str(cpath)!r} was written with other parameters "
                             f"({', '.join(diff)}): give the same ones, or add --overwrite to start afresh")
        print(f"rotdisp dem: checkpoint {str(cpath)!r} was written with other parameters ({', '.join(diff)}): "
              "starting afresh", file=sys.stderr)
        return None
    frames = meta["frames"]
    if state.n != p.particle_number() or state.step > sched.last or frames != sched.frames_by(state.step):
        raise ValueError(f"resume: checkpoint {str(cpath)!r} is inconsistent with its parameters ({state.n} "
                         f"particles, step {state.step}, {frames} frames); {hint}")
    try:
        check_parts(output, frames, state.n, sched.frame_time)
    except ValueError as err:
        raise ValueError(f"resume: {err}; {hint}") from None
    print(f"rotdisp dem: continuing from checkpoint {str(cpath)!r} at step {state.step} of {sched.last} "
          f"({frames} frames on disk)", file=sys.stderr, flush=True)
    return state, frames, meta["figures"]


def _start(p: DEMParams, sched: Schedule, output: Path, pjson: dict, resume: bool, auto_resume: bool,
           overwrite: bool) -> tuple[DEMState, int, list] | None:
    """Where the run starts: a checked checkpoint, or None for a fresh start (see the module docstring)."""
    cpath, pdir = ckpt.checkpoint_path(output), parts_dir(output)
    if cpath.is_dir() or (pdir.exists() and not pdir.is_dir()):
        raise ValueError(f"output = {str(output)!r}: {str(cpath)!r} is a directory or {str(pdir)!r} is not one")
    if output.exists() and not cpath.exists() and not overwrite:
        raise ValueError(f"output = {str(output)!r} exists (a finished run's trajectory): remove it, or add "
                         "--overwrite to replace it once the new run is complete")
    if resume or (auto_resume and cpath.exists()):
        if not cpath.is_file():
            raise ValueError(f"resume: no checkpoint {str(cpath)!r} for output {str(output)!r}")
        return _from_checkpoint(p, sched, output, cpath, pjson, strict=resume)
    if (cpath.exists() or pdir.exists()) and not (overwrite or auto_resume):
        found = " and ".join(repr(str(q)) for q in (cpath, pdir) if q.exists())
        raise ValueError(f"output = {str(output)!r} has {found} of an unfinished run: add --resume to continue it "
                         "or --overwrite to discard it")
    return None


def simulate(p: DEMParams, output: str | Path, *, resume: bool = False, auto_resume: bool = False,
             overwrite: bool = False, checkpoint_interval: float = 10.0, progress: bool = True,
             stop_after: int | None = None, max_wall: float | None = None, wall_start: float | None = None,
             clock: Callable[[], float] = time.monotonic) -> Path | Stopped | None:
    """Run the drum and write the trajectory file ``output``; returns its path.

    ``checkpoint_interval`` [s] simulated time between checkpoints (> 0). ``resume``,
    ``auto_resume``, ``overwrite``: how to start (module docstring; at most one of them).
    ``max_wall`` [s]: stop at a checkpoint before that many wall seconds since ``wall_start``
    (default: this call's start, on ``clock``) and return :class:`Stopped`. ``stop_after``:
    stop, as if killed, after this many steps of this call and return None (no checkpoint is
    written; used by tests). Bad input is a ``ValueError`` before any work; :class:`Unfinished`
    if a file cannot be written during the run (what was done is kept).
    """
    t_begin = clock() if wall_start is None else wall_start
    check_range("checkpoint_interval", checkpoint_interval, 0.0, lo_open=True, unit="s")
    if max_wall is not None:
        check_range("max_wall", max_wall, 0.0, lo_open=True, unit="s")
    if resume + auto_resume + overwrite > 1:
        raise ValueError("resume, auto_resume and overwrite exclude one another: give at most one")
    output = check_output(output)
    cpath = ckpt.checkpoint_path(output)
    sched = Schedule(p, checkpoint_interval)
    pjson = json.loads(json.dumps(asdict(p)))
    start = _start(p, sched, output, pjson, resume, auto_resume, overwrite)
    if start is None:
        pos, diam = insert_bed(p, np.random.default_rng(p.seed))  # may refuse the bed: before anything is removed
        state, frames, figs = make_state(pos, diam, p.rho), 0, [0.0, 0.0, 0.0, 0]
        print(f"rotdisp dem: starting {str(output)!r} afresh: {state.n} particles, {sched.last} steps "
              f"({time.strftime('%Y-%m-%d %H:%M:%S %Z')})", file=sys.stderr, flush=True)
        cpath.unlink(missing_ok=True)
        remove_parts(output)
    else:
        state, frames, figs = start
    buffer = FrameBuffer(output, first_frame=frames)
    buffer.discard_after(frames)
    for path in (output, cpath):
        remove_temporary_files(path)
    remove_part_temporaries(output)

    drum = drum_of(p, step_rot=sched.n_settle)
    bar = Progress(sched.last, state.step, state.n, p.dt, sched.n_settle, sched.n_settle + sched.n_warm,
                   enabled=progress)
    nf = buffer.n_written
    done_here = 0
    last_ckpt = state.step
    per_step = 0.0  # slowest wall seconds per step seen in this call
    ckpt_cost = sum(a.nbytes for a in state.arrays().values()) / ASSUMED_WRITE_RATE

    def checkpoint() -> None:
        nonlocal last_ckpt, ckpt_cost
        t0 = clock()
        try:
            buffer.flush()
            ckpt.save(cpath, state, {"params": pjson, "frames": buffer.n_written, "figures": figs})
        except OSError as err:
            raise Unfinished(f"writing the checkpoint {str(cpath)!r} failed ({err}); the previous checkpoint and "
                             "its parts are kept: fix the cause and continue with --resume") from err
        ckpt_cost = clock() - t0
        last_ckpt = state.step

    try:
        while True:
            if nf < sched.n_frames and state.step == sched.frame_step(nf):
                zu = state.by_id(state.z_unwrapped(p.length))
                buffer.add((state.step - sched.n_settle) * p.dt, state.by_id(state.pos[:, 0]),
                           state.by_id(state.pos[:, 1]), zu)
                f = bed_figures(state.pos[:, 0], state.pos[:, 1], state.n, p.radius, p.length, p.beta, FIGURE_BIN)
                figs = [figs[0] + f[0], figs[1] + f[1], figs[2] + f[2], figs[3] + 1]
                nf += 1
            if nf == sched.n_frames:
                break
            if state.step % sched.ckpt_steps == 0 and state.step != last_ckpt:
                checkpoint()
            nxt_ckpt = (state.step // sched.ckpt_steps + 1) * sched.ckpt_steps
            target = min(sched.frame_step(nf), nxt_ckpt, state.step + BLOCK_STEPS)
            if stop_after is not None:
                if done_here >= stop_after:
                    return None
                target = min(target, state.step + stop_after - done_here)
            if max_wall is not None and done_here > 0:
                need = WALL_SAFETY * per_step * (target - state.step) + (ckpt_cost if state.step != last_ckpt else 0)
                if clock() - t_begin + need > max_wall:
                    if state.step != last_ckpt:
                        checkpoint()
                    return Stopped(cpath, state.step, sched.last, (state.step - sched.n_settle) * p.dt,
                                   clock() - t_begin)
            n0, t0 = state.step, clock()
            advance(state, drum, target - state.step)
            done_here += state.step - n0
            per_step = max(per_step, (clock() - t0) / max(state.step - n0, 1))
            bar.update(state.step)
    finally:
        bar.close()
    if state.step != last_ckpt:
        checkpoint()  # the final state: a failed assembly below is finished by a resume without stepping
    k = max(figs[3], 1)
    attrs = provenance(
        p, n_particles=state.n, t_col=collision_time(p), restitution=restitution(p),
        fill_measured=figs[0] / k, surface_angle=figs[1] / k, repose_angle=figs[2] / k,
        k_n_pair=p.k_n_pair, k_t_pair=p.k_t_pair, n_frames=sched.n_frames, neighbour_builds=state.n_builds,
        kinetic_energy_final=kinetic_energy(state),
        comment="rotdisp DEM (paper Section 3). surface_angle psi and repose_angle gamma (Eq. 3) [degree] and "
                "fill_measured are rough per-frame estimates averaged over the frames (observables.bed_figures); "
                "roughener k is at angle roughener_phase0 + 2 pi k / n_rougheners + 2 pi rps t [rad].",
        wall_model="smooth cylinder, infinite mass, particle's k_n and k_t (pair k/2), same mu, eta_n, eta_t",
        gravity="(0, -g cos(beta), +g sin(beta)) in the (x, y, z) frame; Omega = (0, 0, +2 pi rps)",
    )
    try:
        path = assemble(output, sched.n_frames, state.by_id(state.diameter), attrs)
    except Exception as err:  # keep the finished run whatever went wrong
        reason = " ".join(str(err).split())[:200]
        raise Unfinished(f"the run is complete but writing {str(output)!r} failed ({type(err).__name__}: {reason}); "
                         f"its checkpoint {str(cpath)!r} and parts {str(parts_dir(output))!r} are kept: fix the "
                         "cause and run the same command with --resume to write the file") from err
    cpath.unlink(missing_ok=True)  # first the checkpoint, then the parts it refers to
    remove_parts(output)
    return path
