# The results cube: every model's point files gathered into results/rmsd.nc (rotdisp.cube).


rule cube:
    """Stack the point files of every model into one NetCDF cube with units and provenance."""
    input:
        [f for model in MODELS for f in point_files(model)],
    output:
        # update(): the last good cube stays in place (and is restored if the job fails) until the
        # new one is renamed over it; backup_mb checks first that Snakemake's copy of it fits
        cube=update(CUBE_FILE),
    log:
        "results/logs/cube/cube.log",
    benchmark:
        "results/benchmarks/cube/cube.tsv"
    params:
        # the whole config is stored in the cube, so a change to it rewrites the cube
        config=json.dumps(config, sort_keys=True),
        code=sources_stamp("cube", "points", "io.py"),
    resources:
        mem_mb=cube_mem_mb,
        backup_mb=cube_backup_mb,
        runtime=10,
    localrule: True  # cheap: on a cluster it runs on the submitting host
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/cube.py"
