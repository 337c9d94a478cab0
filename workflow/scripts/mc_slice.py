# Job of rule mc_slice: the Monte Carlo runs of one slice of the grid (rotdisp.sweep.mc.SLICE_DIMS).
from rotdisp.cli import run_job


def work():
    import numba

    from rotdisp.montecarlo.batch import run_points

    numba.set_num_threads(max(1, min(snakemake.threads, numba.config.NUMBA_NUM_THREADS)))
    run_points(snakemake.params.runs, list(snakemake.output), code=snakemake.params.code)


run_job(snakemake.log[0], "mc_slice", work)
