# The sweep on a SLURM cluster (snakemake-executor-plugin-slurm, `pip install -e '.[slurm]'`):
#
#   snakemake --workflow-profile slurm                          the default sweep (config.yaml)
#   snakemake --workflow-profile slurm --configfile config_paper.yaml
#
# run on the login node (or any host that may call sbatch), from the repository or from any folder
# with --snakefile <repo>/Snakefile: Snakemake finds this file as profiles/slurm/ beside the
# Snakefile. `rotdisp` must be on PATH, which the jobs inherit (sbatch --export=ALL). Every key is
# a command-line option without its dashes; options given on the command line win.
#
# What a site changes: `default-resources` (partition, account), the runtime cap of dem_run (the
# partition's time limit), `jobs`. Note: the default-resources of this workflow profile replace
# those of a personal --profile as a whole, so put the account here (or pass it on the command line).

executor: slurm
# SLURM jobs queued or running at once (a group of jobs below counts as one)
jobs: 100

default-resources:
  # runtime [min] for a rule that sets none (every rule of this workflow sets one, and mem_mb;
  # Snakemake's defaults mem_mb = 2 x input size within 1000..8000 MB and disk_mb stay)
  runtime: 60
  # the site's partition and account (sinfo -s; sacctmgr show assoc user=$USER); without them the
  # cluster's default partition is used and the plugin guesses the account from sacct
  # slurm_partition: "compute"
  # slurm_account: "my_project"

# Per rule: the rules' own threads, mem_mb and runtime (workflow/rules/*.smk) are sized from the
# config (mc_slice from its avalanches, dem_run from its particle-steps at dem.throughput, threads of
# dem_run = dem.threads). Only the DEM run's runtime needs a site limit: the rule asks for twice its
# estimate, times the attempt, which for the paper's runs (27 h and 56 h at 1.46e7 particle-steps/s)
# is more than a partition allows, and a job above the limit never starts. Capped at the limit, the
# run checkpoints and exits (status 75) one minute before it (`rotdisp dem --max-wall <runtime - 60 s>`),
# and the next attempt (`retries:` = dem.retries, 10 in config_paper.yaml) continues it from the
# checkpoint (--auto-resume): 3 jobs of 24 h for the 56 h run. (The rule's `retries:` act only in
# the submitting Snakemake, never inside a SLURM job; docs/cluster.md, "Time limits and resuming".)
set-resources:
  dem_run:
    runtime: 1440   # [min]: the partition's MaxTime (sinfo -o "%P %l")
    # slurm_partition: "long"
    # With dem.backend: cuda the rule asks for one GPU (its `gpu` resource: sbatch --gpus=1). A site
    # that wants a model or its own GRES syntax says so here instead (the plugin refuses gpu with gres):
    # slurm_partition: "gpu"
    # gpu_model: "h100"          # --gpus=h100:1
    # gres: "gpu:h100:1"         # or --gres, with gpu: 0
    # slurm_extra: "'--constraint=h100'"

# The short Monte Carlo jobs travel together instead of each waiting in the queue: up to 8 slices
# of the grid per SLURM job (a slice takes minutes), and per (fill, L) the horizontal drum's
# calibration with its matched Monte Carlo runs (one SLURM job runs the calibration, then the
# matched runs side by side). A group's jobs run in parallel on one node: it asks for the sum of
# their threads and mem_mb (capped by --cores / --resources mem_mb, then stacked in series) and the
# longest runtime per layer. Everything else (the DEM runs and their analyses) is its own job.
groups:
  mc_slice: mc
  dem_calibrate: matched
  mc_matched: matched
group-components:
  mc: 8
  matched: 2

# The cheap rules (all, cube, fig_*) run on the submitting host: the workflow marks them
# `localrule: True` (Snakemake 9 has no command-line option, so no profile key, for that).

# Without an accounting database (slurmdbd) sacct fails and the plugin would wait forever; squeue
# sees a finished job for MinJobAge (default 300 s), enough for the plugin's status checks (the plugin
# itself falls back to sacct when MinJobAge is below three times its first check's delay).
slurm-status-command: squeue

# a job's failure does not stop the independent ones; after a crash of Snakemake itself
# (`snakemake --unlock` first) the jobs it left incomplete run again, a DEM run from its checkpoint
keep-going: true
rerun-incomplete: true
# shared file systems are slow to show a job's outputs to the login node [s]
latency-wait: 60
printshellcmds: true
show-failed-logs: true
