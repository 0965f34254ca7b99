"""What every table and figure agrees on: method order, labels, colours; env groups."""

from __future__ import annotations

#: the paper's row order; one colour per method in every figure
METHODS: tuple[str, ...] = ("naive", "crlunsup_ewc", "cdkd", "llirl", "dacorl", "oracle")
METHOD_LABELS: dict[str, str] = {
    "naive": "Naive", "crlunsup_ewc": "CRLUnsup", "cdkd": "CDKD", "llirl": "LLIRL",
    "dacorl": "DaCoRL", "oracle": "DaCoRL (Oracle)",
}
# tab10 colours, DaCoRL red and the Oracle black so the two stand out in every figure
METHOD_COLORS: dict[str, str] = {
    "naive": "#7f7f7f", "crlunsup_ewc": "#9467bd", "cdkd": "#2ca02c", "llirl": "#1f77b4",
    "dacorl": "#d62728", "oracle": "#000000",
}
#: the Oracle is given the labels: the paper leaves it out of "best value" and of Tables IV-VIII
BASELINES: tuple[str, ...] = METHODS[:5]

NAVIGATION: tuple[str, ...] = ("navigation_type1", "navigation_type2", "navigation_type3")
MUJOCO: tuple[str, ...] = ("hopper", "halfcheetah", "ant")
ENVS: tuple[str, ...] = NAVIGATION + MUJOCO
ENV_LABELS: dict[str, str] = {
    "navigation_type1": "Type I", "navigation_type2": "Type II", "navigation_type3": "Type III",
    "hopper": "Hopper", "halfcheetah": "HalfCheetah", "ant": "Ant",
}

HEAD_INITS: tuple[str, ...] = ("random", "random_head", "nearest_head")
HEAD_INIT_LABELS: dict[str, str] = {"random": "Random", "random_head": "Random Head",
                                    "nearest_head": "Nearest Head"}
HEAD_INIT_COLORS: dict[str, str] = {"random": "#1f77b4", "random_head": "#ff7f0e",
                                    "nearest_head": "#d62728"}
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

#: Table III / VII / Fig. 9 rows
K_VALUES: tuple[int, ...] = tuple(range(1, 9))
#: Fig. 8 panels, as in the paper
FIG8_K: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 8)

#: the sweep (conf/experiment/<name>.yaml) that produces the runs of an env's main comparison
MAIN_EXPERIMENT: dict[str, str] = {**{e: "table1_navigation" for e in NAVIGATION},
                                   **{e: "table2_mujoco" for e in MUJOCO}}
TABLE3_EXPERIMENT: dict[str, str] = {e: f"table3_contexts_type{i}"
                                     for i, e in enumerate(NAVIGATION, start=1)}
FIG7_EXPERIMENT = "fig7_head_init"
