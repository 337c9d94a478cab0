# Job of rule dem_calibrate: sigma calibrated on one horizontal drum (rotdisp.sweep.calibrate).
from rotdisp.cli import run_job


def work():
    from rotdisp.sweep.calibrate import write_calibration

    write_calibration(snakemake.input.point, snakemake.output.cal, **snakemake.params.settings)


run_job(snakemake.log[0], "dem_calibrate", work)
