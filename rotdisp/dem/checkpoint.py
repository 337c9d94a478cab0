"""Checkpoints: the complete :class:`~rotdisp.dem.engine.DEMState` plus run bookkeeping.

Everything a step reads is saved bit for bit -- positions, velocities, AB3 histories,
periodic images, the neighbour list in its row order, pair/wall/roughener spring
histories, the step counter -- so a resumed run repeats exactly the floating-point
operations of an uninterrupted one and writes the same trajectory. Files are written to a
temporary name, fsynced and renamed (atomic); a run killed while writing keeps the
previous checkpoint.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from rotdisp.dem.engine import DEMState
from rotdisp.dem.output import _atomic_save

FORMAT = 1  #: checkpoint format version


def checkpoint_path(output: str | os.PathLike) -> Path:
    """Checkpoint file of the run writing ``output``."""
    output = Path(output)
    return output.with_name(output.name + ".ckpt.npz")


def save(path: str | os.PathLike, state: DEMState, meta: dict[str, Any]) -> None:
    """Write ``state`` and the JSON-serialisable ``meta`` atomically to ``path``."""
    head = {"format": FORMAT, "step": state.step, "n_builds": state.n_builds, "meta": meta}
    _atomic_save(Path(path), _head=np.frombuffer(json.dumps(head).encode(), np.uint8), **state.arrays())


def load(path: str | os.PathLike) -> tuple[DEMState, dict[str, Any]]:
    """Read a checkpoint written by :func:`save`: (state, meta)."""
    with np.load(path) as z:
        head = json.loads(bytes(z["_head"]).decode())
        if head.get("format") != FORMAT:
            raise ValueError(f"checkpoint {path} has format {head.get('format')!r}, expected {FORMAT}")
        arrays = {k: np.ascontiguousarray(z[k]) for k in z.files if k != "_head"}
    state = DEMState(**arrays, step=int(head["step"]), n_builds=int(head["n_builds"]))
    return state, head["meta"]
