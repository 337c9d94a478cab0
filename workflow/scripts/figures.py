# Job of rule figures: every figure of the sweep's plan (rotdisp.cube.registry.draw_all).
from rotdisp.cli import run_job


def work():
    from rotdisp.cube.registry import draw_all

    inputs = {k: (v if isinstance(v, str) else list(v)) for k, v in snakemake.input.items()}
    draw_all(snakemake.params.jobs, inputs, dict(snakemake.output.items()), workers=snakemake.threads)


run_job(snakemake.log[0], "figures", work)
