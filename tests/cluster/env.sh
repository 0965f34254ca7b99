# Sourced by the cluster scripts: where the test clusters keep their state, and how to reach
# them. Everything lives under one directory of its own (no /etc/slurm, no system munge), so
# the test cluster neither needs nor touches a system-wide SLURM or munge.
DACORL_CLUSTER_DIR=${DACORL_CLUSTER_DIR:-/tmp/dacorl-cluster}
SLURM_DIR=$DACORL_CLUSTER_DIR/slurm
MUNGE_DIR=$DACORL_CLUSTER_DIR/munge
RAY_DIR=$DACORL_CLUSTER_DIR/ray
export SLURM_CONF=$SLURM_DIR/slurm.conf
DACORL_SLURM_PARTITION=${DACORL_SLURM_PARTITION:-dacorl_test}
DACORL_SLURM_CPUS=${DACORL_SLURM_CPUS:-2}
# non-default ports: a system SLURM (6817/6818) or Ray (6379) on the machine is left alone
DACORL_SLURMCTLD_PORT=${DACORL_SLURMCTLD_PORT:-16817}
DACORL_SLURMD_PORT=${DACORL_SLURMD_PORT:-16818}
DACORL_RAY_PORT=${DACORL_RAY_PORT:-26379}
DACORL_RAY_CPUS=${DACORL_RAY_CPUS:-2}
DACORL_RAY_ADDRESS=127.0.0.1:$DACORL_RAY_PORT
# Ray >= 2.61 requires token authentication on every cluster: the head, its workers and every
# driver (the launcher) read the cluster's token from this file
export RAY_AUTH_TOKEN_PATH=$RAY_DIR/auth_token
MUNGE_SOCKET=$MUNGE_DIR/munge.socket.2

# pid_alive FILE: the process whose id FILE holds is running
pid_alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

# as_root CMD...: run CMD as root (directly, or through sudo when not root)
as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi; }
