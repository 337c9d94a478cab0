"""Checkpoints: the complete :class:`~rotdisp.dem.state.DEMState` plus run bookkeeping.

Everything a step reads is saved bit for bit -- positions, velocities, AB3 histories,
periodic images, the neighbour list in its row order, pair/wall/roughener spring
histories, the step counter -- so a resumed run repeats exactly the floating-point
operations of an uninterrupted one and writes the same trajectory. Files are written
atomically (:func:`rotdisp.io.save_npz`: temporary name, fsync, rename); a run killed while
writing keeps the previous checkpoint. :func:`load` refuses, with one line naming the file,
a checkpoint that is truncated, corrupt (every array's CRC is checked) or inconsistent.

The bookkeeping holds the running sums of the bed figures by name (:class:`BedSums`); checkpoints
written before kept them as a positional list ``[fill, psi, gamma, frames]``, which is read too.

Format 2 holds no force buffers (the step loop's work space, :mod:`rotdisp.dem.forces`).
Format 1 (rotdisp before the thread-scalable force loop) also held ``fbuf``, the
per-chunk force sums, which are zero between steps; it is read by dropping them, so a
run checkpointed by the older code goes on (in the new summation order: the same
physics, not bitwise the trajectory the older code would have written).
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from rotdisp.dem.state import DEMState
from rotdisp.io import save_npz

FORMAT = 2  #: checkpoint format version (1: with the force buffers ``fbuf``, read by dropping them)
#: keys of the run bookkeeping ``meta`` that :mod:`rotdisp.dem.simulate` stores
META_KEYS = ("params", "frames", "figures")


@dataclasses.dataclass(frozen=True)
class BedSums:
    """Running sums of the per-frame bed figures (:func:`rotdisp.dem.observables.bed_figures`) over the
    frames recorded so far, kept in the checkpoint so that a resumed run reports the same means."""

    fill: float = 0.0  #: sum of the per-frame fill [1]
    surface_angle: float = 0.0  #: sum of psi [degree]
    repose_angle: float = 0.0  #: sum of gamma [degree]
    frames: int = 0  #: frames summed [1]

    def add(self, fill: float, surface_angle: float, repose_angle: float) -> BedSums:
        """The sums with one more frame's figures."""
        return BedSums(
            self.fill + fill, self.surface_angle + surface_angle, self.repose_angle + repose_angle, self.frames + 1
        )

    def means(self) -> dict[str, float]:
        """The averages as the trajectory's attributes ``fill_measured``, ``surface_angle``, ``repose_angle``."""
        k = max(self.frames, 1)
        return {
            "fill_measured": self.fill / k,
            "surface_angle": self.surface_angle / k,
            "repose_angle": self.repose_angle / k,
        }

    def to_meta(self) -> dict[str, float | int]:
        """The sums by name, as the checkpoint's ``meta`` stores them."""
        return dataclasses.asdict(self)

    @classmethod
    def from_meta(cls, value: Any) -> BedSums | None:
        """From the checkpoint's ``figures``: the named form, or the positional list [fill, psi, gamma,
        frames] of checkpoints written before it; None if it is neither."""
        names = [f.name for f in dataclasses.fields(cls)]
        if isinstance(value, list) and len(value) == len(names):
            value = dict(zip(names, value))
        if not isinstance(value, dict) or sorted(value) != sorted(names):
            return None
        if not all(isinstance(value[k], (int, float)) and not isinstance(value[k], bool) for k in names):
            return None
        if not isinstance(value["frames"], int) or value["frames"] < 0:
            return None
        return cls(**value)


def checkpoint_path(output: str | os.PathLike) -> Path:
    """Checkpoint file of the run writing ``output``."""
    output = Path(output)
    return output.with_name(output.name + ".ckpt.npz")


def save(path: str | os.PathLike, state: DEMState, meta: dict[str, Any]) -> None:
    """Write ``state`` and the JSON-serialisable ``meta`` atomically to ``path`` (``meta["figures"]``
    a :class:`BedSums`, stored by name)."""
    meta = dict(meta, figures=meta["figures"].to_meta())
    head = {"format": FORMAT, "step": state.step, "n_builds": state.n_builds, "meta": meta}
    save_npz(Path(path), _head=np.frombuffer(json.dumps(head).encode(), np.uint8), **state.arrays())


def _array_fields() -> list[str]:
    return [f.name for f in dataclasses.fields(DEMState) if f.name not in ("step", "n_builds")]


def _consistent(head: Any, arrays: dict[str, np.ndarray]) -> str:
    """What is wrong with a loaded checkpoint, or '' if nothing."""
    if isinstance(head, dict) and head.get("format") == 1 and "fbuf" in arrays:
        fbuf = arrays.pop("fbuf")  # zero between steps (module docstring)
        if fbuf.size and np.any(fbuf != 0.0):
            return "format-1 force buffers are not zero"
        head["format"] = FORMAT
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        return f"format {head.get('format') if isinstance(head, dict) else None!r}, expected {FORMAT}"
    meta = head.get("meta")
    if not isinstance(meta, dict) or any(k not in meta for k in META_KEYS):
        return f"bookkeeping lacks {list(META_KEYS)}"
    if (
        not isinstance(meta["params"], dict)
        or not isinstance(meta["frames"], int)
        or meta["frames"] < 0
        or BedSums.from_meta(meta["figures"]) is None
    ):
        return "bookkeeping (params, frames, figures) has the wrong types"
    for key in ("step", "n_builds"):
        if not isinstance(head.get(key), int) or head[key] < 0:
            return f"{key} = {head.get(key)!r} is not a count"
    names = _array_fields()
    if sorted(arrays) != sorted(names):
        return f"arrays {sorted(arrays)}, expected {sorted(names)}"
    n = arrays["pos"].shape[0] if arrays["pos"].ndim == 2 else -1
    for name, a in arrays.items():
        if a.ndim == 0 or a.shape[0] != n or a.dtype.kind not in "fi":
            return f"array {name} has shape {a.shape} and type {a.dtype}, not one row per particle (N = {n})"
    if not np.array_equal(np.sort(arrays["pid"]), np.arange(n)):
        return "particle identities are not a permutation"
    return ""


def load(path: str | os.PathLike) -> tuple[DEMState, dict[str, Any]]:
    """Read a checkpoint written by :func:`save`: (state, meta with ``figures`` a :class:`BedSums`).
    ``ValueError`` naming the file if it cannot be read to its end or is inconsistent."""
    try:
        if not zipfile.is_zipfile(path):  # np.load would try a pickle and talk about it
            raise ValueError("not an .npz archive")
        with np.load(path, allow_pickle=False) as z:
            head = json.loads(bytes(z["_head"]).decode())
            arrays = {k: np.ascontiguousarray(z[k]) for k in z.files if k != "_head"}
    except (OSError, EOFError, ValueError, KeyError, UnicodeDecodeError, zipfile.BadZipFile, zlib.error) as err:
        reason = " ".join(str(err).split())[:120] or type(err).__name__
        raise ValueError(f"checkpoint {str(path)!r} is unreadable, truncated or corrupt ({reason})") from None
    problem = _consistent(head, arrays)
    if problem:
        raise ValueError(f"checkpoint {str(path)!r} is inconsistent: {problem}")
    state = DEMState(**arrays, step=head["step"], n_builds=head["n_builds"])
    meta = dict(head["meta"], figures=BedSums.from_meta(head["meta"]["figures"]))
    return state, meta
