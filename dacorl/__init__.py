"""DaCoRL platform: continual RL in dynamic environments (see README)."""

import os

# One BLAS thread per process (see dacorl.threads); effective when numpy is imported later,
# and inherited by worker processes.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from dacorl.envs import register_gym_envs  # noqa: E402

__version__ = "0.1.0"

register_gym_envs()
