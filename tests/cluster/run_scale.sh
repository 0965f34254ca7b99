#!/usr/bin/env bash
# `make test-scale`: bring up the test SLURM cluster (slurm_up.sh) and the test Ray cluster
# (ray_up.sh), run the launcher tests against them (tests/launch/test_launchers.py: joblib,
# submitit_local, a local Ray; tests/cluster/: the real clusters), and stop both clusters
# whatever happens (also on failure or Ctrl-C), checking that none of their daemons is left.
# Usage: run_scale.sh VENV [pytest args...]
set -uo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
VENV=${1:?usage: run_scale.sh VENV [pytest args]}
shift
# shellcheck source=env.sh
source "$HERE/env.sh"
cd "$ROOT"

daemons=()  # "name pid" of every daemon the clusters started
versions() {
    echo "test-scale: $(sinfo --version 2>/dev/null || echo 'slurm: not installed')," \
         "$(munged --version 2>/dev/null | awk '{print $1}' | head -1)," \
         "ray $("$VENV/bin/python" -c 'import ray; print(ray.__version__)' 2>/dev/null)," \
         "submitit $("$VENV/bin/python" -c 'import submitit; print(submitit.__version__)' 2>/dev/null)"
}
cleanup() {
    local rc=$? left=()
    trap - EXIT INT TERM
    echo "test-scale: stopping the clusters"
    bash "$HERE/ray_down.sh"
    bash "$HERE/slurm_down.sh"
    for d in "${daemons[@]}"; do
        # shellcheck disable=SC2086
        set -- $d
        if [ "$1" = ray-session ]; then
            [ -n "$(ps -e -o sid= | awk -v s="$2" '$1 == s')" ] && left+=("$d")
        elif kill -0 "$2" 2>/dev/null; then
            left+=("$d")
        fi
    done
    if [ ${#left[@]} -gt 0 ]; then
        echo "test-scale: FAILED to stop: ${left[*]}" >&2
        rc=1
    else
        echo "test-scale: no slurmctld, slurmd, munged or Ray process left running"
    fi
    versions
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

t0=$(date +%s)
bash "$HERE/slurm_up.sh" || exit 1
for name in munged slurmctld slurmd; do
    case $name in munged) f=$MUNGE_DIR/munged.pid ;; *) f=$SLURM_DIR/$name.pid ;; esac
    daemons+=("$name $(cat "$f")")
done
bash "$HERE/ray_up.sh" "$VENV" || exit 1
daemons+=("ray-session $(cat "$RAY_DIR/ray.pid")")
echo "test-scale: clusters up in $(($(date +%s) - t0)) s"
versions

export DACORL_SLURM_PARTITION DACORL_RAY_ADDRESS DACORL_RAY_PID_FILE=$RAY_DIR/ray.pid
t1=$(date +%s)
"$VENV/bin/python" -m pytest -q -p no:cacheprovider -m 'scale or not scale' -rA \
    --durations=0 tests/launch/test_launchers.py tests/cluster "$@"
rc=$?
echo "test-scale: tests took $(($(date +%s) - t1)) s (pytest exit $rc)"
exit $rc
