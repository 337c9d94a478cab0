# Job of rule dem_calibrate: sigma calibrated on one horizontal drum (rotdisp.sweep.calibrate).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from rotdisp.sweep.calibrate import write_calibration

write_calibration(snakemake.input.point, snakemake.output.cal, **snakemake.params.settings)
