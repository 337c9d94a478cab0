# Job of rule mc_matched: the Monte Carlo matched to one DEM point (rotdisp.sweep.calibrate).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (the object Snakemake injects)

from rotdisp.sweep.calibrate import write_matched  # noqa: E402

write_matched(snakemake.input.point, snakemake.input.cal, snakemake.output.matched,  # noqa: F821
              snakemake.wildcards.mixing, **snakemake.params.settings)  # noqa: F821
