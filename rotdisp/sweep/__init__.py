"""The sweep's planning, one layer above the models (:mod:`rotdisp.points` explains the layers):
which runs a sweep makes, with which parameters and seeds, and what each job costs.

- :mod:`rotdisp.sweep.mc`        -- the Monte Carlo's grid points: each point's run, the slices'
  memory and time limits;
- :mod:`rotdisp.sweep.dem`       -- the DEM's points (with the horizontal drum), each point's run and
  analysis, their memory, time limits and scheduling priority, the code stamps that rerun them;
- :mod:`rotdisp.sweep.calibrate` -- the paper's method between the models: sigma calibrated on the
  horizontal drum, the Monte Carlo matched to each DEM point.

Everything here takes plain values (the workflow hands over its config's blocks); nothing reads a
config file or imports Snakemake. Importing this package imports nothing.
"""
