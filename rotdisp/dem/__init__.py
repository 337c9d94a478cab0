"""Soft-sphere DEM of the inclined rotating cylinder (paper Section 3, Table 1).

Modules, in layers (each depends only on those above it):

- :mod:`rotdisp.dem.params`     -- Table 1 as a frozen dataclass; t_col, restitution, N_p(fill).
- :mod:`rotdisp.dem.contact`    -- the scalar contact law, Eqs. 16-17 (pairs, wall, rougheners).
- :mod:`rotdisp.dem.neighbour`  -- cell list + Verlet list with skin, O(N), overflow flag.
- :mod:`rotdisp.dem.walls`      -- rotating smooth cylinder and the roughener lines.
- :mod:`rotdisp.dem.forces`     -- force/torque loop over pairs and walls (parallel, race free).
- :mod:`rotdisp.dem.integrate`  -- third-order Adams-Bashforth, periodic wrap with image counts.
- :mod:`rotdisp.dem.engine`     -- state, bed insertion, the compiled step loop.
- :mod:`rotdisp.dem.output`, :mod:`rotdisp.dem.checkpoint` -- trajectory file, exact restarts.
- :mod:`rotdisp.dem.simulate`   -- a whole run (settle, warm-up, record) with progress.
- :mod:`rotdisp.dem.cli`        -- ``rotdisp dem``.

The trajectory analysis lives in :mod:`rotdisp.dem.analysis` (imported directly).
Importing this package compiles nothing.
"""

from rotdisp.dem.params import DEMParams, collision_time, particle_number, restitution

__all__ = ["DEMParams", "collision_time", "particle_number", "restitution"]
