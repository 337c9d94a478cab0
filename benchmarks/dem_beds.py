"""Flowing beds for the DEM benchmarks: prepared once, cached, the same for every checkout.

A benchmark bed is the drum of Table 1 (R = 0.05 m, beta = 7.5 degree, n = 1/12 rps) at a
given fill and cell length L, inserted, settled for :data:`SETTLE` s with the wall at rest
and rotated for :data:`SPIN` s (a quarter turn: the flat settled bed reaches its angle of
repose after ~1 s, then rolls for ~2 s; the first avalanches are over). Only
the physical state is kept (positions, velocities, angular velocities, diameters; no
neighbour list, springs or AB3 history), as ``benchmarks/.beds/<name>.npz``, so that two
checkouts with different internal layouts start from the same bed
(:func:`state_from_bed` uses only ``make_state``, which every version has). The paper's
drum (L = 0.21 m) is tiled from five copies of the L = 0.042 m bed (the axial period
divides 0.21 m), which saves its ~20 min of settling; its first steps re-form springs.

    python benchmarks/dem_beds.py          # prepare every bed of BEDS (minutes, once)
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

#: settling with the wall at rest, then rotation before the bed is saved [s]
SETTLE, SPIN = 0.4, 3.0
#: where prepared beds are cached (ignored by git)
CACHE = Path(os.environ.get("ROTDISP_BEDS", Path(__file__).with_name(".beds")))
#: the benchmark beds: name -> (fill, L [m], tiles of a shorter bed or None)
BEDS = {
    "f0.26_L0.012": (0.26, 0.012, None),
    "f0.5_L0.012": (0.5, 0.012, None),
    "f0.26_L0.042": (0.26, 0.042, None),
    "f0.26_L0.21": (0.26, 0.21, ("f0.26_L0.042", 5)),
}


def _prepare(fill: float, length: float) -> dict[str, np.ndarray]:
    from rotdisp.dem.drum import drum_of
    from rotdisp.dem.engine import advance
    from rotdisp.dem.insert import insert_bed
    from rotdisp.dem.params import DEMParams
    from rotdisp.dem.state import make_state

    p = DEMParams(fill=fill, length=length, seed=0)
    pos, diam = insert_bed(p, np.random.default_rng(p.seed))
    st = make_state(pos, diam, p.rho)
    n_settle = int(round(SETTLE / p.dt))
    advance(st, drum_of(p, step_rot=n_settle), n_settle + int(round(SPIN / p.dt)))
    return {
        "pos": st.pos,
        "vel": st.vel,
        "omg": st.omg,
        "diameter": st.diameter,
        "fill": np.float64(fill),
        "length": np.float64(length),
    }


def _tile(bed: dict[str, np.ndarray], times: int) -> dict[str, np.ndarray]:
    length = float(bed["length"])
    pos = np.concatenate([bed["pos"] + np.array([0.0, 0.0, k * length]) for k in range(times)])
    tiled = {k: np.concatenate([bed[k]] * times) for k in ("vel", "omg", "diameter")}
    return {"pos": pos, **tiled, "fill": bed["fill"], "length": np.float64(length * times)}


def load_bed(name: str) -> dict[str, np.ndarray]:
    """The prepared bed ``name`` of :data:`BEDS` (prepared and cached on first use)."""
    path = CACHE / f"{name}.npz"
    if not path.exists():
        fill, length, tiles = BEDS[name]
        bed = _tile(load_bed(tiles[0]), tiles[1]) if tiles else _prepare(fill, length)
        CACHE.mkdir(exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, **bed)
        os.replace(tmp, path)
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def state_from_bed(bed: dict[str, np.ndarray]):
    """(state, params) of a prepared bed: the wall rotating from step 0, no springs yet."""
    from rotdisp.dem.params import DEMParams
    from rotdisp.dem.state import make_state

    p = DEMParams(fill=float(bed["fill"]), length=float(bed["length"]), n_particles=bed["pos"].shape[0], seed=0)
    return make_state(bed["pos"], bed["diameter"], p.rho, vel=bed["vel"], omg=bed["omg"]), p


if __name__ == "__main__":
    for name in BEDS:
        b = load_bed(name)
        print(f"{name}: {b['pos'].shape[0]} particles, cached in {CACHE}")
