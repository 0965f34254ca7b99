#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for `make test-scale`: munged, slurmctld and
# slurmd from Debian's packages (slurm-wlm, munge), localhost only, DACORL_SLURM_CPUS CPUs
# (2), one partition (DACORL_SLURM_PARTITION, dacorl_test). Idempotent: installs what is
# missing, starts what is not running, and leaves a running cluster as it is. Everything
# (config, key, spool, logs, pid files) lives in $DACORL_CLUSTER_DIR/{slurm,munge}; clients
# find it through SLURM_CONF (source tests/cluster/env.sh). Stop it with slurm_down.sh.
# Needs root (or sudo): slurmd runs jobs as their user.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=env.sh
source "$HERE/env.sh"

# 1. packages (Debian/Ubuntu); policy-rc.d keeps the packages from starting system daemons
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
        || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
    echo "slurm_up: installing slurm-wlm and munge (apt-get)"
    # keep the packages from starting their system daemons (munge, slurmctld, slurmd with
    # /etc/slurm): a policy-rc.d that denies, for the install only, unless one is there
    policy=/usr/sbin/policy-rc.d
    made_policy=0
    if [ ! -e "$policy" ]; then
        printf '#!/bin/sh\nexit 101\n' | as_root tee "$policy" >/dev/null
        as_root chmod 0755 "$policy"
        made_policy=1
    fi
    installed=0
    as_root apt-get update -q \
        && as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
            --no-install-recommends slurm-wlm munge \
        && installed=1
    if [ "$made_policy" = 1 ]; then as_root rm -f "$policy"; fi
    [ "$installed" = 1 ] || { echo "slurm_up: apt-get failed" >&2; exit 1; }
fi

as_root mkdir -p "$SLURM_DIR"/{state,spool,log} "$MUNGE_DIR"
as_root chmod 0755 "$DACORL_CLUSTER_DIR" "$SLURM_DIR" "$MUNGE_DIR"

# 2. munge: a key and a daemon of our own, on our own socket
if [ ! -s "$MUNGE_DIR/munge.key" ]; then
    as_root mungekey --create --keyfile="$MUNGE_DIR/munge.key"
fi
as_root chmod 0600 "$MUNGE_DIR/munge.key"
if ! pid_alive "$MUNGE_DIR/munged.pid"; then
    as_root munged --force --key-file="$MUNGE_DIR/munge.key" --socket="$MUNGE_SOCKET" \
        --pid-file="$MUNGE_DIR/munged.pid" --log-file="$MUNGE_DIR/munged.log" \
        --seed-file="$MUNGE_DIR/munged.seed"
fi
for _ in $(seq 50); do munge -n -S "$MUNGE_SOCKET" 2>/dev/null | unmunge -S "$MUNGE_SOCKET" \
    >/dev/null 2>&1 && break; sleep 0.1; done
munge -n -S "$MUNGE_SOCKET" | unmunge -S "$MUNGE_SOCKET" >/dev/null

# 3. slurm.conf: this host only, its CPUs, most of its memory
NODE=$(hostname -s)
MEM_MB=$(slurmd -C | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p')
MEM_MB=$((MEM_MB > 2048 ? MEM_MB - 1024 : MEM_MB))
CONF_NEW=$(mktemp)
cat >"$CONF_NEW" <<EOF
# written by tests/cluster/slurm_up.sh: the DaCoRL test cluster (one node, localhost)
ClusterName=dacorl
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$DACORL_SLURMCTLD_PORT
SlurmdPort=$DACORL_SLURMD_PORT
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCKET
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$SLURM_DIR/state
SlurmdSpoolDir=$SLURM_DIR/spool
SlurmctldPidFile=$SLURM_DIR/slurmctld.pid
SlurmdPidFile=$SLURM_DIR/slurmd.pid
SlurmctldLogFile=$SLURM_DIR/log/slurmctld.log
SlurmdLogFile=$SLURM_DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# no cgroups here: processes are tracked by parentage; no accounting daemon (slurmdbd), so
# sacct has nothing to say and submitit falls back to its result files
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2,bf_interval=2
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
ReturnToService=2
JobRequeue=1
# a requeued or timed-out job's processes get SIGTERM, then SIGKILL this many seconds later
KillWait=5
MinJobAge=600
# a job that asks for no memory gets this much per CPU (not the whole node)
DefMemPerCPU=1024
InactiveLimit=0
SlurmdTimeout=120
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$DACORL_SLURM_CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=$DACORL_SLURM_PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
changed=1
if [ -f "$SLURM_CONF" ] && cmp -s "$CONF_NEW" "$SLURM_CONF"; then changed=0; fi
as_root install -m 0644 "$CONF_NEW" "$SLURM_CONF"
rm -f "$CONF_NEW"
if [ "$changed" = 1 ] && pid_alive "$SLURM_DIR/slurmctld.pid"; then
    echo "slurm_up: slurm.conf changed: restarting the daemons"
    bash "$HERE/slurm_down.sh" --keep-munge
fi

# 4. the daemons (each forks into the background and writes its pid file)
if ! pid_alive "$SLURM_DIR/slurmctld.pid"; then
    as_root slurmctld -f "$SLURM_CONF"
fi
if ! pid_alive "$SLURM_DIR/slurmd.pid"; then
    as_root slurmd -f "$SLURM_CONF" -N "$NODE"
fi

# 5. wait until the node takes jobs
for _ in $(seq 120); do
    state=$(sinfo -h -n "$NODE" -p "$DACORL_SLURM_PARTITION" -o %T 2>/dev/null || true)
    case "$state" in idle|mixed|allocated) break ;; esac
    sleep 0.5
done
case "$state" in
    idle|mixed|allocated) ;;
    *)  echo "slurm_up: node $NODE is '${state:-unreachable}' (logs: $SLURM_DIR/log)" >&2
        sinfo -R >&2 || true
        exit 1 ;;
esac
echo "slurm_up: $(sinfo --version) running: partition $DACORL_SLURM_PARTITION, node $NODE," \
     "$DACORL_SLURM_CPUS CPUs, ${MEM_MB} MB; export SLURM_CONF=$SLURM_CONF"
