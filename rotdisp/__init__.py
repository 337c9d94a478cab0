"""rotdisp: axial dispersion of granular material in inclined rotating cylinders.

Layers, each importing only those below it (checked by tests/test_layers.py):

- the base: :mod:`rotdisp.paper` (the paper's values: Table 1, Section 2), :mod:`rotdisp.geometry`
  (the bed's geometry of the rolling mode, Eqs. 3-7, 10-11), :mod:`rotdisp.validation`,
  :mod:`rotdisp.io`, :mod:`rotdisp.kernelcache`, and :mod:`rotdisp.points` (the grid's axes and
  seeds, the shared time grid, the contract of a point file);
- the models: :mod:`rotdisp.montecarlo` (the event-driven Monte Carlo of Section 2, with its closed
  forms in :mod:`rotdisp.montecarlo.theory`, Eqs. 13-15) and :mod:`rotdisp.dem` (the soft-sphere
  DEM of Section 3, Table 1);
- the sweep's planning: :mod:`rotdisp.sweep` (each point's run, job sizes and priorities, the
  calibration of sigma and the matched Monte Carlo);
- the results: :mod:`rotdisp.cube` (the NetCDF cube, its figures, ``rotdisp query``);
- the command line: :mod:`rotdisp.cli`.
"""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("rotdisp")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
