# Job of a figure rule: one figure of the cube (rotdisp.cube.figures), written atomically.
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (the object Snakemake injects)

from rotdisp.cube.figures import draw  # noqa: E402

draw(snakemake.params.name, snakemake.input.cube, snakemake.output.png, **snakemake.params.conditions)  # noqa: F821
