#!/usr/bin/env bash
# A throw-away one-node SLURM on this machine, for testing the workflow's SLURM profile for real
# (scripts/test_slurm.sh, `make test-slurm`). Not for a machine that runs a SLURM of its own.
#
#   scripts/slurm_local.sh up       install the Debian packages if missing (slurmctld, slurmd,
#                                   slurm-client, munge), start munged, slurmctld and slurmd
#   scripts/slurm_local.sh down     cancel the cluster's jobs, stop exactly the daemons `up` started
#   scripts/slurm_local.sh status   say whether they run (exit 0 when all three do)
#
# The config is /etc/slurm/slurm.conf, SLURM's default place (a SLURM_CONF elsewhere does not reach
# the jobs' srun: the plugin's job step drops SLURM_* variables); `up` refuses to replace one it did
# not write, `down` removes it. Everything else lives in $ROTDISP_SLURM_DIR (default
# /tmp/rotdisp-slurm): its own munge key and socket, the controller's state, the spool, the logs and
# the pid files that `down` stops by. No accounting daemon (sacct does not work: the profile asks the
# plugin for squeue); no
# cgroups (proctrack/linuxproc, task/none); the node is this host with its CPU count and 90 % of its
# memory (`slurmd -C`); one partition, "debug", without a time limit (ROTDISP_SLURM_MAXTIME=<minutes>
# sets one, to try a DEM run that continues across jobs). Debian 12 ships SLURM 22.05.
# Run as root: slurmd starts the jobs as their users.
set -euo pipefail

DIR=${ROTDISP_SLURM_DIR:-/tmp/rotdisp-slurm}
CONF=/etc/slurm/slurm.conf
MARK="# written by scripts/slurm_local.sh"
MUNGE=$DIR/munge
SOCKET=$MUNGE/munge.socket
DAEMONS=(slurmd slurmctld munged)  # stopped in this order
export SLURM_CONF=$CONF

pidfile() { case $1 in munged) echo "$MUNGE/munged.pid" ;; *) echo "$DIR/$1.pid" ;; esac; }

# the pid of a daemon this script started, if it still runs
running() {
  local f pid
  f=$(pidfile "$1")
  [ -s "$f" ] || return 1
  pid=$(cat "$f")
  kill -0 "$pid" 2>/dev/null && echo "$pid"
}

say() { echo "slurm_local: $*"; }
die() { echo "slurm_local: $*" >&2; exit 1; }

install_packages() {
  if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v sbatch >/dev/null \
     && command -v munged >/dev/null; then
    return
  fi
  say "installing slurmctld slurmd slurm-client munge (apt-get)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurmctld slurmd slurm-client munge >/dev/null
}

start_munge() {
  # munged wants every folder above its socket searchable by all, and its key readable by it alone
  install -d -m 0755 "$MUNGE"
  install -d -m 0700 "$MUNGE/key"
  [ -s "$MUNGE/key/munge.key" ] || mungekey --create --keyfile="$MUNGE/key/munge.key"
  munged --socket="$SOCKET" --key-file="$MUNGE/key/munge.key" --pid-file="$(pidfile munged)" \
    --log-file="$MUNGE/munged.log" --seed-file="$MUNGE/munged.seed"
  for _ in $(seq 50); do
    munge -S "$SOCKET" -n </dev/null 2>/dev/null | unmunge -S "$SOCKET" >/dev/null 2>&1 && return
    sleep 0.1
  done
  die "munged did not answer on $SOCKET (log: $MUNGE/munged.log)"
}

write_conf() {
  local host node mem
  host=$(hostname -s)
  node=$(slurmd -C | head -1)  # NodeName=<host> CPUs=.. Boards=.. ... RealMemory=<MB>
  mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node")
  node=${node/RealMemory=$mem/RealMemory=$((mem * 9 / 10))}  # headroom for the daemons and Snakemake
  if [ -e "$CONF" ] && ! grep -qxF "$MARK" "$CONF"; then
    die "$CONF exists and was not written by this script: not replacing it"
  fi
  install -d -m 0755 "$(dirname "$CONF")"
  cat >"$CONF" <<CONF
${MARK}
# a one-node test cluster, removed by 'scripts/slurm_local.sh down'
ClusterName=rotdisp
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=${SOCKET}
StateSaveLocation=${DIR}/state
SlurmdSpoolDir=${DIR}/spool
SlurmctldPidFile=$(pidfile slurmctld)
SlurmdPidFile=$(pidfile slurmd)
SlurmctldLogFile=${DIR}/log/slurmctld.log
SlurmdLogFile=${DIR}/log/slurmd.log
# no cgroups on this kind of machine
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
# no accounting daemon: sacct does not work, the executor plugin asks squeue
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
# finished jobs stay visible to squeue this long [s]; the plugin needs >= 3x its first status check
MinJobAge=300
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
${node} NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=${ROTDISP_SLURM_MAXTIME:-INFINITE} State=UP
CONF
}

up() {
  [ "$(id -u)" = 0 ] || die "run as root (slurmd starts jobs as their users)"
  local t0=$SECONDS
  if status >/dev/null; then
    say "already up ($CONF)"
    return
  fi
  # a half-started cluster of an earlier call: stop what is left of it before starting afresh
  down >/dev/null 2>&1 || true
  install_packages
  rm -rf "$DIR/state" "$DIR/spool" "$DIR/log"
  install -d -m 0755 "$DIR" "$DIR/state" "$DIR/spool" "$DIR/log"
  start_munge
  write_conf
  # -c: a cold start, without the state of an earlier run (a node drained then would stay drained)
  slurmctld -c -f "$CONF"
  slurmd -f "$CONF"
  local host st
  host=$(hostname -s)
  for _ in $(seq 60); do
    st=$(sinfo -h -n "$host" -o '%t' 2>/dev/null | head -1 || true)
    case $st in
      idle | mix | alloc) break ;;
      drain* | down*) scontrol update nodename="$host" state=resume 2>/dev/null || true ;;
    esac
    sleep 0.5
  done
  case $st in
    idle | mix | alloc) ;;
    *)
      tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 || true
      down >&2 || true
      die "the node did not become idle (state '${st:-none}'); daemons stopped"
      ;;
  esac
  sinfo -h -N -o 'slurm_local: node %N, %c CPUs, %m MB, partition %P, %t'
  say "up in $((SECONDS - t0)) s ($CONF, $DIR)"
}

# stop one daemon by its pid file: TERM, then KILL after 10 s
stop() {
  local pid
  pid=$(running "$1") || { rm -f "$(pidfile "$1")"; return 0; }
  kill "$pid" 2>/dev/null || true
  for _ in $(seq 100); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$pid" 2>/dev/null; then
    say "$1 ($pid) ignored TERM for 10 s: KILL"
    kill -9 "$pid" 2>/dev/null || true
  fi
  rm -f "$(pidfile "$1")"
  say "stopped $1 ($pid)"
}

down() {
  # the cluster's jobs first: their slurmstepd processes would outlive slurmd
  if running slurmctld >/dev/null && running munged >/dev/null; then
    local jobs
    jobs=$(squeue -h -o '%i' 2>/dev/null || true)
    if [ -n "$jobs" ]; then
      say "cancelling jobs: $(echo $jobs)"
      # shellcheck disable=SC2086
      scancel $jobs 2>/dev/null || true
      for _ in $(seq 60); do
        [ -z "$(squeue -h -t running,completing -o '%i' 2>/dev/null || true)" ] && break
        sleep 0.5
      done
    fi
  fi
  local d
  for d in "${DAEMONS[@]}"; do stop "$d"; done
  if [ -e "$CONF" ] && grep -qxF "$MARK" "$CONF"; then rm -f "$CONF"; fi
}

status() {
  local d pid ok=0
  for d in "${DAEMONS[@]}"; do
    if pid=$(running "$d"); then echo "$d running ($pid)"; else echo "$d not running"; ok=1; fi
  done
  return $ok
}

case ${1:-} in
  up) up ;;
  down) down ;;
  status) status ;;
  *) echo "usage: $0 up|down|status" >&2; exit 2 ;;
esac
