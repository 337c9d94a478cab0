# Job of rule figures: every figure of the sweep's plan (rotdisp.cube.registry.draw_all).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from rotdisp.cube.registry import draw_all

inputs = {k: (v if isinstance(v, str) else list(v)) for k, v in snakemake.input.items()}
draw_all(snakemake.params.jobs, inputs, dict(snakemake.output.items()), workers=snakemake.threads)
