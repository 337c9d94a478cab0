"""The sweep's results: the cube itself (:mod:`~rotdisp.cube.gather`), its figures (one registry:
:mod:`rotdisp.cube.registry`) and the ``rotdisp query`` command (:mod:`rotdisp.cube.query`).

The grid's axes, seeds and the point contract live one layer below, in :mod:`rotdisp.points`;
they are re-exported here because every user of the cube needs them.

Importing this package does not import matplotlib (the figure modules are imported explicitly).
"""

from rotdisp.cube.gather import build_cube, combine, cube_attrs, gather, scaled_rmsd, write_cube
from rotdisp.points.contract import CONTRACTS, PointContract, contract_of, open_run
from rotdisp.points.grid import (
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
    time_grid,
)

__all__ = [
    "CONTRACTS",
    "COORD_ATTRS",
    "GRID_DIMS",
    "MC_DIMS",
    "MODEL_DIMS",
    "PointContract",
    "STRING_DIMS",
    "build_cube",
    "canonical_point",
    "canonical_value",
    "combine",
    "contract_of",
    "cube_attrs",
    "gather",
    "grid_points",
    "open_run",
    "point_from_name",
    "point_label",
    "point_name",
    "point_seed",
    "scaled_rmsd",
    "time_grid",
    "write_cube",
]
