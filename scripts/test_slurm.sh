#!/usr/bin/env bash
# The sweep through a real SLURM (`make test-slurm`; not part of `make test`): a one-node cluster on
# this machine (scripts/slurm_local.sh), the executor plugin in the venv, a tiny Monte Carlo + DEM
# grid (the one of tests/test_workflow_dem.py) run with the workflow's profile (profiles/slurm) in a
# temporary folder; then the cube is checked and the jobs are shown to have gone through sbatch
# (the cube and the figures, local rules, on this host).
# The cluster is stopped again, also on failure, if this script started it. Run as root.
#
#   scripts/test_slurm.sh    environment: VENV (default .venv), ROTDISP_SLURM_DIR (the cluster's
#                            folder, default /tmp/rotdisp-slurm), KEEP=1 keeps the run folder,
#                            CONTINUATION=1 adds the time-limit check below (about 5 min more)
#
# CONTINUATION=1: the partition gets a 2-minute limit and one DEM run of about 3 minutes (a longer
# warm-up) runs with runtime 2 (--max-wall 60 s): it must take several SLURM jobs, each continuing
# from the last one's checkpoint, none killed by the limit. That needs the DEM rule to retry only in
# the submitting Snakemake (docs/cluster.md, "Time limits and resuming"); with a retry inside the job, the job runs into the
# limit (TIMEOUT) and the check fails.
#
# Prints the wall time and the SLURM jobs per rule or group; keeps the run folder on failure.
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${VENV:-$REPO/.venv}
BIN=$(cd "$VENV/bin" && pwd)
CLUSTER=$REPO/scripts/slurm_local.sh
t0=$SECONDS
say() { echo "test_slurm: $*"; }

# the plugin (the slurm extra); only when missing, so that a venv in use elsewhere is left alone
if ! "$BIN/python" -c "import snakemake_executor_plugin_slurm" 2>/dev/null; then
  say "installing the slurm extra into $VENV"
  "$BIN/python" -m pip install --quiet -e "$REPO[slurm]"
fi
plugin=$("$BIN/python" -m pip show snakemake-executor-plugin-slurm | sed -n 's/^Version: //p')

started=0
WORK=$(mktemp -d "${TMPDIR:-/tmp}/rotdisp-test-slurm.XXXXXX")
finish() {
  local rc=$?
  trap - EXIT
  if [ "$started" = 1 ]; then "$CLUSTER" down || rc=1; fi
  if [ "$rc" != 0 ]; then
    echo "test_slurm: FAILED (exit $rc); the run is kept in $WORK" >&2
  elif [ -n "${KEEP:-}" ]; then
    echo "test_slurm: the run is kept in $WORK"
  else
    rm -rf "$WORK"
  fi
  exit "$rc"
}
trap finish EXIT
trap 'exit 130' INT TERM

if "$CLUSTER" status >/dev/null; then
  say "using the cluster that is already up (left running)"
else
  "$CLUSTER" up
  started=1
fi

# tests/test_workflow_dem.py's TINY_DEM: 300 particles in a 12 mm cell, a 0.96 s record, and the
# Monte Carlo slices of 2 mixings x 2 sigmas
cat >"$WORK/config_test.yaml" <<'YAML'
models: [mc, dem]
grid: {fill: [0.26], beta: [7.5], gamma: [28.0], mixing: [perfect, none], sigma: [0.0, 0.055]}
cylinder: {radius: 0.05, rps: 0.08333333333333333}
time: {t_end: 2.4, dt_out: 0.12}
mc: {particles: 2000, base_seed: 11}
kiln: {lengths: [0.2, 0.5], particles: 200, theta_max: 3.0, theta_bins: 300}
figures: {beta: 7.5, gamma: 28.0, sigma_collisional: 0.055}
dem:
  grid: {fill: [0.26], beta: [7.5], length: [0.012]}
  run: {n_particles: 300, settle: 0.12, warmup: 0.24}
  analysis: {segment: 0.48, segments: 2, origin_step: 0.24, observation: 0.48, surface_frames: 9}
  base_seed: 3
  threads: 1
  throughput: 1.0e+6
  checkpoint_interval: 0.12
  retries: 1
  calibration: {t_max: null}
YAML

# the jobs call `rotdisp`: they inherit this PATH (sbatch --export=ALL)
export PATH="$BIN:$PATH"
cores=$(nproc)

# snakemake with the profile in the current folder, its output in snakemake.log. --cores: the
# node's CPUs, the most one SLURM job (a group) may ask for; a first status check after 5 s
# instead of 40 s and the SLURM logs of successful jobs kept, for this test only
sweep() {
  local rc=0
  timeout 1800 "$BIN/snakemake" --snakefile "$REPO/Snakefile" --workflow-profile slurm \
    --configfile config_test.yaml --cores "$cores" --latency-wait 5 \
    --slurm-init-seconds-before-status-checks 5 --slurm-keep-successful-logs "$@" >snakemake.log 2>&1 || rc=$?
  if [ "$rc" != 0 ]; then
    tail -n 60 snakemake.log >&2
    exit "$rc"
  fi
}

say "snakemake --workflow-profile slurm in $WORK (plugin $plugin, $(sinfo -V))"
cd "$WORK"
sweep

# the cube, and the SLURM jobs: Snakemake's submissions, the plugin's logs, the controller's log
"$BIN/python" - "$WORK" "${ROTDISP_SLURM_DIR:-/tmp/rotdisp-slurm}/log/slurmctld.log" "$started" <<'PY'
import collections, re, sys
from pathlib import Path

import numpy as np
import xarray as xr

work, ctld_log, started = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3] == "1"
with xr.open_dataset(work / "results" / "rmsd.nc") as cube:
    for name in ("rmsd_mc", "rmsd_dem", "sigma_cal", "rmsd_mc_matched"):
        assert name in cube, f"results/rmsd.nc has no {name}"
        assert np.isfinite(cube[name].values).any(), f"{name} is all NaN"
    sigma = float(cube["sigma_cal"].squeeze())
    assert 0.0 < sigma < 1.0, f"sigma_cal = {sigma}"
log = (work / "snakemake.log").read_text()
assert "Nothing to be done" not in log
submitted = set(re.findall(r"has been submitted with SLURM jobid (\d+)", log))
assert submitted, "no job was submitted with sbatch"
assert "Falling back to 'sacct'" not in log, "the plugin fell back to sacct"
# .snakemake/slurm_logs/<rule_NAME or group_NAME>/<wildcards>/<SLURM jobid>.log
logs = list((work / ".snakemake" / "slurm_logs").rglob("*.log"))
per_kind = collections.Counter(p.relative_to(work / ".snakemake" / "slurm_logs").parts[0] for p in logs)
assert {p.stem for p in logs} == submitted, (sorted(p.stem for p in logs), sorted(submitted))
for kind in ("group_mc", "group_matched", "rule_dem_run", "rule_dem_analyse"):
    assert any(k.startswith(kind) for k in per_kind), f"no SLURM job for {kind}: {dict(per_kind)}"
if started:  # a cluster of its own: the controller saw exactly these submissions
    accepted = re.findall(r"_slurm_rpc_submit_batch_job: JobId=(\d+)", ctld_log.read_text())
    assert set(accepted) == submitted, (accepted, sorted(submitted))
local = collections.Counter(re.findall(r"^localrule (\w+):", log, flags=re.M))
# the cheap rules are local rules: they run on the submitting host, not through sbatch
assert local["cube"] == 1 and local["figures"] == 1, f"cube and figures did not run locally: {dict(local)}"
assert not any(k.startswith(("rule_cube", "rule_figures")) for k in per_kind), dict(per_kind)
stats = dict(re.findall(r"^(\w+)\s+(\d+)$", log.split("Job stats:", 1)[1], flags=re.M))
print(f"test_slurm: results/rmsd.nc has rmsd_mc, rmsd_dem, sigma_cal = {sigma:.4f}, rmsd_mc_matched")
print(f"test_slurm: {stats.get('total')} Snakemake jobs; {len(submitted)} SLURM jobs (sbatch): "
      + ", ".join(f"{k} {n}" for k, n in sorted(per_kind.items())))
print("test_slurm: run locally: " + (", ".join(f"{k} {n}" for k, n in sorted(local.items())) or "none"))
PY
say "the sweep passed in $((SECONDS - t0)) s"

if [ -n "${CONTINUATION:-}" ]; then
  [ "$started" = 1 ] || { echo "test_slurm: CONTINUATION=1 changes the partition: it needs a cluster of its own" >&2; exit 1; }
  t1=$SECONDS
  scontrol update partitionname=debug maxtime=2
  mkdir "$WORK/continuation"
  cd "$WORK/continuation"
  # 8.3 s of simulated time instead of 1.3 s: about 2.5e8 particle-steps
  sed -e 's/warmup: 0.24}/warmup: 7.2}/' -e 's/retries: 1$/retries: 6/' ../config_test.yaml >config_test.yaml
  traj='results/dem/fill~0.26_beta~7.5_length~0.012.nc'
  say "a DEM run of several jobs under a 2-minute partition limit in $PWD"
  sweep --set-resources dem_run:runtime=2 -- "$traj"
  scontrol update partitionname=debug maxtime=infinite
  "$BIN/python" - "$PWD" "$traj" <<'PY'
import re, sys
from pathlib import Path

work, traj = Path(sys.argv[1]), sys.argv[2]
log = (work / "snakemake.log").read_text()
jobs = re.findall(r"has been submitted with SLURM jobid (\d+)", log)
assert (work / traj).is_file(), f"no {traj}"
assert "SLURM status is: 'TIMEOUT'" not in log, "a DEM job ran into the partition's time limit"
assert len(jobs) >= 2, f"the run took {len(jobs)} SLURM job(s): make it longer than --max-wall"
dem_log = next((work / "results" / "logs" / "dem_run").glob("*.log")).read_text()
assert "continuing from checkpoint" in dem_log, "the last job did not continue from a checkpoint"
print(f"test_slurm: the DEM run took {len(jobs)} SLURM jobs of at most 2 min (SLURM jobids {', '.join(jobs)}), "
      "each continuing from the last checkpoint, none killed by the limit")
PY
  say "continuation checked in $((SECONDS - t1)) s"
fi
say "passed in $((SECONDS - t0)) s wall"
