"""The sweep's results: the grid, the point contract, the cube (:mod:`rotdisp.cube.grid`), its
figures (:mod:`rotdisp.cube.figures`) and the ``rotdisp query`` command (:mod:`rotdisp.cube.query`)."""
from rotdisp.cube.grid import *  # noqa: F401,F403
