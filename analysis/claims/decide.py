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
  with it or the interval of the mean K_T lies within 0.5 of it. The K_T are those of context
  detection alone on learning seeds 0-4 (a run forms exactly these at any protocol:
  claims/contexts.py), or the runs' where no current detection record exists.
- **alpha range** (Table VII): from context detection alone, which trains nothing and is the
  same at every protocol: holds when one range of alpha gives the K_T on every learning seed.
- **counts** (Table VIII): exact episode counts, no test.

Holm's adjustment runs within each family (the paper table a comparison reads) over every
comparison planned in it, runs or not. A verdict (*holds* / *contradicted* / *unresolved*)
comes only from runs at ``protocol=paper``; runs of a shorter protocol give the *shape*
(the same rule applied to them, never called a verdict).
"""

from __future__ import annotations

import math
from dataclasses import replace

import pandas as pd

from analysis.claims.contexts import detected_contexts
from analysis.claims.model import (
    ENVS,
    FAMILIES,
    PAPER_K,
    TRIVIAL_SHARE,
    TRUE_K,
    VERDICT_PROTOCOL,
    Cmp,
)
from analysis.grids import decades
from analysis.select import Context
from analysis.stats import ALPHA, Estimate, holm, one_sample, paired, std_ratio, welch
from analysis.style import NAVIGATION, PROTOCOL_RANK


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
        # K_T claims: detection alone gives a run's K_T at any protocol (claims/contexts.py)
        self.detected = detected_contexts(ctx.defaults) if protocol == VERDICT_PROTOCOL else {}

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
        found = runs.detected.get(cmp.env)
        if found:
            ks = [float(k) for _, k in sorted(found.items())]
            how = f"t; detection alone, learning seeds {min(found)}-{max(found)}"
            return one_sample(ks, float(PAPER_K[cmp.env])), how
        if not a:
            return None, ""
        return one_sample([v for v, _ in a.values()], float(PAPER_K[cmp.env])), "t"
    if not a or not b:
        return None, ""
    va, vb = [v for v, _ in a.values()], [v for v, _ in b.values()]
    if cmp.kind == "ratio":
        return std_ratio(va, vb), "unpaired"
    shared = sorted(set(a) & set(b))
    if (
        cmp.family == "fig7"
        and len(shared) >= 2
        and all(a[s][1] == b[s][1] and a[s][1] for s in shared)
    ):
        return paired(
            [a[s][0] for s in shared], [b[s][0] for s in shared], cmp.null
        ), "paired by seed (same contexts)"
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
            return {
                "decision": "holds",
                "effect": w,
                "text": f"one range on all {len(by_seed)} seeds, "
                + ("from alpha = 0" if math.isinf(w) else f"{w:.2f} decades"),
            }
        return {
            "decision": "contradicted",
            "effect": math.nan,
            "text": f"no alpha gives it on every seed ({len(spans)} of {len(by_seed)} "
            "seeds reach it at all)",
        }
    a = runs.finished(cmp.env, cmp.a)
    if a.empty:
        return {"decision": "no runs", "effect": math.nan, "text": ""}
    if cmp.rule == "share":
        share = (a["episodes_context_detection"] / a["episodes_policy_learning"]).dropna()
        if share.empty:
            return {"decision": "no runs", "effect": math.nan, "text": ""}
        ok = bool((share <= TRIVIAL_SHARE).all())
        bad = bool((share > TRIVIAL_SHARE).all())
        return {
            "decision": "holds" if ok else "contradicted" if bad else "mixed",
            "effect": float(share.max()),
            "text": f"detection / policy learning at most {100 * share.max():.2f}%",
        }
    b = runs.finished(cmp.env, cmp.b)
    if b.empty:
        return {"decision": "no runs", "effect": math.nan, "text": ""}
    ta, tb = a["episodes_total"].dropna(), b["episodes_total"].dropna()
    if ta.empty or tb.empty:
        return {"decision": "no runs", "effect": math.nan, "text": ""}
    if cmp.rule == "equal":
        same = set(ta) == set(tb) and len(set(ta)) == 1
        return {
            "decision": "holds" if same else "contradicted",
            "effect": float(ta.mean() - tb.mean()),
            "text": f"{ta.mean():,.0f} against {tb.mean():,.0f} episodes",
        }
    more = ta.min() > tb.max()
    return {
        "decision": "holds" if more else "contradicted" if ta.max() <= tb.min() else "mixed",
        "effect": float(ta.mean() - tb.mean()),
        "text": f"{ta.mean():,.0f} against {tb.mean():,.0f} episodes",
    }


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
    return {
        "n < 2": "unresolved: fewer than 2 runs a side",
        "inconclusive": "unresolved: not significant after Holm",
        "no spread": "unresolved: no spread to test",
        "mixed": "unresolved: runs differ",
    }.get(decision, "unresolved")


SHAPE = {"holds": "same way", "contradicted": "other way", "no runs": "no runs"}
