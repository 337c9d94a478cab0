# Job of rule mc_slice: the Monte Carlo runs of one slice of the grid (rotdisp.sweep.mc.SLICE_DIMS).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

import numba

from rotdisp.montecarlo.batch import run_points

numba.set_num_threads(max(1, min(snakemake.threads, numba.config.NUMBA_NUM_THREADS)))
run_points(snakemake.params.runs, list(snakemake.output), code=snakemake.params.code)
