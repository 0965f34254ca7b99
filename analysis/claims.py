"""The claims ledger: every claim the paper makes about its navigation and MuJoCo results
(Sections V-C to V-E and Appendix C), checked on our runs: ``claims.{md,csv,tex}``.

A *statement* is the paper's sentence (quoted); it stands on one or more *comparisons*, each a
difference of means over learning seeds in one env (or a ratio of stds, a number of contexts,
an alpha range, an episode count), with the paper's own value beside ours. A comparison tested
by several statements appears once. How a comparison is decided:

- **difference** of means, first minus second: Welch's t (seeds are not shared randomness
  between methods: a learning seed drives different random streams in each), or the paired t
  over shared seeds where pairing is justified (Fig. 7's head inits: the same seed explores
  the same features and forms the same contexts, so only the new heads' starting weights
  differ; paired only when the two runs' context assignments are indeed equal). Groups pooling
  several runs of one seed (Table III's K_T 5-8) average them per seed first.
  *Superiority* claims test a difference of 0; *non-inferiority* claims ("comparable", "on a
  par", "gains become minor") test a difference of the margin delta, the largest gap the
  paper itself calls by that word (computed from its tables: :func:`margins`).
- **ratio** of across-seed stds (the paper's "smaller standard deviations", "more stable"):
  the F test of a ratio of 1.
- **K_T**: a one-sample t test of the paper's number of contexts; holds when every run ends
  with it or the interval of the mean K_T lies within 0.5 of it.
- **alpha range** (Table VII): from context detection alone, which trains nothing and is the
  same at every protocol: holds when one range of alpha gives the K_T on every learning seed.
- **counts** (Table VIII): exact episode counts, no test.

Holm's adjustment runs within each family (the paper table a comparison reads) over every
comparison planned in it, runs or not. A verdict (*holds* / *contradicted* / *unresolved*)
comes only from runs at ``protocol=paper``; runs of a shorter protocol give the *shape*
(the same rule applied to them, never called a verdict).
"""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.grids import decades
from analysis.select import Context
from analysis.stats import ALPHA, Estimate, holm, one_sample, paired, std_ratio, welch
from analysis.style import (
    BASELINES,
    ENV_LABELS,
    HEAD_INIT_LABELS,
    METHOD_LABELS,
    MUJOCO,
    NAVIGATION,
    PROTOCOL_RANK,
)

VERDICT_PROTOCOL = "paper"
ENVS = NAVIGATION + MUJOCO
TRUE_K = 4  # the generating clusters of every env
#: the families (Holm runs within each): key -> (title, metric, which way is better)
FAMILIES = {
    "table1": ("R̄_ave, navigation (Table I, Fig. 3)", "R_bar_ave", "max"),
    "table2": ("R̄_ave, MuJoCo (Table II, Fig. 5)", "R_bar_ave", "max"),
    "spread": ("across-seed std of R̄_ave (Tables I, II)", "R_bar_ave", "min"),
    "contexts": ("number of contexts K_T of DaCoRL's runs", "num_contexts", None),
    "table3": ("R̄_ave against K_T (Table III, Fig. 9)", "R_bar_ave", "max"),
    "fig7": ("training return, first 100 iterations of each task (Fig. 7)",
             "train_return_first100", "max"),
    "table4": ("initial performance (Table IV)", "initial_performance", "max"),
    "table5": ("generalization to unseen tasks (Table V)", "generalization", "max"),
    "table6": ("forgetting F (Table VI, Figs. 4, 6)", "forgetting", "min"),
    "table7": ("alpha ranges of context detection (Table VII)", "alpha", None),
    "table8": ("interaction episodes (Table VIII)", "episodes", None),
}
K_GROUPS = ("1", "2", "3", "4", "5-8", "≥9")
#: the K_T of the paper's runs (Section V-D; Fig. 3 and 5 captions)
PAPER_K = {"navigation_type1": 5, "navigation_type2": 6, "navigation_type3": 4,
           "hopper": 4, "halfcheetah": 4, "ant": 4}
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

    nav = [abs(m("table1", "dacorl", "navigation_type3") - m("table1", r, "navigation_type3"))
           for r in ("cdkd", "oracle")]
    mj = [abs(m("table2", "dacorl", e) - m("table2", "oracle", e)) for e in MUJOCO]
    t3 = []
    for e in NAVIGATION:
        hi = [m("table3", str(k), e) for k in range(TRUE_K + 1, 9)]
        hi = [v for v in hi if v is not None]
        if hi:
            t3.append(abs(float(np.mean(hi)) - m("table3", str(TRUE_K), e)))
    return {"navigation": round(max(nav), 2), "mujoco": round(max(mj), 2),
            "table3": round(max(t3), 2)}


def statements(pv: dict) -> list[Statement]:
    """Every claim of Sections V-C to V-E and Appendix C about the results, in the paper's
    order. Explanations (why a method does what it does) are not claims about results."""
    d = margins(pv)
    S = []

    def diff(fam, envs, pairs, sign=1, margin=0.0):
        return tuple(Cmp(fam, e, a, b, sign, margin) for e in envs for a, b in pairs)

    def fam_r(envs):  # R_bar_ave family of an env
        return "table1" if envs[0] in NAVIGATION else "table2"

    def r_ave(envs, pairs, sign=1, margin=0.0):
        out = ()
        for e in envs:
            out += diff(fam_r([e]), [e], pairs, sign, margin)
        return out

    rivals = [("dacorl", b) for b in BASELINES if b != "dacorl"]
    no_detection = ("naive", "crlunsup_ewc")
    S.append(Statement("N1", "V-D, Fig. 3", "it is clear that DaCoRL is significantly "
                       "superior to all baselines in terms of the average test return",
                       r_ave(NAVIGATION, rivals)))
    S.append(Statement("N2", "V-D, Fig. 3", "Naive shows the worst forgetting",
                       diff("table6", NAVIGATION, [(b, "naive") for b in BASELINES
                                                   if b != "naive"], sign=-1)))
    S.append(Statement("N3", "V-D", "CRLUnsup is slightly better than Naive due to the use "
                       "of EWC technique", r_ave(NAVIGATION, [("crlunsup_ewc", "naive")])))
    S.append(Statement("N4", "V-D", "CDKD and LLIRL perform clearly better than the above two "
                       "baselines [Naive, CRLUnsup]",
                       r_ave(NAVIGATION, [(a, b) for a in ("cdkd", "llirl")
                                          for b in no_detection])))
    S.append(Statement("N5", "V-D, Fig. 4", "compared with DaCoRL ..., LLIRL ... has a "
                       "substantially higher degree of forgetting",
                       diff("table6", NAVIGATION, [("llirl", "dacorl")])))
    S.append(Statement("N6", "V-D, Fig. 3", "it is on a par with [Type III] or even "
                       "outperforms [Types I and II] its supervised version [DaCoRL (Oracle)]",
                       diff("table1", NAVIGATION[:2], [("dacorl", "oracle")])
                       + diff("table1", NAVIGATION[2:], [("dacorl", "oracle")],
                              margin=d["navigation"])))
    S.append(Statement("N7", "V-D, Table I", "DaCoRL receives significantly larger or "
                       "comparable average returns than all baselines",
                       r_ave(NAVIGATION, rivals, margin=d["navigation"])))
    S.append(Statement("N8", "V-D, Table I", "it also generally features smaller standard "
                       "deviations in performance than the baselines",
                       tuple(Cmp("spread", e, "dacorl", b, -1, kind="ratio")
                             for e in NAVIGATION for _, b in rivals)))
    S.append(Statement("N9", "V-D", "the numbers of instantiated contexts are K_T=5, K_T=6, "
                       "and K_T=4 for the three types of navigation tasks",
                       tuple(Cmp("contexts", e, "dacorl", kind="kvalue") for e in NAVIGATION)))
    S.append(Statement("M1", "V-D, Fig. 5, Table II", "DaCoRL consistently exhibits better "
                       "... performance than all baseline methods, even in these complex "
                       "dynamic environments", r_ave(MUJOCO, rivals)))
    S.append(Statement("M2", "V-D, Fig. 5, Table II", "[DaCoRL exhibits] more stable "
                       "performance than all baseline methods",
                       tuple(Cmp("spread", e, "dacorl", b, -1, kind="ratio")
                             for e in MUJOCO for _, b in rivals)))
    S.append(Statement("M3", "V-D", "DaCoRL instantiates totally four contexts (K_T=4) for "
                       "each dynamic environment, which is consistent with the given contexts "
                       "in DaCoRL (Oracle)",
                       tuple(Cmp("contexts", e, "dacorl", kind="kvalue") for e in MUJOCO)))
    S.append(Statement("M4", "V-D, Fig. 5", "the learning curves of these two methods are "
                       "largely coincident in all tasks ... [DaCoRL] can achieve comparable "
                       "performance with the case where the task-to-context assignments are "
                       "known in advance",
                       diff("table2", MUJOCO, [("dacorl", "oracle")], margin=d["mujoco"])))
    S.append(Statement("M5", "V-D, Fig. 6", "the forgetting features of DaCoRL and LLIRL in "
                       "this domain ... once again confirms the efficiency of DaCoRL in "
                       "alleviating forgetting", diff("table6", MUJOCO, [("llirl", "dacorl")])))
    S.append(Statement("A1", "V-E 1), Fig. 7", "the initialization by Nearest Head can enable "
                       "DaCoRL to attain a better initial policy and more positive forward "
                       "transfer to the new task",
                       diff("fig7", NAVIGATION, [("nearest_head", "random_head"),
                                                 ("nearest_head", "random")])))
    S.append(Statement("A2", "V-E 1), Fig. 7", "compared with Random initialization, Random "
                       "Head exhibits obvious positive forward transfer on Type I and Type II "
                       "environments", diff("fig7", NAVIGATION[:2], [("random_head", "random")])))
    S.append(Statement("A3", "V-E 1), Fig. 7", "and negative forward transfer on the Type III "
                       "environment", diff("fig7", NAVIGATION[2:], [("random_head", "random")],
                                           sign=-1)))
    S.append(Statement("A4", "V-E 2), Table III", "DaCoRL tends to achieve better performance "
                       "with more contexts instantiated. Meanwhile, maintaining fewer contexts "
                       "means that tasks with large differences may be clustered into the same "
                       "context, leading to more interference",
                       diff("table3", NAVIGATION, [(f"K_T {TRUE_K}", f"K_T {k}")
                                                   for k in range(1, TRUE_K)])))
    S.append(Statement("A5", "V-E 2), Table III", "the performance gains become relatively "
                       "minor when the number of contexts exceeds a certain value",
                       diff("table3", NAVIGATION, [("K_T 5-8", f"K_T {TRUE_K}")],
                            margin=d["table3"])
                       + diff("table3", NAVIGATION, [("K_T 5-8", f"K_T {TRUE_K}")], sign=-1,
                              margin=d["table3"])))
    S.append(Statement("A6", "V-E 2), App. C-A, Table VII", "this hyperparameter is relatively "
                       "insensitive, and all alpha values within the corresponding continuous "
                       "interval can result in the same context instantiation results",
                       tuple(Cmp("table7", e, f"K_T {k}", kind="alpha") for e in NAVIGATION
                             for k in sorted({PAPER_K[e], TRUE_K}))))
    S.append(Statement("A7", "V-E 3), Table IV", "DaCoRL consistently achieves better initial "
                       "startup performance in all experimental dynamic environments",
                       diff("table4", ENVS, rivals)))
    S.append(Statement("A8", "V-E 4), Table V", "DaCoRL features superior generalization "
                       "ability in most unseen tasks compared with all baselines, except on "
                       "Type III navigation tasks, ... still significantly better than other "
                       "three baselines",
                       tuple(c for c in diff("table5", ENVS, rivals)
                             if (c.env, c.b) != ("navigation_type3", "cdkd"))))
    S.append(Statement("A9", "V-E 4), Table V", "[on Type III] its generalization performance "
                       "is slightly inferior to CDKD",
                       diff("table5", NAVIGATION[2:], [("dacorl", "cdkd")], sign=-1)))
    S.append(Statement("A10", "V-E 5), App. C-B, Table VIII", "the sample size needed for "
                       "context detection is extremely modest and trivial [beside policy "
                       "learning]",
                       tuple(Cmp("table8", e, m, kind="count", rule="share") for e in ENVS
                             for m in DETECTING)))
    S.append(Statement("A11", "V-E 5) ii), Table VIII", "the sample efficiency of these three "
                       "methods [CDKD, LLIRL, DaCoRL] is consistent",
                       tuple(Cmp("table8", e, "dacorl", b, kind="count", rule="equal")
                             for e in ENVS for b in ("cdkd", "llirl"))))
    S.append(Statement("A12", "V-E 5) i)", "compared with Naive and CRLUnsup, DaCoRL "
                       "sacrifices a certain degree of sample efficiency, but achieves great "
                       "performance improvement",
                       tuple(Cmp("table8", e, "dacorl", b, kind="count", rule="more")
                             for e in ENVS for b in no_detection)
                       + r_ave(ENVS, [("dacorl", b) for b in no_detection])))
    S.append(Statement("A13", "V-E 5) ii)", "the performance of DaCoRL is also significantly "
                       "better than that of CDKD and LLIRL",
                       r_ave(ENVS, [("dacorl", "cdkd"), ("dacorl", "llirl")])))
    S.append(Statement("C1", "App. C-B", "the performance of the approaches with context "
                       "detection module is significantly better than that of the baselines "
                       "without this module",
                       r_ave(ENVS, [(a, b) for a in DETECTING for b in no_detection])))
    S.append(Statement("C2", "App. C-C 1), Table VI", "[Naive] exhibits the greatest degree "
                       "of forgetting of the learned knowledge throughout the entire training "
                       "process in all tasks",
                       diff("table6", ENVS, [(b, "naive") for b in BASELINES if b != "naive"],
                            sign=-1)))
    S.append(Statement("C3", "App. C-C 2)", "depending in the task, the forgetting metric of "
                       "CRLUnsup varies greatly", ()))
    S.append(Statement("C4", "App. C-C 3)", "the forgetting of LLIRL is generally lower than "
                       "the above two approaches [Naive, CRLUnsup], but it still remains a high "
                       "level in all three types of navigation tasks",
                       diff("table6", ENVS, [("llirl", b) for b in no_detection], sign=-1)
                       + diff("table6", NAVIGATION, [("llirl", "dacorl"), ("llirl", "cdkd")])))
    S.append(Statement("C5", "App. C-C 4)", "[CDKD and DaCoRL's] performance in reducing "
                       "forgetting on all tasks is either best or second best",
                       diff("table6", ENVS, [(a, b) for a in ("dacorl", "cdkd")
                                             for b in ("naive", "crlunsup_ewc", "llirl")],
                            sign=-1)))
    return S


def _canon(c: Cmp) -> Cmp:
    """One comparison, however a statement phrases it: "F(b) > F(a)" is "F(a) < F(b)"."""
    if c.kind == "diff" and c.margin == 0 and c.family not in ("fig7", "table3"):
        # order the pair (DaCoRL first, Naive last), flipping the claimed sign with it
        order = list(FIRST)
        if c.a in order and c.b in order and order.index(c.a) > order.index(c.b):
            return replace(c, a=c.b, b=c.a, sign=-c.sign)
    return c


def comparisons(sts: list[Statement]) -> tuple[list[Cmp], dict[Cmp, list[str]]]:
    """The distinct comparisons of ``sts`` (in first-use order) and the statements citing each.
    A pair claimed both ways (a > b and b > a) stays two comparisons: the paper said both."""
    cited: dict[Cmp, list[str]] = {}
    for s in sts:
        for c in s.cmps:
            cited.setdefault(_canon(c), [])
            if s.sid not in cited[_canon(c)]:
                cited[_canon(c)].append(s.sid)
    fams = list(FAMILIES)
    first = {c: i for i, c in enumerate(cited)}
    return sorted(cited, key=lambda c: (fams.index(c.family), first[c])), cited


# -- the runs behind each comparison -------------------------------------------------------------
def _k_group(k) -> str:
    if k != k:
        return ""
    k = int(k)
    return str(k) if k <= TRUE_K else "5-8" if k <= 8 else "≥9"


class _Runs:
    """The runs of one protocol for each kind of comparison, read once."""

    def __init__(self, ctx: Context, protocol: str):
        c = replace(ctx, protocol=protocol, missing={})
        self.protocol = protocol
        self.main, _ = c.main_runs(ENVS)
        self.head, _ = c.head_init_runs(NAVIGATION)
        k, _ = c.contexts_runs(NAVIGATION)
        if not k.empty:
            k = k.assign(K_group=[_k_group(x) for x in k["num_contexts"]])
        self.k = k

    def any(self) -> bool:
        return not (self.main.empty and self.head.empty and self.k.empty)

    def per_seed(self, cmp: Cmp, who: str) -> dict[int, tuple[float, str]]:
        """seed -> (the metric, averaged over the seed's runs; the runs' context
        assignments) for one side of a comparison."""
        if cmp.family == "fig7":
            r, key = self.head, "head_init"
        elif cmp.family == "table3":
            r, key, who = self.k, "K_group", who.removeprefix("K_T ")
        else:
            r, key = self.main, "method"
        if r.empty:
            return {}
        metric = cmp.metric
        r = r[(r["env"] == cmp.env) & (r[key] == who) & r[metric].notna()]
        out = {}
        for s, g in r.groupby("seed", sort=True):
            assign = ";".join(sorted(set(g["assignments"]))) if "assignments" in g else ""
            out[int(s)] = (float(g[metric].mean()), assign)
        return out

    def finished(self, env: str, method: str) -> pd.DataFrame:
        r = self.main
        if r.empty:
            return r
        return r[(r["env"] == env) & (r["method"] == method) & ~r["partial"]]


def _estimate(cmp: Cmp, runs: _Runs) -> tuple[Estimate | None, str]:
    """The comparison's estimate on ``runs`` and how the seeds were treated."""
    a, b = runs.per_seed(cmp, cmp.a), runs.per_seed(cmp, cmp.b) if cmp.b else {}
    if cmp.kind == "kvalue":
        if not a:
            return None, ""
        return one_sample([v for v, _ in a.values()], float(PAPER_K[cmp.env])), "t"
    if not a or not b:
        return None, ""
    va, vb = [v for v, _ in a.values()], [v for v, _ in b.values()]
    if cmp.kind == "ratio":
        return std_ratio(va, vb), "unpaired"
    shared = sorted(set(a) & set(b))
    if cmp.family == "fig7" and len(shared) >= 2 and \
            all(a[s][1] == b[s][1] and a[s][1] for s in shared):
        return paired([a[s][0] for s in shared], [b[s][0] for s in shared], cmp.null), \
            "paired by seed (same contexts)"
    how = "unpaired" if cmp.family != "fig7" else "unpaired (contexts differ by seed)"
    if cmp.family == "table3":
        how = "unpaired, per-seed means"
    return welch(va, vb, cmp.null), how


def _decide(cmp: Cmp, e: Estimate | None, p_holm: float) -> str:
    if e is None:
        return "no runs"
    if cmp.kind == "kvalue":
        target = PAPER_K[cmp.env]
        if e.n_a < 2:
            return "n < 2"
        if math.isnan(e.p):  # no spread: every run ended with the same K_T
            return "holds" if e.effect == target else "contradicted"
        if p_holm < ALPHA:
            return "contradicted"
        return "holds" if target - 0.5 < e.lo and e.hi < target + 0.5 else "inconclusive"
    if math.isnan(e.p):
        return "n < 2" if min(e.n_a, e.n_b) < 2 else "no spread"
    if p_holm >= ALPHA:
        return "inconclusive"
    if cmp.kind == "ratio":
        return "holds" if e.effect < 1 else "contradicted"
    return "holds" if cmp.sign * (e.effect - cmp.null) > 0 else "contradicted"


def _exact(cmp: Cmp, runs: _Runs, ctx: Context) -> dict:
    """The comparisons decided without a test: alpha ranges, episode counts."""
    if cmp.kind == "alpha":
        k = cmp.a.removeprefix("K_T ")
        by_seed = ctx.intervals.get(cmp.env, {})
        if not by_seed:
            return {"decision": "no runs", "effect": math.nan, "text": "no detection results"}
        spans = [v[k] for v in by_seed.values() if k in v]
        lo = max((s[0] for s in spans), default=math.nan)
        hi = min((s[1] for s in spans), default=math.nan)
        if len(spans) == len(by_seed) and lo <= hi:
            w = decades(lo, hi)
            return {"decision": "holds", "effect": w,
                    "text": f"one range on all {len(by_seed)} seeds, "
                            + ("from alpha = 0" if math.isinf(w) else f"{w:.2f} decades")}
        return {"decision": "contradicted", "effect": math.nan,
                "text": f"no alpha gives it on every seed ({len(spans)} of {len(by_seed)} "
                        "seeds reach it at all)"}
    a = runs.finished(cmp.env, cmp.a)
    if a.empty:
        return {"decision": "no runs", "effect": math.nan, "text": ""}
    if cmp.rule == "share":
        share = (a["episodes_context_detection"] / a["episodes_policy_learning"]).dropna()
        if share.empty:
            return {"decision": "no runs", "effect": math.nan, "text": ""}
        ok = bool((share <= TRIVIAL_SHARE).all())
        bad = bool((share > TRIVIAL_SHARE).all())
        return {"decision": "holds" if ok else "contradicted" if bad else "mixed",
                "effect": float(share.max()),
                "text": f"detection / policy learning at most {100 * share.max():.2f}%"}
    b = runs.finished(cmp.env, cmp.b)
    if b.empty:
        return {"decision": "no runs", "effect": math.nan, "text": ""}
    ta, tb = a["episodes_total"].dropna(), b["episodes_total"].dropna()
    if ta.empty or tb.empty:
        return {"decision": "no runs", "effect": math.nan, "text": ""}
    if cmp.rule == "equal":
        same = set(ta) == set(tb) and len(set(ta)) == 1
        return {"decision": "holds" if same else "contradicted",
                "effect": float(ta.mean() - tb.mean()),
                "text": f"{ta.mean():,.0f} against {tb.mean():,.0f} episodes"}
    more = ta.min() > tb.max()
    return {"decision": "holds" if more else "contradicted" if ta.max() <= tb.min()
            else "mixed", "effect": float(ta.mean() - tb.mean()),
            "text": f"{ta.mean():,.0f} against {tb.mean():,.0f} episodes"}


def _paper_effect(cmp: Cmp, pv: dict) -> float | None:
    def mean_sd(table, row, env):
        v = pv.get(table, {}).get(row, {}).get(env)
        return None if v is None else (float(v[0]), float(v[1]))

    if cmp.kind == "kvalue":
        return float(PAPER_K[cmp.env])
    if cmp.kind in ("alpha", "count"):
        return None
    if cmp.family == "fig7":
        return None  # Fig. 7 is a figure: no printed values
    if cmp.family == "table3":
        def group(g):
            ks = range(TRUE_K + 1, 9) if g == "5-8" else [int(g)]
            vals = [v[0] for k in ks if (v := mean_sd("table3", str(k), cmp.env))]
            return float(np.mean(vals)) if vals else None
        ga, gb = group(cmp.a.removeprefix("K_T ")), group(cmp.b.removeprefix("K_T "))
        return None if ga is None or gb is None else ga - gb
    table = {"table1": "table1", "table2": "table2", "spread": "table1" if cmp.env in NAVIGATION
             else "table2"}.get(cmp.family, cmp.family)
    a, b = mean_sd(table, cmp.a, cmp.env), mean_sd(table, cmp.b, cmp.env)
    if a is None or b is None:
        return None
    if cmp.kind == "ratio":
        return a[1] / b[1] if b[1] > 0 else None
    return a[0] - b[0]


def _paper_agrees(cmp: Cmp, pe: float | None) -> str:
    """Whether the paper's own table bears the claim out ("" where it prints nothing)."""
    if pe is None or cmp.kind in ("kvalue", "alpha", "count"):
        return ""
    if cmp.kind == "ratio":
        return "yes" if pe < 1 else "no"
    # a margin is the largest gap the paper calls by that word: its own value may sit on it
    return "yes" if cmp.sign * (pe - cmp.null) > 0 or (cmp.margin and
                                                       math.isclose(pe, cmp.null)) else "no"


def _shape_protocol(ctx: Context) -> str | None:
    """The protocol that gives shapes: a forced non-paper protocol, else the most faithful
    non-paper protocol present."""
    if ctx.protocol:
        return None if ctx.protocol == VERDICT_PROTOCOL else ctx.protocol
    present = set(ctx.runs["protocol"]) if not ctx.runs.empty else set()
    return next((p for p in PROTOCOL_RANK if p != VERDICT_PROTOCOL and p in present), None)


def _evaluate(cmps: list[Cmp], runs: _Runs | None, ctx: Context) -> list[dict]:
    rows = []
    for c in cmps:
        if c.kind in ("alpha", "count"):
            if runs is None and c.kind == "count":
                rows.append({"decision": "no runs", "effect": math.nan, "text": ""})
                continue
            rows.append(_exact(c, runs, ctx))
            continue
        e, how = (None, "") if runs is None else _estimate(c, runs)
        rows.append({"est": e, "how": how})
    # Holm within each family, over every comparison planned in it
    for fam in FAMILIES:
        idx = [i for i, c in enumerate(cmps) if c.family == fam and "est" in rows[i]]
        p = [rows[i]["est"].p if rows[i]["est"] is not None else math.nan for i in idx]
        for i, q in zip(idx, holm(p), strict=True):
            rows[i]["p_holm"] = q
    for c, r in zip(cmps, rows, strict=True):
        if "est" in r:
            r["decision"] = _decide(c, r["est"], r.get("p_holm", math.nan))
    return rows


def _verdict(decision: str, protocol_has_runs: bool) -> str:
    if decision in ("holds", "contradicted"):
        return decision
    if decision == "no runs":
        return "unresolved: no paper-protocol runs"
    return {"n < 2": "unresolved: fewer than 2 runs a side",
            "inconclusive": "unresolved: not significant after Holm",
            "no spread": "unresolved: no spread to test", "mixed": "unresolved: runs differ"
            }.get(decision, "unresolved")


SHAPE = {"holds": "same way", "contradicted": "other way", "no runs": "no runs"}


def build_ledger(ctx: Context, pv: dict) -> tuple[list[dict], list[dict]]:
    """(statement rows, comparison rows) of the ledger."""
    sts = statements(pv)
    cmps, cited = comparisons(sts)
    paper = _Runs(ctx, VERDICT_PROTOCOL)
    sp = _shape_protocol(ctx)
    shape_runs = _Runs(ctx, sp) if sp else None
    got = _evaluate(cmps, paper, ctx)
    shp = _evaluate(cmps, shape_runs, ctx) if shape_runs else [None] * len(cmps)
    crow = []
    for i, (c, g, s) in enumerate(zip(cmps, got, shp, strict=True), start=1):
        pe = _paper_effect(c, pv)
        row = {"id": f"c{i}", "statements": " ".join(cited[c]), "family": c.family,
               "env": c.env, "kind": c.kind, "a": c.a, "b": c.b, "sign": c.sign,
               "margin": c.margin, "claim": claim_text(c), "paper_effect": pe,
               "paper_agrees": _paper_agrees(c, pe), "protocol": VERDICT_PROTOCOL}
        row.update(_fields(g, ""))
        row["verdict"] = _verdict(g["decision"], paper.any())
        row["shape_protocol"] = sp or ""
        row.update(_fields(s, "shape_") if s is not None else _fields(None, "shape_"))
        row["shape"] = "" if s is None or c.kind == "alpha" else \
            SHAPE.get(s["decision"], "unclear")
        crow.append(row)
    by_id = {c: r for c, r in zip(cmps, crow, strict=True)}
    srow = []
    for st in sts:
        mine = [by_id[_canon(c)] for c in st.cmps]
        srow.append({"sid": st.sid, "where": st.where, "quote": st.quote,
                     "comparisons": " ".join(r["id"] for r in mine),
                     "verdict": _statement_verdict([r["verdict"] for r in mine]),
                     "shape": _statement_shape([r["shape"] for r in mine], sp),
                     "paper_agrees": _paper_summary([r["paper_agrees"] for r in mine])})
    return srow, crow


def claim_text(c: Cmp) -> str:
    a, b = _lab(c.a), _lab(c.b)
    if c.kind == "kvalue":
        return f"K_T = {PAPER_K[c.env]}"
    if c.kind == "alpha":
        return f"one alpha range gives {c.a} on every seed"
    if c.kind == "count":
        return {"share": f"{a}: detection ≤ {100 * TRIVIAL_SHARE:g}% of policy-learning "
                         "episodes",
                "equal": f"{a} = {b} (episodes)", "more": f"{a} > {b} (episodes)"}[c.rule]
    if c.kind == "ratio":
        return f"sd({a}) < sd({b})"
    op = ">" if c.sign > 0 else "<"
    if c.margin:
        op = "≥" if c.sign > 0 else "≤"
        return f"{a} {op} {b} {'-' if c.sign > 0 else '+'} {c.margin:g}"
    return f"{a} {op} {b}"


def _fields(g: dict | None, pre: str) -> dict:
    keys = ("n_a", "n_b", "effect", "lo", "hi", "p", "p_holm", "test", "note")
    out = dict.fromkeys((pre + k for k in keys), None)
    if g is None:
        return out
    e = g.get("est")
    if e is not None:
        out.update({pre + "n_a": e.n_a, pre + "n_b": e.n_b, pre + "effect": e.effect,
                    pre + "lo": e.lo, pre + "hi": e.hi, pre + "p": e.p,
                    pre + "p_holm": g.get("p_holm"),
                    pre + "test": e.method if e.method != "-" else "",
                    pre + "note": g.get("how", "")})
    elif "text" in g:
        out.update({pre + "effect": g["effect"], pre + "note": g["text"]})
    return out


def _statement_verdict(vs: list[str]) -> str:
    if not vs:
        return "unresolved: names no comparison to test"
    n = len(vs)
    bad = sum(v == "contradicted" for v in vs)
    good = sum(v == "holds" for v in vs)
    if bad:
        return f"contradicted ({bad} of {n})"
    if good == n:
        return "holds" if n == 1 else f"holds ({n} of {n})"
    if all(v == "unresolved: no paper-protocol runs" for v in vs):
        return "unresolved: no paper-protocol runs"
    return f"unresolved ({good} of {n} hold)"


def _statement_shape(shapes: list[str], protocol: str | None) -> str:
    shapes = [s for s in shapes if s]  # protocol-free comparisons have no shape
    if not shapes or protocol is None:
        return ""
    c = Counter(shapes)
    parts = [f"{c[k]} {k}" for k in ("same way", "other way", "unclear", "no runs") if c[k]]
    return f"{protocol}: " + ", ".join(parts)


def _paper_summary(agrees: list[str]) -> str:
    c = Counter(a for a in agrees if a)
    if not c:
        return ""
    return "yes" if not c["no"] else f"no ({c['no']} of {sum(c.values())})"


# -- writing -------------------------------------------------------------------------------------
def _num(x, digits: int = 2, signed: bool = True) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    s = f"{x:+.{digits}f}" if signed else f"{x:.{digits}f}"
    return "+0.00" if s == "-0.00" else s


def _p(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return "<0.001" if x < 0.001 else f"{x:.3f}"


def _effect(r: dict, pre: str) -> str:
    eff, lo, hi = r[pre + "effect"], r[pre + "lo"], r[pre + "hi"]
    if r["kind"] in ("alpha", "count"):
        return r[pre + "note"] or "-"
    signed = r["kind"] == "diff"
    s = _num(eff, signed=signed)
    if lo is not None and not (isinstance(lo, float) and math.isnan(lo)):
        s += f" [{_num(lo, signed=signed)}, {_num(hi, signed=signed)}]"
    return s


def _n(r: dict, pre: str) -> str:
    a, b = r[pre + "n_a"], r[pre + "n_b"]
    if a is None:
        return "-"
    return str(a) if r["kind"] == "kvalue" else f"{a}/{b}"


def _paper_cell(r: dict) -> str:
    pe = r["paper_effect"]
    if pe is None:
        return "-"
    if r["kind"] == "kvalue":
        return f"{pe:g}"
    s = _num(pe, signed=r["kind"] == "diff")
    return s + (" (disagrees)" if r["paper_agrees"] == "no" else "")


def header(ctx: Context, pv: dict) -> list[str]:
    d = margins(pv)
    sp = _shape_protocol(ctx)
    return [
        "Every claim the paper makes about its navigation and MuJoCo results (Sections V-C to "
        "V-E, Appendix C), as a row: the paper's words, the comparisons they stand on, our "
        "estimate and a verdict. *Verdicts come only from runs at protocol `paper`*; "
        + (f"runs at protocol `{sp}` give the *shape* (the same rule applied to them: same "
           "way / other way / unclear), never a verdict." if sp else
           "no runs of another protocol are present, so no shapes."),
        "",
        "- **difference** (first minus second, in the metric's units): Welch's t interval, "
        "unpaired, since a learning seed drives different random streams in different methods; "
        "Fig. 7's head inits paired by seed where the two runs formed the same contexts (the "
        "same seed explores the same features, so only the new heads' starting weights differ); "
        "Table III's pooled K_T 5-8 averaged per seed first. Superiority claims test a "
        "difference of 0; non-inferiority claims (≥ b - delta) a difference of delta, the "
        "largest gap the paper calls by the same word: "
        f"\"comparable\" / \"on a par\" {d['navigation']:g} (navigation) and "
        f"{d['mujoco']:g} (MuJoCo), \"relatively minor\" {d['table3']:g} (Table III).",
        "- **ratio** of across-seed stds: the F test of a ratio of 1. **K_T**: the t test of "
        "the paper's count; holds when every run ends with it or the interval of the mean lies "
        "within 0.5 of it. **alpha ranges**: context detection alone (no training: the same at "
        "every protocol). **episodes**: exact counts.",
        f"- **Holm** within each family (the paper table the comparison reads), over every "
        f"comparison planned in it, runs or not; a verdict needs an adjusted p below {ALPHA:g} "
        "on the claimed side (*holds*) or the other (*contradicted*); otherwise *unresolved*, "
        "with the reason. A statement holds when every comparison it stands on holds, and is "
        "contradicted when any is.",
        "- *paper*: the paper's own value of the comparison from its tables (*disagrees*: its "
        "table does not bear out its own sentence). n = seeds per side.",
    ]


def to_markdown(srows: list[dict], crows: list[dict], ctx: Context, pv: dict,
                summary: bool = False) -> str:
    """The ledger: the statements, then every comparison by family (``summary``: the
    statements only, pointing to claims.md for the comparisons)."""
    sp = _shape_protocol(ctx)
    out = ["# The paper's claims, ledger", ""] + header(ctx, pv) + [""]
    counts = Counter(r["verdict"].split(" (")[0].split(":")[0] for r in srows)
    out += ["## Statements", "",
            "Verdicts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f" (of "
            f"{len(srows)} statements; {len(crows)} comparisons).", "",
            "| id | where | the paper says | comparisons | verdict | its own table | shape |",
            "|:--|:--|:--|:--|:--|:--|:--|"]
    for r in srows:
        out.append(f"| {r['sid']} | {r['where']} | \"{r['quote']}\" | {_span(r['comparisons'])} "
                   f"| {r['verdict']} | {r['paper_agrees'] or '-'} | {r['shape'] or '-'} |")
    if summary:
        return "\n".join(out + ["", "Every comparison (c1, c2, ...), with its estimate, interval, "
                                "test and Holm-adjusted p: claims.md and claims.csv."]) + "\n"
    for fam, (title, _, better) in FAMILIES.items():
        mine = [r for r in crows if r["family"] == fam]
        if not mine:
            continue
        way = {"max": " (higher is better)", "min": " (lower is better)"}.get(better, "")
        out += ["", f"## {title}{way}", "",
                f"| id | statements | env | claim | paper | n | ours (paper protocol) | test | "
                f"Holm p | verdict | n ({sp or '-'}) | {sp or '-'} | shape |",
                "|:--|:--|:--|:--|--:|:-:|:--|:--|--:|:--|:-:|:--|:--|"]
        for r in mine:
            out.append(" | ".join([
                f"| {r['id']}", r["statements"], ENV_LABELS.get(r["env"], r["env"]), r["claim"],
                _paper_cell(r), _n(r, ""), _effect(r, ""),
                (r["test"] or "") + (f", {r['note']}" if r["note"] and r["kind"] == "diff"
                                     and r["test"] else ""),
                _p(r["p_holm"]), r["verdict"], _n(r, "shape_"), _effect(r, "shape_"),
                (r["shape"] or "-") + " |"]))
    return "\n".join(out) + "\n"


def _span(ids: str) -> str:
    """c1 c2 c3 c7 -> c1-c3, c7."""
    nums = [int(x[1:]) for x in ids.split()]
    if not nums:
        return "-"
    parts, start = [], nums[0]
    for a, b in zip(nums, nums[1:] + [None], strict=True):
        if b != a + 1:
            parts.append(f"c{start}" if start == a else f"c{start}-c{a}")
            start = b
    return ", ".join(parts)


CSV_COLUMNS = ("id", "statements", "family", "env", "kind", "a", "b", "sign", "margin", "claim",
               "paper_effect", "paper_agrees", "protocol", "n_a", "n_b", "effect", "lo", "hi",
               "p", "p_holm", "test", "note", "verdict", "shape_protocol", "shape_n_a",
               "shape_n_b", "shape_effect", "shape_lo", "shape_hi", "shape_p", "shape_p_holm",
               "shape_test", "shape_note", "shape")
STATEMENT_COLUMNS = ("sid", "where", "quote", "comparisons", "verdict", "paper_agrees", "shape")


def _cell(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    return repr(float(x)) if isinstance(x, float | np.floating) else str(x)


def to_csv(srows: list[dict], crows: list[dict]) -> str:
    """The comparisons, one per line; then the statements (a second header, ``sid``...)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in crows:
        w.writerow([_cell(r[k]) for k in CSV_COLUMNS])
    return buf.getvalue()


def statements_csv(srows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(STATEMENT_COLUMNS)
    for r in srows:
        w.writerow([r[k] for k in STATEMENT_COLUMNS])
    return buf.getvalue()


def _tex(s: str) -> str:
    for a, b in (("\\", "\\textbackslash{}"), ("&", "\\&"), ("%", "\\%"), ("_", "\\_"),
                 ("#", "\\#"), ("≥", "$\\geq$"), ("≤", "$\\leq$"), ("R̄_ave", "$\\bar{R}_{ave}$"),
                 ("K\\_T", "$K_T$"), ("…", "\\ldots{}"), ("<0.001", "$<$0.001")):
        s = s.replace(a, b)
    return s


def to_latex(srows: list[dict], crows: list[dict], ctx: Context) -> str:
    sp = _shape_protocol(ctx)
    lines = ["% The claims ledger, generated by `python -m analysis tables`.",
             "% Needs \\usepackage{booktabs,longtable}.",
             "\\begin{longtable}{p{0.04\\linewidth}p{0.13\\linewidth}p{0.42\\linewidth}"
             "p{0.18\\linewidth}p{0.14\\linewidth}}",
             "\\caption{The paper's claims about its results, with our verdicts (protocol "
             "paper only) and the shape at protocol " + _tex(sp or "-") + ".}"
             "\\label{tab:claims}\\\\",
             "\\toprule", "id & where & the paper says & verdict & shape \\\\", "\\midrule",
             "\\endhead"]
    for r in srows:
        lines.append(" & ".join(_tex(x) for x in (r["sid"], r["where"], f"``{r['quote']}''",
                                                    r["verdict"], r["shape"] or "-"))
                     + " \\\\")
    lines += ["\\bottomrule", "\\end{longtable}", "",
              "\\begin{longtable}{lllllll}",
              "\\caption{The comparisons behind the claims (difference: first minus second, "
              "Welch or paired t; Holm within each family).}\\label{tab:claims:comparisons}\\\\",
              "\\toprule", "id & env & claim & paper & ours [95\\% CI] & Holm $p$ & verdict "
              "\\\\", "\\midrule", "\\endhead"]
    for r in crows:
        lines.append(" & ".join(_tex(x) for x in (
            r["id"], ENV_LABELS.get(r["env"], r["env"]), r["claim"], _paper_cell(r),
            _effect(r, ""), _p(r["p_holm"]), r["verdict"])) + " \\\\")
    lines += ["\\bottomrule", "\\end{longtable}", ""]
    return "\n".join(lines)


def build_claims(ctx: Context, pv: dict) -> list[dict]:
    """The comparison rows (as before the ledger had statements)."""
    return build_ledger(ctx, pv)[1]


def write_claims(ctx: Context, pv: dict, out: Path) -> list[Path]:
    srows, crows = build_ledger(ctx, pv)
    files = {"claims.md": to_markdown(srows, crows, ctx, pv),
             "claims_summary.md": to_markdown(srows, crows, ctx, pv, summary=True),
             "claims.csv": to_csv(srows, crows),
             "claims_statements.csv": statements_csv(srows),
             "claims.tex": to_latex(srows, crows, ctx)}
    for name, text in files.items():
        (out / name).write_text(text)
    return [out / n for n in files]
