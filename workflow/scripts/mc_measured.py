# Job of rule mc_measured: the Monte Carlo with one DEM point's measured avalanche (rotdisp.sweep.calibrate).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from rotdisp.sweep.calibrate import write_measured

write_measured(
    snakemake.input.point,
    snakemake.output.measured,
    horizontal_point=snakemake.input.horizontal,
    **snakemake.params.settings,
)
