# Job of rule mc_rtd: the residence times of the kilns at every point of one slice (rotdisp.montecarlo.rtd).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

import numba

from rotdisp.montecarlo.batch import run_points

numba.set_num_threads(max(1, min(snakemake.threads, numba.config.NUMBA_NUM_THREADS)))
run_points(snakemake.params.runs, list(snakemake.output), code=snakemake.params.code, kind="rtd")
