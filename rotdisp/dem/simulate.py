"""A complete DEM run of the drum: bed construction, settling, warm-up, recorded rotation.

Phases (times from :class:`~rotdisp.dem.params.DEMParams`, all multiples of dt):

1. insertion of N spheres at random without overlap (:func:`~rotdisp.dem.engine.insert_bed`);
2. settling under gravity for ``settle`` s with the cylinder at rest;
3. rotation at n rev/s; t = 0 is the start of the rotation; frames are recorded at
   t = warmup, warmup + dt_out, ..., warmup + duration (so ``duration/dt_out + 1`` frames).

Checkpoints every ``checkpoint_interval`` s of simulated time (and the frames recorded
since, see :mod:`~rotdisp.dem.output`); ``resume=True`` continues from the last one and
gives the same file as an uninterrupted run. The bed figures ``fill_measured``,
``surface_angle`` and ``repose_angle`` (:func:`~rotdisp.dem.engine.bed_figures`) are
averaged over the recorded frames and stored as attributes with t_col and restitution.
"""
from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from rotdisp.dem import checkpoint as ckpt
from rotdisp.dem.engine import advance, bed_figures, drum_of, insert_bed, kinetic_energy, make_state
from rotdisp.dem.output import FrameBuffer, assemble, parts_dir, remove_parts
from rotdisp.dem.params import DEMParams, collision_time, restitution
from rotdisp.io import provenance

#: steps per call into the compiled loop between progress updates
BLOCK_STEPS = 2000
#: seconds between progress lines when stderr is not a terminal
LOG_INTERVAL = 5.0
#: bin edge for the bed figures, as the paper's Fig. 7 bins [m]
FIGURE_BIN = 4.0e-3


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
        if self.bar is not None:
            self.bar.close()


def simulate(p: DEMParams, output: str | Path, *, resume: bool = False, checkpoint_interval: float = 10.0,
             progress: bool = True, stop_after: int | None = None) -> Path | None:
    """Run the drum and write the trajectory file ``output``; returns its path.

    ``checkpoint_interval`` [s] simulated time between checkpoints (> 0). ``resume``: go on
    from ``output``'s checkpoint (ValueError if there is none or its parameters differ).
    ``stop_after``: stop, as if killed, after this many steps of this call and return None
    (the last checkpoint stays for a resume; used by tests and for wall-time limits).
    """
    if not checkpoint_interval > 0:
        raise ValueError(f"checkpoint_interval = {checkpoint_interval!r} is out of range: allowed > 0 [s]")
    output = Path(output)
    if not output.parent.is_dir():
        raise ValueError(f"output = {str(output)!r}: directory {str(output.parent)!r} does not exist")
    cpath = ckpt.checkpoint_path(output)
    n_settle = int(round(p.settle / p.dt))
    n_warm = int(round(p.warmup / p.dt))
    n_out = int(round(p.dt_out / p.dt))
    n_frames = int(round(p.duration / p.dt_out)) + 1
    ckpt_steps = max(1, int(round(checkpoint_interval / p.dt)))
    drum = drum_of(p, step_rot=n_settle)
    pjson = json.loads(json.dumps(asdict(p)))

    if resume:
        if not cpath.is_file():
            raise ValueError(f"resume: no checkpoint {str(cpath)!r} for output {str(output)!r}")
        state, meta = ckpt.load(cpath)
        if meta["params"] != pjson:
            diff = sorted(k for k in pjson if meta["params"].get(k) != pjson[k])
            raise ValueError(f"resume: checkpoint {str(cpath)!r} was written with other parameters ({', '.join(diff)})")
        buffer = FrameBuffer(output, first_frame=meta["frames"])
        buffer.discard_after(meta["frames"])
        figs = meta["figures"]
    else:
        import shutil

        shutil.rmtree(parts_dir(output), ignore_errors=True)
        cpath.unlink(missing_ok=True)
        pos, diam = insert_bed(p, np.random.default_rng(p.seed))
        state = make_state(pos, diam, p.rho)
        buffer = FrameBuffer(output)
        figs = [0.0, 0.0, 0.0, 0]

    def frame_step(k: int) -> int:
        return n_settle + n_warm + k * n_out

    last = frame_step(n_frames - 1)
    bar = Progress(last, state.step, state.n, p.dt, n_settle, n_settle + n_warm, enabled=progress)
    nf = buffer.n_written
    done_here = 0
    last_ckpt = state.step
    try:
        while True:
            if nf < n_frames and state.step == frame_step(nf):
                zu = state.by_id(state.z_unwrapped(p.length))
                buffer.add((state.step - n_settle) * p.dt, state.by_id(state.pos[:, 0]), state.by_id(state.pos[:, 1]),
                           zu)
                f = bed_figures(state.pos[:, 0], state.pos[:, 1], state.n, p.radius, p.length, p.beta, FIGURE_BIN)
                figs = [figs[0] + f[0], figs[1] + f[1], figs[2] + f[2], figs[3] + 1]
                nf += 1
            if nf == n_frames:
                break
            if state.step % ckpt_steps == 0 and state.step != last_ckpt:
                buffer.flush()
                ckpt.save(cpath, state, {"params": pjson, "frames": buffer.n_written, "figures": figs})
                last_ckpt = state.step
            nxt_ckpt = (state.step // ckpt_steps + 1) * ckpt_steps
            target = min(frame_step(nf), nxt_ckpt, state.step + BLOCK_STEPS)
            if stop_after is not None:
                if done_here >= stop_after:
                    return None
                target = min(target, state.step + stop_after - done_here)
            n0 = state.step
            advance(state, drum, target - state.step)
            done_here += state.step - n0
            bar.update(state.step)
    finally:
        bar.close()
    buffer.flush()
    k = max(figs[3], 1)
    attrs = provenance(
        p, n_particles=state.n, t_col=collision_time(p), restitution=restitution(p),
        fill_measured=figs[0] / k, surface_angle=figs[1] / k, repose_angle=figs[2] / k,
        k_n_pair=p.k_n_pair, k_t_pair=p.k_t_pair, n_frames=n_frames, neighbour_builds=state.n_builds,
        kinetic_energy_final=kinetic_energy(state),
        comment="rotdisp DEM (paper Section 3). surface_angle psi and repose_angle gamma (Eq. 3) [degree] and "
                "fill_measured are rough per-frame estimates averaged over the frames (engine.bed_figures); "
                "roughener k is at angle roughener_phase0 + 2 pi k / n_rougheners + 2 pi rps t [rad].",
        wall_model="smooth cylinder, infinite mass, particle's k_n and k_t (pair k/2), same mu, eta_n, eta_t",
        gravity="(0, -g cos(beta), +g sin(beta)) in the (x, y, z) frame; Omega = (0, 0, +2 pi rps)",
    )
    path = assemble(output, n_frames, state.by_id(state.diameter), attrs)
    cpath.unlink(missing_ok=True)  # first the checkpoint, then the parts it refers to
    remove_parts(output)
    return path
