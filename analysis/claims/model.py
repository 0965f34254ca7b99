"""The ledger's vocabulary: the families Holm runs within, the paper's K_T, a comparison
(:class:`Cmp`) and a statement (:class:`Statement`), and the non-inferiority margins the paper's
own tables imply (:func:`margins`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.style import HEAD_INIT_LABELS, METHOD_LABELS, MUJOCO, NAVIGATION

VERDICT_PROTOCOL = "paper"
ENVS = NAVIGATION + MUJOCO
TRUE_K = 4  # the generating clusters of every env
#: the families (Holm runs within each): key -> (title, metric, which way is better)
FAMILIES = {
    "table1": ("R̄_ave, navigation (Table I, Fig. 3)", "R_bar_ave", "max"),
    "table2": ("R̄_ave, MuJoCo (Table II, Fig. 5)", "R_bar_ave", "max"),
    "spread": ("across-seed std of R̄_ave (Tables I, II)", "R_bar_ave", "min"),
    "contexts": ("number of contexts K_T DaCoRL forms (detection alone)", "num_contexts", None),
    "table3": ("R̄_ave against K_T (Table III, Fig. 9)", "R_bar_ave", "max"),
    "fig7": (
        "training return, first 100 iterations of each task (Fig. 7)",
        "train_return_first100",
        "max",
    ),
    "table4": ("initial performance (Table IV)", "initial_performance", "max"),
    "table5": ("generalization to unseen tasks (Table V)", "generalization", "max"),
    "table6": ("forgetting F (Table VI, Figs. 4, 6)", "forgetting", "min"),
    "table7": ("alpha ranges of context detection (Table VII)", "alpha", None),
    "table8": ("interaction episodes (Table VIII)", "episodes", None),
}
K_GROUPS = ("1", "2", "3", "4", "5-8", "≥9")
#: the K_T of the paper's runs (Section V-D; Fig. 3 and 5 captions)
PAPER_K = {
    "navigation_type1": 5,
    "navigation_type2": 6,
    "navigation_type3": 4,
    "hopper": 4,
    "halfcheetah": 4,
    "ant": 4,
}
#: "trivial": context detection at most this share of the policy-learning episodes
TRIVIAL_SHARE = 0.01
DETECTING = ("cdkd", "llirl", "dacorl")
#: which method of a pair is named first
FIRST = ("dacorl", "oracle", "llirl", "cdkd", "crlunsup_ewc", "naive")


@dataclass(frozen=True)
class Cmp:
    """One comparison: the claim is ``sign * (a - b) > -margin`` (kind "diff"), or the kind's
    own rule (ratio, kvalue, alpha, count)."""

    family: str
    env: str
    a: str
    b: str = ""
    sign: int = 1  # +1: a above b; -1: a below b
    margin: float = 0.0  # > 0: a non-inferiority claim
    kind: str = "diff"  # diff | ratio | kvalue | alpha | count
    rule: str = ""  # count: share | equal | more

    @property
    def metric(self) -> str:
        return FAMILIES[self.family][1]

    @property
    def null(self) -> float:
        return -self.sign * self.margin


@dataclass(frozen=True)
class Statement:
    sid: str
    where: str
    quote: str
    cmps: tuple[Cmp, ...]


def _lab(x: str) -> str:
    if x.startswith("K_T"):
        return x
    return METHOD_LABELS.get(x) or HEAD_INIT_LABELS.get(x) or x


def margins(pv: dict) -> dict[str, float]:
    """The non-inferiority margins: the largest gap the paper calls "comparable" / "on a par"
    (navigation: DaCoRL against CDKD and against its Oracle on Type III; MuJoCo: DaCoRL
    against its Oracle, "largely coincident") or "relatively minor" (Table III: K_T 5-8
    against K_T 4)."""

    def m(t, row, env):
        v = pv.get(t, {}).get(row, {}).get(env)
        return None if v is None else float(v[0])

    nav = [
        abs(m("table1", "dacorl", "navigation_type3") - m("table1", r, "navigation_type3"))
        for r in ("cdkd", "oracle")
    ]
    mj = [abs(m("table2", "dacorl", e) - m("table2", "oracle", e)) for e in MUJOCO]
    t3 = []
    for e in NAVIGATION:
        hi = [m("table3", str(k), e) for k in range(TRUE_K + 1, 9)]
        hi = [v for v in hi if v is not None]
        if hi:
            t3.append(abs(float(np.mean(hi)) - m("table3", str(TRUE_K), e)))
    return {
        "navigation": round(max(nav), 2),
        "mujoco": round(max(mj), 2),
        "table3": round(max(t3), 2),
    }
