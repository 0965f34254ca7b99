#!/usr/bin/env bash
# A Ray cluster on this machine, for `make test-scale`: `ray start --head` on 127.0.0.1 with
# DACORL_RAY_CPUS CPUs (2: one worker per job and CPU), GCS port DACORL_RAY_PORT (26379), from
# the venv given as $1 (the launcher's: the cluster runs the same ray, hydra and dacorl), with
# token authentication (Ray >= 2.61 requires it) from the token file RAY_AUTH_TOKEN_PATH.
# `ray start --block` runs in a session of its own, and stopping it (ray_down.sh) stops every
# process it started. Idempotent: a running cluster is left as it is. Prints the address.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=env.sh
source "$HERE/env.sh"
VENV=${1:?usage: ray_up.sh VENV}
RAY=$VENV/bin/ray
[ -x "$RAY" ] || { echo "ray_up: $RAY not found (pip install -e '.[ray]' into $VENV)" >&2; exit 1; }
mkdir -p "$RAY_DIR"
if [ ! -s "$RAY_AUTH_TOKEN_PATH" ]; then
    (umask 077; "$VENV/bin/python" -c 'import secrets; print(secrets.token_hex(32))' \
        >"$RAY_AUTH_TOKEN_PATH")
fi

if ! pid_alive "$RAY_DIR/ray.pid"; then
    # setsid: its own session and process group (ray_down.sh signals only those); the temp
    # dir is ours too, so another Ray on the machine is never touched. OMP_NUM_THREADS=1: one
    # thread per job (dacorl sets it as well).
    setsid env RAY_USAGE_STATS_ENABLED=0 OMP_NUM_THREADS=1 "$RAY" start --head --block \
        --node-ip-address=127.0.0.1 --port="$DACORL_RAY_PORT" --num-cpus="$DACORL_RAY_CPUS" \
        --include-dashboard=false --disable-usage-stats --temp-dir="$RAY_DIR/tmp" \
        >"$RAY_DIR/ray.log" 2>&1 </dev/null &
    echo $! >"$RAY_DIR/ray.pid"
fi

# wait until a driver can connect and sees the CPUs
probe='import sys, ray
ray.init(address=sys.argv[1], logging_level="ERROR", log_to_driver=False)
sys.exit(0 if ray.cluster_resources().get("CPU", 0) > 0 else 1)'
ready=0
for _ in $(seq 60); do
    pid_alive "$RAY_DIR/ray.pid" || break
    if timeout 30 "$VENV/bin/python" -c "$probe" "$DACORL_RAY_ADDRESS" >/dev/null 2>&1; then
        ready=1
        break
    fi
    sleep 1
done
if [ "$ready" = 0 ]; then
    echo "ray_up: the Ray head did not come up:" >&2
    tail -20 "$RAY_DIR/ray.log" >&2
    bash "$HERE/ray_down.sh" >&2
    exit 1
fi
echo "ray_up: ray $("$VENV/bin/python" -c 'import ray; print(ray.__version__)') running:" \
     "address $DACORL_RAY_ADDRESS, $DACORL_RAY_CPUS CPUs (pid $(cat "$RAY_DIR/ray.pid"));" \
     "export RAY_AUTH_TOKEN_PATH=$RAY_AUTH_TOKEN_PATH"
