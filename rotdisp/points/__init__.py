"""What every model of a sweep shares, below the models: the grid's axes, points, names and seeds
(:mod:`~rotdisp.points.grid`), and the contract of a point file with the shared time grid
(:mod:`~rotdisp.points.contract`).

Layers (each imports only those below it; ``tests/test_layers.py`` checks it from the source):

1. the base: :mod:`rotdisp.paper`, :mod:`rotdisp.validation`, :mod:`rotdisp.io`, :mod:`rotdisp.geometry`,
   :mod:`rotdisp.kernelcache` and this package;
2. the models: :mod:`rotdisp.montecarlo`, :mod:`rotdisp.dem` (neither imports the other);
3. the sweep's planning: :mod:`rotdisp.sweep` (points, seeds, job sizing, calibration, matched runs);
4. the results: :mod:`rotdisp.cube` (the cube, its figures, ``rotdisp query``);
5. the command line: :mod:`rotdisp.cli`.

Importing this package imports nothing (:mod:`~rotdisp.points.grid` needs numpy only, so a model's
parameters can use it without loading xarray).
"""
