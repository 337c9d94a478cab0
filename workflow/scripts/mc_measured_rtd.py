# Job of rule mc_measured_rtd: the kilns' residence times of the Monte Carlo with one DEM point's
# measured avalanche (rotdisp.sweep.calibrate).
from rotdisp.cli import run_job


def work():
    from rotdisp.sweep.calibrate import write_measured_residence

    write_measured_residence(
        snakemake.input.point,
        snakemake.output.rtd,
        horizontal_point=snakemake.input.horizontal,
        **snakemake.params.settings,
    )


run_job(snakemake.log[0], "mc_measured_rtd", work)
