"""A finished run's ``summary.json``: its results (SPEC 5) and what it ran on.

Keys are a contract (docs/record.md): outside scripts and the analysis read them.
"""

from __future__ import annotations

import numpy as np
from omegaconf import OmegaConf

from dacorl.build import RunSetup
from dacorl.methods.base import Method
from dacorl.metrics import adjusted_rand_index, forgetting, r_bar_ave
from dacorl.provenance import git_info, versions
from dacorl.run_state import RunState


def build_summary(
    cfg, setup: RunSetup, method: Method, st: RunState, generalization: float, wall_time_s: float
) -> dict:
    seq = setup.tasks
    return {
        "env": cfg.env.name,
        "method": cfg.method.name,
        "seed": int(cfg.seed),
        "tasks_seed": int(cfg.tasks.seed),
        "protocol": cfg.protocol.name,
        "algo": cfg.algo.name,
        "head_init": cfg.head_init.name,
        "alpha": float(cfg.context.alpha),
        "sigma": float(cfg.context.sigma),
        "assumes": OmegaConf.to_container(cfg.method.assumes),
        "R_bar_ave": r_bar_ave(st.r_ave),
        "R_ave": st.r_ave,
        "eval_iterations": st.eval_iters,
        "transfer_matrix": st.transfer.tolist(),
        "forgetting": forgetting(st.transfer),
        "initial_performance": float(np.mean(st.initial)),
        "generalization": generalization,
        "num_contexts": int(method.num_contexts),
        "context_assignments": [int(a) for a in method.assignments],
        "true_contexts": seq.labels.tolist(),
        "ari": adjusted_rand_index(seq.labels, method.assignments),
        "episodes": st.episodes,
        "env_steps": int(st.env_steps),
        "iterations": seq.num_tasks * int(cfg.protocol.iterations_per_task),
        "wall_time_s": wall_time_s,
        "resumed_parts": int(st.part),
        "git": git_info(),
        "versions": versions(),
        **method.summary_extra(),
    }
