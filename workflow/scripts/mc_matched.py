# Job of rule mc_matched: the Monte Carlo matched to one DEM point (rotdisp.sweep.calibrate).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from rotdisp.sweep.calibrate import write_matched

write_matched(
    snakemake.input.point,
    snakemake.input.cal,
    snakemake.output.matched,
    snakemake.wildcards.mixing,
    **snakemake.params.settings,
)
