# Job of rule cube: every model's point files gathered into the NetCDF cube (rotdisp.cube).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (the object Snakemake injects)

import json  # noqa: E402

from rotdisp.cube import write_cube  # noqa: E402

write_cube(list(snakemake.input), snakemake.output.cube, config=json.loads(snakemake.params.config))  # noqa: F821
