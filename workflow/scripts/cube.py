# Job of rule cube: every model's point files gathered into the NetCDF cube (rotdisp.cube).
import json

from rotdisp.cli import run_job


def work():
    from rotdisp.cube import write_cube

    write_cube(list(snakemake.input), snakemake.output.cube, config=json.loads(snakemake.params.config))


run_job(snakemake.log[0], "cube", work)
