#!/usr/bin/env bash
# Stop the Ray cluster of ray_up.sh: SIGTERM to `ray start --block` (which then stops every
# Ray process it started), then to the rest of its process group; SIGKILL what is left after
# 30 s. Only that process group is signalled: another Ray on the machine is left alone.
set -uo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=env.sh
source "$HERE/env.sh"
pidfile=$RAY_DIR/ray.pid
[ -s "$pidfile" ] || { echo "ray_down: no test Ray cluster"; exit 0; }
pgid=$(cat "$pidfile")  # setsid made it a session (and process group) leader

# the processes of its session or process group (a Ray worker could start a group of its own)
members() { ps -e -o pid=,pgid=,sid=,comm= | awk -v g="$pgid" '$2 == g || $3 == g'; }
group_alive() { [ -n "$(members)" ]; }

kill -TERM "$pgid" 2>/dev/null || true
for _ in $(seq 150); do group_alive || break; sleep 0.2; done
if group_alive; then
    for pid in $(members | awk '{print $1}'); do kill -TERM "$pid" 2>/dev/null || true; done
fi
for _ in $(seq 150); do group_alive || break; sleep 0.2; done
if group_alive; then
    echo "ray_down: still running after SIGTERM: $(members | tr '\n' ' ')" >&2
    for pid in $(members | awk '{print $1}'); do kill -KILL "$pid" 2>/dev/null || true; done
    sleep 1
fi
rm -f "$pidfile"
echo "ray_down: the test Ray cluster is stopped"
