#!/usr/bin/env bash
# Stop the test SLURM cluster of slurm_up.sh: cancel its jobs, stop slurmctld and slurmd, then
# munged (unless --keep-munge). Only the daemons whose pid files slurm_up.sh's daemons wrote
# are stopped; a system SLURM or munge is left alone. Idempotent: nothing running, nothing to do.
set -uo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=env.sh
source "$HERE/env.sh"
keep_munge=0
[ "${1:-}" = "--keep-munge" ] && keep_munge=1

# wait_gone NAME PID SECONDS: wait for process PID to exit; SIGKILL it if it does not
wait_gone() {
    [ -n "$2" ] || return 0
    for _ in $(seq $(($3 * 10))); do kill -0 "$2" 2>/dev/null || return 0; sleep 0.1; done
    echo "slurm_down: $1 ($2) still running after $3 s: SIGKILL" >&2
    as_root kill -KILL "$2" 2>/dev/null || true
}
# live_pid PIDFILE: the pid the file holds, if that process is running (read once: a daemon
# removes its own pid file as it exits)
live_pid() {
    local pid
    pid=$(cat "$1" 2>/dev/null) || return 0
    if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then echo "$pid"; fi
}

ctld=$(live_pid "$SLURM_DIR/slurmctld.pid")
slurmd=$(live_pid "$SLURM_DIR/slurmd.pid")
munged=$(live_pid "$MUNGE_DIR/munged.pid")

if [ -n "$ctld" ]; then
    jobs=$(squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ')
    if [ -n "${jobs// /}" ]; then
        echo "slurm_down: cancelling jobs $jobs"
        # shellcheck disable=SC2086
        scancel $jobs 2>/dev/null || true
        for _ in $(seq 100); do
            [ -z "$(squeue -h -t R,CG,PD -o %A 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
    scontrol shutdown >/dev/null 2>&1 || true  # slurmctld and every slurmd
fi
[ -n "$slurmd" ] && [ -z "$ctld" ] && as_root kill -TERM "$slurmd" 2>/dev/null
wait_gone slurmd "$slurmd" 20
wait_gone slurmctld "$ctld" 20
as_root rm -f "$SLURM_DIR/slurmd.pid" "$SLURM_DIR/slurmctld.pid"
if [ "$keep_munge" = 0 ] && [ -n "$munged" ]; then
    as_root kill -TERM "$munged" 2>/dev/null
    wait_gone munged "$munged" 10
    as_root rm -f "$MUNGE_DIR/munged.pid"
fi
echo "slurm_down: the test SLURM cluster is stopped"
