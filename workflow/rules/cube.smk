# The results cube: every model's point files gathered into results/rmsd.nc (rotdisp.cube).


rule cube:
    """Stack the per-point runs of every model into one NetCDF cube with units and provenance."""
    input:
        unpack(cube_inputs),
    output:
        cube="results/rmsd.nc",
    log:
        "results/logs/cube/cube.log",
    benchmark:
        "results/benchmarks/cube/cube.tsv"
    params:
        # the whole config is stored in the cube, so a change to it rewrites the cube
        config=json.dumps(config, sort_keys=True),
    resources:
        mem_mb=cube_mem_mb,
    run:
        run_cube(input, output.cube, log[0])
