# Job of rule cube: every model's point files gathered into the NetCDF cube (rotdisp.cube).
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

import json

from rotdisp.cube import write_cube

write_cube(list(snakemake.input), snakemake.output.cube, config=json.loads(snakemake.params.config))
