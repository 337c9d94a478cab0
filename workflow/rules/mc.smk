# The Monte Carlo model (rotdisp.montecarlo, paper Section 2): one run per grid point.
# A further model (the DEM) gets its own rule file writing results/points/<model>/<point>.nc in
# the same way, and its name in config["models"]; the cube job then gathers it beside this one.


rule mc_point:
    """Monte Carlo run at one grid point: RMSD(t) and mean displacement, N particles, own seed."""
    output:
        nc=f"results/points/mc/{POINT}.nc",
    log:
        f"results/logs/mc_point/{POINT}.log",
    benchmark:
        f"results/benchmarks/mc_point/{POINT}.tsv"
    params:
        mc=lambda wildcards: mc_run_params(point_of(wildcards)),
        # a new rotdisp version reruns the points (Snakemake's params trigger); after editing the
        # model without a version change, use --forcerun mc_point
        rotdisp_version=ROTDISP_VERSION,
    threads: 1
    resources:
        mem_mb=mc_mem_mb,
    run:
        run_mc_point(params.mc, output.nc, log[0], threads)
