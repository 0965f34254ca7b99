"""The scalar metrics of one parsed run (SPEC 5) and the columns that identify it."""

from __future__ import annotations

import math

import numpy as np

from analysis.record import RunRecord


def _get(d: dict, dotted: str, default=None):
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return default
        d = d[part]
    return d


def _nan(x) -> float:
    return math.nan if x is None else float(x)


def run_metrics(rec: RunRecord) -> dict:
    """The scalar metrics of a run (SPEC 5).

    Derived from the MCAP records (what a partial run holds). A finished run's summary gives the
    metrics only it knows (generalization, episode counts) and replaces the derived ones when
    the MCAP is truncated but summary.json survived.
    """
    from dacorl.metrics import adjusted_rand_index, forgetting

    cfg = rec.config
    ipt = _get(cfg, "protocol.iterations_per_task")
    done = rec.test_iteration == ipt if ipt is not None else np.zeros(0, bool)
    # transfer matrix R_i(j): the last test of each finished period (SPEC 5)
    transfer = rec.test_returns[done].T if done.any() else np.zeros((0, 0))
    first = rec.train_iteration == 1
    early = rec.train_iteration <= 100
    out = {
        "R_bar_ave": float(rec.r_ave.mean()) if len(rec.r_ave) else math.nan,
        "forgetting": forgetting(transfer) if transfer.size else math.nan,
        "initial_performance": float(rec.train_return[first].mean()) if first.any() else math.nan,
        "generalization": math.nan,
        # mean training return over the first 100 iterations of every task: the area under
        # Fig. 7's curve (how fast a new task is learnt)
        "train_return_first100": float(rec.train_return[early].mean()) if early.any() else math.nan,
        "num_contexts": rec.num_contexts[-1] if rec.num_contexts else math.nan,
        "ari": adjusted_rand_index(rec.true_contexts, rec.contexts) if rec.contexts else math.nan,
        "periods_done": int(done.sum()),
        "iterations_done": len(rec.train_return),
        "episodes_context_detection": math.nan,
        "episodes_policy_learning": len(rec.train_return) * _get(cfg, "algo.batch_episodes", 0),
        "episodes_test_selection": math.nan,
        "episodes_evaluation": math.nan,
    }
    s = rec.summary
    if s is not None:
        out["generalization"] = _nan(s.get("generalization"))
        ep = s.get("episodes", {})
        for k in ("context_detection", "policy_learning", "test_selection", "evaluation"):
            out[f"episodes_{k}"] = _nan(ep.get(k))
        if rec.truncated or not rec.has_mcap:
            for k in ("R_bar_ave", "forgetting", "initial_performance", "ari"):
                out[k] = _nan(s.get(k))
            out["num_contexts"] = _nan(s.get("num_contexts"))
    out["episodes_total"] = (
        out["episodes_context_detection"] + out["episodes_policy_learning"]
        if not math.isnan(out["episodes_context_detection"])
        else math.nan
    )
    return out


#: identifying columns of every tidy table, in this order
ID_COLUMNS = (
    "path",
    "env",
    "method",
    "seed",
    "tasks_seed",
    "protocol",
    "head_init",
    "alpha",
    "sigma",
    "kd_lambda",
    "num_tasks",
    "iterations_per_task",
    "eval_every",
    "eval_episodes",
)


def _ids(rec: RunRecord) -> dict:
    c = rec.config
    return {
        "path": rec.path,
        "env": _get(c, "env.name"),
        "method": _get(c, "method.name"),
        "seed": _get(c, "seed"),
        "tasks_seed": _get(c, "tasks.seed"),
        "protocol": _get(c, "protocol.name"),
        "head_init": _get(c, "head_init.name"),
        "alpha": _nan(_get(c, "context.alpha")),
        "sigma": _nan(_get(c, "context.sigma")),
        "kd_lambda": _nan(_get(c, "method.kd_lambda")),
        "num_tasks": _get(c, "tasks.num_tasks"),
        "iterations_per_task": _get(c, "protocol.iterations_per_task"),
        "eval_every": _get(c, "protocol.eval_every"),
        "eval_episodes": _get(c, "eval.episodes"),
    }
