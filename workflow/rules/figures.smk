# Figures of the cube and of the DEM's files: one job draws every figure of the plan
# (rotdisp.cube.registry: the figures, their inputs and captions; its plan in common.smk), so the
# interpreter and matplotlib start once and the cube is read once. Flagged for
# `snakemake --report results/report.html`.


if FIGURE_JOBS:

    rule figures:
        """Every figure of the sweep (rotdisp.cube.registry.draw_all), each at its conditions."""
        input:
            **figure_inputs(),
        output:
            **figure_outputs(),
        log:
            "results/logs/figures/figures.log",
        benchmark:
            "results/benchmarks/figures/figures.tsv"
        params:
            jobs=[{"name": j.name, "conditions": dict(j.conditions), "with_dem": j.with_dem} for j in FIGURE_JOBS],
            code=FIGURE_CODE,
        # its figures are drawn side by side by forked workers (registry.draw_all)
        threads: 2
        resources:
            runtime=10 + 2 * len(FIGURE_JOBS),
        localrule: True  # cheap: on a cluster it runs on the submitting host
        conda:
            "../envs/rotdisp.yaml"
        script:
            "../scripts/figures.py"
