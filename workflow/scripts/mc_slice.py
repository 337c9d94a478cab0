# Job of rule mc_slice: the Monte Carlo runs of one slice of the grid (rotdisp.sweep.mc.SLICE_DIMS),
# then the residence times of the kilns at the same points (rotdisp.montecarlo.rtd); every run of
# both is checked before the first one starts.
from rotdisp.cli import run_job


def work():
    import numba

    from rotdisp.montecarlo.batch import check_runs, run_points

    numba.set_num_threads(max(1, min(snakemake.threads, numba.config.NUMBA_NUM_THREADS)))
    params, output = snakemake.params, snakemake.output
    check_runs(params.rtd_runs, list(output.rtd), kind="rtd")
    run_points(params.runs, list(output.points), code=params.code)
    run_points(params.rtd_runs, list(output.rtd), code=params.code, kind="rtd")


run_job(snakemake.log[0], "mc_slice", work)
