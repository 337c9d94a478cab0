# The Monte Carlo model (rotdisp.montecarlo, paper Section 2): one point file per grid point,
# written by one job per slice (rotdisp.sweep.mc.SLICE_DIMS: one sigma); and the residence times
# of the kilns (rotdisp.montecarlo.rtd) at every point, one job per slice too.


rule mc_slice:
    """Monte Carlo runs of one slice: RMSD(t) and mean displacement at each of its points (every
    fill x beta x gamma x mixing at one sigma), N particles, each point with its own seed."""
    output:
        # update(): the files stay while the job runs; it keeps those that hold the same run of the
        # same code (rotdisp.montecarlo.batch), so a new grid value runs only the new points;
        # backup_mb checks first that Snakemake's copies of them fit
        update(slice_files()),
    log:
        f"results/logs/mc_slice/{SLICE_NAME}.log",
    benchmark:
        f"results/benchmarks/mc_slice/{SLICE_NAME}.tsv"
    params:
        runs=mc_slice_runs,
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


rule mc_rtd:
    """Residence times of the kilns (config kiln.lengths) at every point of one slice: each particle's
    first passage through L_k, the RTD E(theta), the mean residence time, D_ax and Pe of the ADM."""
    output:
        update(slice_files(RTD_POINT_FILE)),
    log:
        f"results/logs/mc_rtd/{SLICE_NAME}.log",
    benchmark:
        f"results/benchmarks/mc_rtd/{SLICE_NAME}.tsv"
    params:
        runs=rtd_slice_runs,
        rotdisp_version=ROTDISP_VERSION,
        code=MC_CODE,
    threads: 1
    resources:
        mem_mb=rtd_mem_mb,
        runtime=rtd_runtime_min,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/mc_rtd.py"
