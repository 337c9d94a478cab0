# Job of rule mc_matched: the Monte Carlo matched to one DEM point (rotdisp.sweep.calibrate).
from rotdisp.cli import run_job


def work():
    from rotdisp.sweep.calibrate import write_matched

    write_matched(
        snakemake.input.point,
        snakemake.input.cal,
        snakemake.output.matched,
        snakemake.wildcards.mixing,
        **snakemake.params.settings,
    )


run_job(snakemake.log[0], "mc_matched", work)
