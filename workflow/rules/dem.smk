# The DEM (rotdisp.dem, paper Section 3) and the paper's method between DEM and Monte Carlo:
# per DEM point a run and its analysis; per (fill, L) the horizontal drum's calibration of sigma;
# per DEM point and mixing hypothesis the matched Monte Carlo; per DEM point the Monte Carlo with its
# measured avalanche, its residence times in the kilns and p of partial mixing fitted to its RMSD
# (rotdisp.sweep.calibrate).
import shlex
from types import SimpleNamespace

# the DEM runs' engine (config dem.backend): cpu, or cuda (one GPU per run, asked for as the `gpu`
# resource: SLURM's --gpus through the executor plugin, docs/gpu.md)
DEM_BACKEND = DEM.get("backend", "cpu")
# dem.batch: every DEM run of the campaign in one job (rotdisp dem-batch: on cuda one launch per step
# for all drums, so one GPU runs the campaign at full occupancy), instead of a job per point
DEM_BATCH = bool(DEM.get("batch", False))


rule dem_run:
    """DEM run of one point: insertion, settling, warm-up, the recorded trajectory. A killed or
    time-limited run continues from its checkpoint when the job runs again (--auto-resume), and
    stops at a checkpoint before its runtime (--max-wall), so a retry continues instead of restarting.
    The log's first line says whether the attempt started afresh or continued (Snakemake removes
    a job's log before each attempt, so only the last attempt's log is kept)."""
    output:
        traj=DEM_TRAJ,
    log:
        f"results/logs/dem_run/{DEM_STEM}.log",
    benchmark:
        f"results/benchmarks/dem_run/{DEM_STEM}.tsv"
    params:
        options=lambda wildcards: dem_sweep.options(dem_run_params(wildcards)),
        checkpoint_interval=DEM["checkpoint_interval"],
        backend=DEM_BACKEND,
        # a new rotdisp version or an edit of the engine's code reruns the point (params trigger)
        rotdisp_version=ROTDISP_VERSION,
        code=DEM_RUN_CODE,
    threads: DEM["threads"]
    # the longest runs first (their stepping minutes): two long runs do not end up one after the
    # other on one core while the other idles
    priority: dem_priority
    resources:
        mem_mb=dem_mem_mb,
        runtime=dem_runtime_min,
        gpu=1 if DEM_BACKEND == "cuda" else 0,
    # only the submitting Snakemake retries: inside a cluster job a retry would get the job's
    # remaining time only and be killed at its limit (snakemake-executor-plugin-slurm issue 284)
    retries: 0 if workflow.remote_exec else DEM["retries"]
    conda:
        "../envs/rotdisp.yaml"
    shell:
        "rotdisp --log {log} dem {params.options} --backend {params.backend} --threads {threads}"
        " --checkpoint-interval {params.checkpoint_interval}"
        " --max-wall $(( {resources.runtime} * 60 - 60 )) --auto-resume -o {output.traj}"


if DEM_BATCH and DEM_POINTS:

    ruleorder: dem_batch > dem_run

    rule dem_batch:
        """Every DEM run of the campaign in one job (rotdisp dem-batch), each point writing its own
        checkpoints and trajectory as its dem_run job would; continued from the checkpoints and stopped
        before the runtime as dem_run is. Its time limit is the sum of the points' (the job's throughput,
        dem.throughput, counts all drums together)."""
        output:
            traj=[DEM_TRAJ.format(**p) for p in DEM_POINTS],
        log:
            "results/logs/dem_batch.log",
        benchmark:
            "results/benchmarks/dem_batch.tsv"
        params:
            # one --run per point: its `rotdisp dem` options and its output, quoted as one argument
            runs=" ".join(
                "--run {}".format(
                    shlex.quote(f"{dem_sweep.options(dem_run_params(SimpleNamespace(**p)))} -o {DEM_TRAJ.format(**p)}")
                )
                for p in DEM_POINTS
            ),
            checkpoint_interval=DEM["checkpoint_interval"],
            backend=DEM_BACKEND,
            rotdisp_version=ROTDISP_VERSION,
            code=DEM_RUN_CODE,
        threads: DEM["threads"]
        resources:
            mem_mb=sum(dem_mem_mb(SimpleNamespace(**p)) for p in DEM_POINTS),
            runtime=lambda wildcards, attempt: sum(dem_runtime_min(SimpleNamespace(**p), attempt) for p in DEM_POINTS),
            gpu=1 if DEM_BACKEND == "cuda" else 0,
        retries: 0 if workflow.remote_exec else DEM["retries"]
        conda:
            "../envs/rotdisp.yaml"
        shell:
            "rotdisp --log {log} dem-batch {params.runs} --backend {params.backend} --threads {threads}"
            " --checkpoint-interval {params.checkpoint_interval}"
            " --max-wall $(( {resources.runtime} * 60 - 60 )) --auto-resume"


rule dem_analyse:
    """The DEM point file: RMSD(t) by segments on the sweep's t, angle of repose, fill, axial velocity, Fig. 7 map."""
    input:
        traj=DEM_TRAJ,
    output:
        point=DEM_POINT_FILE,
    log:
        f"results/logs/dem_analyse/{DEM_STEM}.log",
    benchmark:
        f"results/benchmarks/dem_analyse/{DEM_STEM}.tsv"
    params:
        options=dem_sweep.analysis_options(DEM_ANALYSIS),
        code=DEM_ANALYSIS_CODE,
    resources:
        mem_mb=1000,
        runtime=30,
    conda:
        "../envs/rotdisp.yaml"
    shell:
        "rotdisp --log {log} dem-analyse {input.traj} -o {output.point} {params.options}"


rule dem_calibrate:
    """sigma of one (fill, L) from its horizontal drum: least squares of sigma^2 against the Monte
    Carlo at sigma = 1 (exactly proportional to sigma^2 at beta = 0)."""
    input:
        point=DEM_POINT_FILE.replace("{beta}", repr(dem_sweep.HORIZONTAL)),
    output:
        cal=CAL_FILE,
    log:
        f"results/logs/dem_calibrate/{CAL_STEM}.log",
    benchmark:
        f"results/benchmarks/dem_calibrate/{CAL_STEM}.tsv"
    params:
        settings=lambda wildcards: dict(MATCHED_SETTINGS, t_max=DEM["calibration"]["t_max"]),
        code=CALIBRATE_CODE,
    resources:
        mem_mb=mc_mem_mb,
        runtime=10,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/dem_calibrate.py"


rule mc_matched:
    """The Monte Carlo at one DEM point's measured gamma and fill and its calibrated sigma."""
    input:
        point=DEM_POINT_FILE,
        cal=CAL_FILE,
    output:
        matched=MATCHED_FILE,
    log:
        f"results/logs/mc_matched/{MATCHED_STEM}.log",
    benchmark:
        f"results/benchmarks/mc_matched/{MATCHED_STEM}.tsv"
    params:
        settings=dict(MATCHED_SETTINGS, t_end=float(config["time"]["t_end"])),
        code=CALIBRATE_CODE,
    resources:
        mem_mb=mc_mem_mb,
        runtime=10,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/mc_matched.py"


rule mc_measured:
    """The Monte Carlo with one DEM point's measured avalanche (its landing table, time in the
    layer, gamma and fill; sigma from the passages of the horizontal drum at its fill and L):
    nothing fitted to an RMSD. A DEM point file
    without them fails the job with a one-line error naming the variable."""
    input:
        point=DEM_POINT_FILE,
        horizontal=DEM_POINT_FILE.replace("{beta}", repr(dem_sweep.HORIZONTAL)),
    output:
        measured=MEASURED_FILE,
    log:
        f"results/logs/mc_measured/{DEM_STEM}.log",
    benchmark:
        f"results/benchmarks/mc_measured/{DEM_STEM}.tsv"
    params:
        settings=dict(MATCHED_SETTINGS, t_end=float(config["time"]["t_end"])),
        code=CALIBRATE_CODE,
    resources:
        mem_mb=mc_mem_mb,
        runtime=10,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/mc_measured.py"


rule mc_measured_rtd:
    """The kilns' residence times (config kiln) of the Monte Carlo with one DEM point's measured
    avalanche (sigma from the horizontal drum's passages, as mc_measured): E(theta), the mean
    residence time, D_ax and Pe, beside the Monte Carlo's rtd_mc."""
    input:
        point=DEM_POINT_FILE,
        horizontal=DEM_POINT_FILE.replace("{beta}", repr(dem_sweep.HORIZONTAL)),
    output:
        rtd=MEASURED_RTD_FILE,
    log:
        f"results/logs/mc_measured_rtd/{DEM_STEM}.log",
    benchmark:
        f"results/benchmarks/mc_measured_rtd/{DEM_STEM}.tsv"
    params:
        settings=MEASURED_RTD_SETTINGS,
        code=CALIBRATE_CODE,
    resources:
        mem_mb=rtd_mem_mb,
        runtime=10,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/mc_measured_rtd.py"


rule mc_p_fit:
    """p of partial mixing fitted to one DEM point's RMSD by least squares (the other inputs as
    measured), with its standard error from the segments: a check of the measured route."""
    input:
        point=DEM_POINT_FILE,
        horizontal=DEM_POINT_FILE.replace("{beta}", repr(dem_sweep.HORIZONTAL)),
    output:
        fit=P_FIT_FILE,
    log:
        f"results/logs/mc_p_fit/{DEM_STEM}.log",
    benchmark:
        f"results/benchmarks/mc_p_fit/{DEM_STEM}.tsv"
    params:
        settings=lambda wildcards: dict(MATCHED_SETTINGS, t_max=DEM["calibration"]["t_max"]),
        code=CALIBRATE_CODE,
    resources:
        mem_mb=mc_mem_mb,
        runtime=30,
    conda:
        "../envs/rotdisp.yaml"
    script:
        "../scripts/mc_p_fit.py"
