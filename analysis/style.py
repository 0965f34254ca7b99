"""What every table and figure agrees on: method order, labels, colours; env groups."""

from __future__ import annotations

from dacorl.registry import HEAD_INITS as REGISTRY_HEAD_INITS
from dacorl.registry import METHODS as REGISTRY
from dacorl.registry import PAPER_METHODS, TOLD_LABELS

#: the paper's row order, then the registered ablations; one colour per method in every
#: figure. The registry is the only list of method names.
METHODS: tuple[str, ...] = PAPER_METHODS
ALL_METHODS: tuple[str, ...] = tuple(REGISTRY)
METHOD_LABELS: dict[str, str] = {name: e.label for name, e in REGISTRY.items()}
METHOD_COLORS: dict[str, str] = {name: e.colour for name, e in REGISTRY.items()}
#: the Oracle is given the labels: the paper leaves it out of "best value" and of Tables IV-VIII
BASELINES: tuple[str, ...] = tuple(m for m in METHODS if m not in TOLD_LABELS)
#: line style and marker per method, so that curves drawn on top of each other (DaCoRL and
#: its Oracle often coincide) stay visible; ablations cycle through the same list
_LINES = (
    ("-", "o"),
    ("--", "s"),
    ("-.", "^"),
    (":", "D"),
    ("-", "v"),
    ("--", "P"),
    ("-.", "X"),
    (":", "*"),
)
METHOD_LINES: dict[str, tuple[str, str]] = {
    m: _LINES[i % len(_LINES)] for i, m in enumerate(dict.fromkeys(METHODS + ALL_METHODS))
}

NAVIGATION: tuple[str, ...] = ("navigation_type1", "navigation_type2", "navigation_type3")
MUJOCO: tuple[str, ...] = ("hopper", "halfcheetah", "ant")
ENVS: tuple[str, ...] = NAVIGATION + MUJOCO
ENV_LABELS: dict[str, str] = {
    "navigation_type1": "Type I",
    "navigation_type2": "Type II",
    "navigation_type3": "Type III",
    "hopper": "Hopper",
    "halfcheetah": "HalfCheetah",
    "ant": "Ant",
}

HEAD_INITS: tuple[str, ...] = REGISTRY_HEAD_INITS
HEAD_INIT_LABELS: dict[str, str] = {
    "random": "Random",
    "random_head": "Random Head",
    "nearest_head": "Nearest Head",
}
HEAD_INIT_COLORS: dict[str, str] = {
    "random": "#1f77b4",
    "random_head": "#ff7f0e",
    "nearest_head": "#d62728",
}
HEAD_INIT_LINES: dict[str, tuple[str, str]] = {
    "random": (":", "s"),
    "random_head": ("--", "^"),
    "nearest_head": ("-", "o"),
}
DEFAULT_HEAD_INIT = "nearest_head"

#: preference when runs of several protocols exist for one table: the most faithful first
PROTOCOL_RANK: tuple[str, ...] = ("paper", "quick", "smoke")
#: what each protocol is, said on every table made from it
PROTOCOL_NOTES: dict[str, str] = {
    "paper": "the paper's protocol",
    "quick": "a tenth of the paper's training (100 policy iterations per task) with the "
    "paper's 10 tests per task, not the paper's protocol",
    "smoke": "a few iterations: a pipeline check, not a result",
}

#: runs per cell in the paper ("the average performance over five independent runs", l.488);
#: a cell of ours with another n says its n
PAPER_RUNS = 5

#: Table III / VII / Fig. 9 rows
K_VALUES: tuple[int, ...] = tuple(range(1, 9))
#: Fig. 8 panels, as in the paper
FIG8_K: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 8)

#: the sweep (conf/experiment/<name>.yaml) that produces the runs of an env's main comparison
MAIN_EXPERIMENT: dict[str, str] = {
    **{e: "table1_navigation" for e in NAVIGATION},
    **{e: "table2_mujoco" for e in MUJOCO},
}
TABLE3_EXPERIMENT: dict[str, str] = {
    e: f"table3_contexts_type{i}" for i, e in enumerate(NAVIGATION, start=1)
}
FIG7_EXPERIMENT = "fig7_head_init"
