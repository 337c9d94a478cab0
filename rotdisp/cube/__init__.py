"""The sweep's results: its axes and seeds (:mod:`~rotdisp.cube.grid`), the contract of a point
file (:mod:`~rotdisp.cube.contract`), the cube itself (:mod:`~rotdisp.cube.gather`), its figures
(:mod:`rotdisp.cube.figures`) and the ``rotdisp query`` command (:mod:`rotdisp.cube.query`).

Importing this package does not import matplotlib (the figures module is imported explicitly).
"""
from rotdisp.cube.contract import CONTRACTS, PointContract, contract_of, time_grid
from rotdisp.cube.gather import build_cube, combine, cube_attrs, gather, open_run, scaled_rmsd, write_cube
from rotdisp.cube.grid import (
    COORD_ATTRS,
    GRID_DIMS,
    MC_DIMS,
    MODEL_DIMS,
    STRING_DIMS,
    canonical_point,
    canonical_value,
    grid_points,
    point_from_name,
    point_label,
    point_name,
    point_seed,
)

__all__ = [
    "CONTRACTS", "COORD_ATTRS", "GRID_DIMS", "MC_DIMS", "MODEL_DIMS", "PointContract", "STRING_DIMS", "build_cube",
    "canonical_point", "canonical_value", "combine", "contract_of", "cube_attrs", "gather", "grid_points",
    "open_run", "point_from_name", "point_label", "point_name", "point_seed", "scaled_rmsd", "time_grid", "write_cube",
]
