# The Monte Carlo model (rotdisp.montecarlo, paper Section 2): one point file per grid point,
# written by one job per (fill, mixing, sigma) slice.


rule mc_slice:
    """Monte Carlo runs of one (fill, mixing, sigma) slice: RMSD(t) and mean displacement at each
    of its beta x gamma points, N particles, each point with its own seed."""
    output:
        # update(): the files stay while the job runs; it keeps those that hold the same run of the
        # same code (rotdisp.montecarlo.batch), so a new grid value runs only the new points
        update(slice_files()),
    log:
        "results/logs/mc_slice/fill~{fill}_mixing~{mixing}_sigma~{sigma}.log",
    benchmark:
        "results/benchmarks/mc_slice/fill~{fill}_mixing~{mixing}_sigma~{sigma}.tsv"
    params:
        runs=mc_slice_runs,
        # a new rotdisp version or an edit of the Monte Carlo's code reruns the slices (params trigger)
        rotdisp_version=ROTDISP_VERSION,
        code=MC_CODE,
    threads: 1
    resources:
        mem_mb=mc_mem_mb,
        runtime=mc_runtime_min,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/mc_slice.py"
