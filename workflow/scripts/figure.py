# Job of a figure rule: one figure of rotdisp.cube.figures (the Monte Carlo) or
# rotdisp.cube.dem_figures (the DEM), drawn from the rule's named inputs and written atomically.
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

import importlib

module = importlib.import_module(f"rotdisp.cube.{snakemake.params.module}")
inputs = {k: (v if isinstance(v, str) else list(v)) for k, v in snakemake.input.items()}
if snakemake.params.module == "figures":
    module.draw(snakemake.params.name, inputs["cube"], snakemake.output.png, **snakemake.params.kwargs)
else:
    module.draw(snakemake.params.name, snakemake.output.png, **inputs, **snakemake.params.kwargs)
