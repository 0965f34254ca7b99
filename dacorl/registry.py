"""The one list of names: methods (what each is made of), and the pieces they are made of.

Everything that needs a method's name, label, colour or order reads it here: the config
checks, the method builder, the analysis (tables and figures) and the docs. This module
imports no torch, so checking a config before any work stays cheap.

A method is a composition (``docs/extending.md``): a *context model* (where the label z_t of a
task comes from) x a *head layout* (which policy parameters serve context z) x zero or more
*forgetting guards* (each adds a loss term) x the base algorithm (``algo``, from the env).
Its config (``conf/method/<name>.yaml``) names the three pieces; the entry here pins them, so a
run labelled ``dacorl`` is always DaCoRL: a changed composition needs a name of its own.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MethodEntry:
    name: str
    label: str  # in tables and figures
    colour: str  # one colour per method in every figure
    context_model: str  # a key of CONTEXT_MODELS
    heads: str  # a key of HEAD_LAYOUTS
    guards: tuple[str, ...]  # keys of GUARDS, applied in this order
    paper: bool = True  # one of the paper's six methods; False: an ablation
    about: str = ""


HEAD_INITS: tuple[str, ...] = ("random", "random_head", "nearest_head")

#: env families (conf/env/<name>.yaml names one with ``family:``); dacorl.envs builds them
ENV_FAMILIES: dict[str, str] = {
    "navigation": "2-D navigation with a goal and puddles, Types I-III (REINFORCE)",
    "locomotion": "MuJoCo Hopper, HalfCheetah, Ant with a target velocity (PPO)",
}
#: REINFORCE's baselines (``algo.baseline``); dacorl.algos.reinforce applies them
BASELINES: dict[str, str] = {
    "none": "returns-to-go as they are: the paper's REINFORCE (Table IX) and LLIRL's",
    "linear": "minus LLIRL's linear feature baseline, refitted per batch (a named variant)",
}
#: tracking sinks (``tracking.sinks``); dacorl.tracking builds them
SINKS: dict[str, str] = {
    "mcap": "metrics.mcap: the run's canonical record (always written; resume reads it)",
    "rerun": "run.rrd: a rerun recording (off with tracking.rerun=false)",
}

#: context models: where a task's context label comes from
CONTEXT_MODELS: dict[str, str] = {
    "crp": "DaCoRL's incremental CRP mixture over task features (SPEC 2.2)",
    "labels": "the generating-cluster labels (the Oracle is told them)",
    "single": "every task in context 0 (no labels at all)",
    "kmeans": "sequential k-means with K fixed in advance (CDKD)",
    "env_models": "LLIRL's CRP mixture of environment models, one EM step per task",
    "reward_shift": "CRL-Unsup's short-minus-long moving average of training returns",
}
#: head layouts: which parameters act for context z
HEAD_LAYOUTS: dict[str, str] = {
    "single": "one network, one head, for every context",
    "expandable": "a shared trunk, a new head per new context (initialised by head_init)",
    "fixed": "a shared trunk with K heads from the first period (K = the context model's)",
    "networks": "one whole network per context; a new one copies a uniformly chosen one",
}
#: forgetting guards: each adds a loss term and owns its parameters
GUARDS: dict[str, str] = {
    "distill": "KL of every head to its period-start snapshot, weight method.kd_lambda (Eq. 13)",
    "ewc": "EWC: lambda_ewc sum_k F_k (theta - theta*_k)^2; consolidates at each task "
    "boundary (method.ewc_trigger=period) or detected shift (shift)",
}

_ENTRIES = (
    MethodEntry(
        "naive",
        "Naive",
        "#7f7f7f",
        "single",
        "single",
        (),
        about="one network trained on every task in turn",
    ),
    MethodEntry(
        "crlunsup_ewc",
        "CRLUnsup",
        "#9467bd",
        "reward_shift",
        "single",
        ("ewc",),
        about="reward-shift detection + EWC (Lomonaco et al. 2020)",
    ),
    MethodEntry(
        "cdkd",
        "CDKD",
        "#2ca02c",
        "kmeans",
        "fixed",
        ("distill",),
        about="k-means contexts with K given, K heads, distillation (Zhang et al.)",
    ),
    MethodEntry(
        "llirl",
        "LLIRL",
        "#1f77b4",
        "env_models",
        "networks",
        (),
        about="environment-model mixture, a policy per cluster (Wang et al. 2021)",
    ),
    # tab10 colours, DaCoRL red and the Oracle black so the two stand out in every figure
    MethodEntry(
        "dacorl",
        "DaCoRL",
        "#d62728",
        "crp",
        "expandable",
        ("distill",),
        about="CRP contexts, expandable heads, distillation (the paper)",
    ),
    MethodEntry(
        "oracle",
        "DaCoRL (Oracle)",
        "#000000",
        "labels",
        "expandable",
        ("distill",),
        about="DaCoRL told the true labels",
    ),
    # ablations (docs/extending.md): a config each, no code
    MethodEntry(
        "dacorl_no_distill",
        "DaCoRL w/o distillation",
        "#ff9896",
        "crp",
        "expandable",
        (),
        paper=False,
        about="DaCoRL with no forgetting guard",
    ),
    MethodEntry(
        "dacorl_ewc",
        "DaCoRL + EWC",
        "#e377c2",
        "crp",
        "expandable",
        ("ewc",),
        paper=False,
        about="DaCoRL with EWC in place of distillation",
    ),
    MethodEntry(
        "cdkd_no_distill",
        "CDKD w/o distillation",
        "#98df8a",
        "kmeans",
        "fixed",
        (),
        paper=False,
        about="CDKD with no forgetting guard",
    ),
    MethodEntry(
        "llirl_distill",
        "LLIRL + distillation",
        "#aec7e8",
        "env_models",
        "networks",
        ("distill",),
        paper=False,
        about="LLIRL with DaCoRL's distillation guard",
    ),
)
METHODS: dict[str, MethodEntry] = {e.name: e for e in _ENTRIES}
#: the paper's six, in its row order
PAPER_METHODS: tuple[str, ...] = tuple(e.name for e in _ENTRIES if e.paper)
#: the methods told the labels (the paper leaves the Oracle out of "best value" and Tables IV-VIII)
TOLD_LABELS: tuple[str, ...] = ("oracle",)


def register(entry: MethodEntry) -> None:
    """Add a method (e.g. from a plug-in or a test); its pieces must be known names."""
    if entry.name in METHODS and METHODS[entry.name] != entry:
        raise ValueError(f"method {entry.name!r} is already registered differently")
    for key, table, value in (
        ("context_model", CONTEXT_MODELS, entry.context_model),
        ("heads", HEAD_LAYOUTS, entry.heads),
    ):
        if value not in table:
            raise ValueError(f"{entry.name}: {key} must be one of {', '.join(table)}")
    unknown = [g for g in entry.guards if g not in GUARDS]
    if unknown:
        raise ValueError(f"{entry.name}: guards must be among {', '.join(GUARDS)}")
    METHODS[entry.name] = entry


def composition_problem(method_cfg) -> str | None:
    """A one-line reason why a method config is inconsistent with the registry, or None.

    A registered name pins its composition (a run labelled ``dacorl`` is DaCoRL); an
    unregistered name may compose any known pieces (an ad-hoc ablation).
    """
    name = str(method_cfg.name)
    ctx, heads = str(method_cfg.context_model), str(method_cfg.heads)
    guards = tuple(str(g) for g in method_cfg.guards)
    if ctx not in CONTEXT_MODELS:
        return f"method.context_model must be one of {', '.join(CONTEXT_MODELS)} (got {ctx!r})"
    if heads not in HEAD_LAYOUTS:
        return f"method.heads must be one of {', '.join(HEAD_LAYOUTS)} (got {heads!r})"
    for g in guards:
        if g not in GUARDS:
            return f"method.guards must be a list of {', '.join(GUARDS)} (got {g!r})"
    if len(set(guards)) != len(guards):
        return f"method.guards must not repeat a guard (got {list(guards)})"
    entry = METHODS.get(name)
    if entry is not None and (ctx, heads, guards) != (
        entry.context_model,
        entry.heads,
        entry.guards,
    ):
        return (
            f"method.name={name} is {entry.context_model} x {entry.heads} x "
            f"[{', '.join(entry.guards)}]; this config composes {ctx} x {heads} x "
            f"[{', '.join(guards)}]: give it its own name (method.name=<new name>) so its "
            "runs are not labelled as " + name
        )
    return None
