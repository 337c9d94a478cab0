# Job of a figure rule: one figure of rotdisp.cube.figures (the Monte Carlo) or
# rotdisp.cube.dem_figures (the DEM), drawn from the rule's named inputs and written atomically.
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (the object Snakemake injects)

import importlib  # noqa: E402

module = importlib.import_module(f"rotdisp.cube.{snakemake.params.module}")  # noqa: F821
inputs = {k: (v if isinstance(v, str) else list(v)) for k, v in snakemake.input.items()}  # noqa: F821
if snakemake.params.module == "figures":  # noqa: F821
    module.draw(snakemake.params.name, inputs["cube"], snakemake.output.png, **snakemake.params.kwargs)  # noqa: F821
else:
    module.draw(snakemake.params.name, snakemake.output.png, **inputs, **snakemake.params.kwargs)  # noqa: F821
