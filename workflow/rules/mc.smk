# The Monte Carlo model (rotdisp.montecarlo, paper Section 2): one point file per grid point, and one
# of the residence times of the kilns (rotdisp.montecarlo.rtd) there, written by one job per slice
# (rotdisp.sweep.mc.SLICE_DIMS: one sigma).


rule mc_slice:
    """Monte Carlo runs of one slice (every fill x beta x gamma x mixing at one sigma), N particles,
    each point with its own seed: RMSD(t) and mean displacement at each point, and the residence
    times of the kilns (config kiln.lengths) there: each particle's first passage through L_k, the
    RTD E(theta), the mean residence time, D_ax and Pe of the ADM. One process for both (the
    interpreter, the imports and the compiled kernels are loaded once)."""
    output:
        # update(): the files stay while the job runs; it keeps those that hold the same run of the
        # same code (rotdisp.montecarlo.batch), so a new grid value (or a new kiln block: then only
        # the residence times) runs only the new points; backup_mb checks first that Snakemake's
        # copies of them fit
        points=update(slice_files()),
        rtd=update(slice_files(RTD_POINT_FILE)),
    log:
        f"results/logs/mc_slice/{SLICE_NAME}.log",
    benchmark:
        f"results/benchmarks/mc_slice/{SLICE_NAME}.tsv"
    params:
        runs=mc_slice_runs,
        rtd_runs=rtd_slice_runs,
        # a new rotdisp version or an edit of the Monte Carlo's code reruns the slices (params trigger)
        rotdisp_version=ROTDISP_VERSION,
        code=MC_CODE,
    threads: 1
    resources:
        mem_mb=mc_mem_mb,
        runtime=mc_runtime_min,
        backup_mb=slice_backup_mb,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/mc_slice.py"
