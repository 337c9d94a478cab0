"""rotdisp: axial dispersion of granular material in inclined rotating cylinders.

Models
------
- :mod:`rotdisp.geometry`   -- bed geometry of the rolling mode (paper Eqs. 3-7, 10-11).
- :mod:`rotdisp.montecarlo` -- event-driven Monte Carlo model of avalanching (paper Section 2).
- :mod:`rotdisp.montecarlo.theory` -- closed forms used as oracles (Eqs. 13-15, fill 0.5, bulk transport).
- :mod:`rotdisp.dem`        -- soft-sphere DEM of the same cylinder (paper Section 3, Table 1).
- :mod:`rotdisp.calibrate`  -- sigma calibrated on the DEM's horizontal drum; the matched Monte Carlo.
- :mod:`rotdisp.cube`       -- the point contract, the results cube, its figures and queries.
- :mod:`rotdisp.cli`        -- the ``rotdisp`` command.
"""
from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("rotdisp")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
