# Job of rule mc_p_fit: p of partial mixing fitted to one DEM point's RMSD (rotdisp.sweep.calibrate).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from rotdisp.sweep.calibrate import write_p_fit

write_p_fit(
    snakemake.input.point,
    snakemake.output.fit,
    horizontal_point=snakemake.input.horizontal,
    **snakemake.params.settings,
)
