"""The paper's comparative claims, checked on our runs: ``claims.{md,csv}``.

Each claim is a difference of means over learning seeds (DaCoRL minus a rival; a head init
minus another) with a percentile-bootstrap 95% interval (seeds resampled within each group,
fixed generator), beside the paper's difference of its printed means. Verdict: *holds* when
our interval excludes 0 on the paper's side, *opposite* when it excludes 0 on the other side,
*unresolved* when it contains 0 (too few seeds or no real difference), *missing* without runs.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.select import Context
from analysis.stats import BOOTSTRAP_SAMPLES, BOOTSTRAP_SEED
from analysis.style import ENV_LABELS, HEAD_INIT_LABELS, METHOD_LABELS, METHODS, NAVIGATION

#: (metric, which way is better, the paper's table of it, what it measures)
METRICS = (("R_bar_ave", "max", {"navigation": "table1", "mujoco": "table2"},
            "R̄_ave (Tables I, II)"),
           ("forgetting", "min", {"any": "table6"}, "forgetting F (Table VI)"),
           ("initial_performance", "max", {"any": "table4"}, "initial performance (Table IV)"),
           ("generalization", "max", {"any": "table5"}, "generalization (Table V)"))
RIVALS = tuple(m for m in METHODS if m != "dacorl")
#: Fig. 7's claim: nearest-head best, then random-head, then random (pairs: better, worse)
HEAD_INIT_PAIRS = (("nearest_head", "random_head"), ("nearest_head", "random"),
                   ("random_head", "random"))
#: Table III's claim: R̄_ave rises with K_T up to the generating clusters (4), then levels
#: off. Pairs of K_T groups: (better, worse); "5-8" pools every run that ended above 4.
TRUE_K = 4
K_PAIRS = ((str(TRUE_K), "1"), (str(TRUE_K), "2"), (str(TRUE_K), str(TRUE_K - 1)),
           ("5-8", str(TRUE_K)))


def _k_group(k: int) -> str:
    return f"{TRUE_K + 1}-8" if k > TRUE_K else str(k)


def diff_ci(a, b) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its percentile-bootstrap 95% interval."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = float(a.mean() - b.mean())
    if len(a) < 2 or len(b) < 2:
        return d, math.nan, math.nan
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    da = a[rng.integers(0, len(a), (BOOTSTRAP_SAMPLES, len(a)))].mean(axis=1)
    db = b[rng.integers(0, len(b), (BOOTSTRAP_SAMPLES, len(b)))].mean(axis=1)
    lo, hi = np.percentile(da - db, [2.5, 97.5])
    return d, float(lo), float(hi)


def verdict(lo: float, hi: float, paper_sign: float) -> str:
    if math.isnan(lo):
        return "unresolved"
    if lo > 0 or hi < 0:
        ours = 1.0 if lo > 0 else -1.0
        return "holds" if paper_sign == 0 or ours == paper_sign else "opposite"
    return "unresolved"


def _values(runs: pd.DataFrame, metric: str, **eq) -> list[float]:
    """The metric's values over the runs matching every ``key=value`` (none without runs)."""
    if runs.empty:
        return []
    r = runs
    for k, v in eq.items():
        r = r[r[k] == v]
    return r.loc[~r[metric].isna(), metric].tolist()


def _paper_mean(pv: dict, table: str, row: str, env: str) -> float | None:
    v = pv.get(table, {}).get(row, {}).get(env)
    return None if v is None else float(v[0] if isinstance(v, list) else v)


def _compare(va: list[float], vb: list[float], want: float, **row) -> dict:
    """One claim row: ``row``'s fields, n per side, and the difference va - vb with its
    interval and verdict (``want``: the sign the claim expects), or *missing*."""
    row.update(n_a=len(va), n_b=len(vb))
    if not va or not vb:
        return {**row, "diff": math.nan, "lo": math.nan, "hi": math.nan, "verdict": "missing"}
    d, lo, hi = diff_ci(va, vb)
    return {**row, "diff": d, "lo": lo, "hi": hi, "verdict": verdict(lo, hi, want)}


def _paper_diff(pa: float | None, pb: float | None) -> float | None:
    return None if pa is None or pb is None else pa - pb


def build_claims(ctx: Context, pv: dict) -> list[dict]:
    rows = []
    for metric, better, tables, what in METRICS:
        envs = NAVIGATION  # the navigation columns; MuJoCo joins once its runs exist
        runs, protocol = ctx.main_runs(envs)
        sign = 1.0 if better == "max" else -1.0
        table = tables.get("navigation", tables.get("any"))
        for env in envs:
            a = _values(runs, metric, env=env, method="dacorl")
            for rival in RIVALS:
                pd_ = _paper_diff(_paper_mean(pv, table, "dacorl", env),
                                  _paper_mean(pv, table, rival, env))
                # the paper's side: its sign, else "DaCoRL better" for the rivals
                want = float(np.sign(pd_)) if pd_ else sign
                rows.append(_compare(a, _values(runs, metric, env=env, method=rival), want,
                                     claim=what, metric=metric, better=better, env=env,
                                     a="dacorl", b=rival, protocol=protocol, paper_diff=pd_))
    runs, protocol = ctx.head_init_runs(NAVIGATION)
    for env in NAVIGATION:
        for a_h, b_h in HEAD_INIT_PAIRS:
            rows.append(_compare(
                _values(runs, "train_return_first100", env=env, head_init=a_h),
                _values(runs, "train_return_first100", env=env, head_init=b_h), 1.0,
                claim="mean training return, first 100 iterations of each task (Fig. 7)",
                metric="train_return_first100", better="max", env=env, a=a_h, b=b_h,
                protocol=protocol, paper_diff=None))
    runs, protocol = ctx.contexts_runs(NAVIGATION)
    if not runs.empty:
        runs = runs.assign(K_group=[_k_group(int(k)) if k == k else ""
                                    for k in runs["num_contexts"]])
    t3 = pv.get("table3", {})
    for env in NAVIGATION:
        for a_k, b_k in K_PAIRS:
            pd_ = _paper_diff(_paper_k_mean(t3, a_k, env), _paper_k_mean(t3, b_k, env))
            rows.append(_compare(
                _values(runs, "R_bar_ave", env=env, K_group=a_k),
                _values(runs, "R_bar_ave", env=env, K_group=b_k),
                float(np.sign(pd_)) if pd_ else 1.0,
                claim="R̄_ave against the number of contexts K_T (Table III)",
                metric="R_bar_ave", better="max", env=env, a=f"K_T {a_k}", b=f"K_T {b_k}",
                protocol=protocol, paper_diff=pd_))
    return rows


def _paper_k_mean(t3: dict, group: str, env: str) -> float | None:
    """The paper's Table III mean for one K_T, or the mean of its printed rows above TRUE_K."""
    ks = range(TRUE_K + 1, 9) if group.endswith("-8") else [int(group)]
    vals = [v[0] for k in ks if (v := t3.get(str(k), {}).get(env)) is not None]
    return float(np.mean(vals)) if vals else None


def _label(k: str) -> str:
    return METHOD_LABELS.get(k) or HEAD_INIT_LABELS.get(k) or k


def _num(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    s = f"{x:+.2f}"
    return "+0.00" if s == "-0.00" else s


def to_markdown(rows: list[dict]) -> str:
    protocols = sorted({r["protocol"] for r in rows})
    out = ["# The paper's claims on our runs", "",
           "Difference of means over learning seeds (first minus second) with a bootstrap 95% "
           "interval; the paper's difference from its printed means. *holds*: our interval "
           "excludes 0 on the paper's side (where the paper prints no value, e.g. the Oracle's "
           "forgetting: on DaCoRL's better side; for Fig. 7, the paper's ordering nearest-head "
           "> random-head > random); *opposite*: it excludes 0 on the other side; *unresolved*: "
           f"it contains 0. Protocol `{'`, `'.join(protocols)}`; n = runs per side. Table III's "
           "groups are the K_T each DaCoRL run ended with, at any alpha; K_T 5-8 pools the runs "
           "that ended above the 4 generating clusters (the paper: the mean of its rows 5-8).",
           ""]
    for claim in dict.fromkeys(r["claim"] for r in rows):
        mine = [r for r in rows if r["claim"] == claim]
        better = "higher" if mine[0]["better"] == "max" else "lower"
        out += [f"## {claim} ({better} is better)", "",
                "| env | first | second | ours | 95% CI | n | paper | verdict |",
                "|:--|:--|:--|--:|:-:|:-:|--:|:--|"]
        for r in mine:
            ci = "-" if math.isnan(r["lo"]) else f"[{_num(r['lo'])}, {_num(r['hi'])}]"
            out.append(f"| {ENV_LABELS[r['env']]} | {_label(r['a'])} | {_label(r['b'])} | "
                       f"{_num(r['diff'])} | {ci} | {r['n_a']}/{r['n_b']} | "
                       f"{_num(r['paper_diff'])} | {r['verdict']} |")
        counts = {v: sum(r["verdict"] == v for r in mine)
                  for v in ("holds", "opposite", "unresolved", "missing")}
        out += ["", "Verdicts: " + ", ".join(f"{v} {n}" for v, n in counts.items() if n) + ".",
                ""]
    return "\n".join(out)


def to_csv(rows: list[dict]) -> str:
    cols = ["claim", "metric", "better", "env", "a", "b", "protocol", "n_a", "n_b", "diff",
            "lo", "hi", "paper_diff", "verdict"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None or (isinstance(r[k], float) and math.isnan(r[k]))
                        else repr(r[k]) if isinstance(r[k], float) else r[k]) for k in cols})
    return buf.getvalue()


def write_claims(ctx: Context, pv: dict, out: Path) -> list[Path]:
    rows = build_claims(ctx, pv)
    md, cs = out / "claims.md", out / "claims.csv"
    md.write_text(to_markdown(rows))
    cs.write_text(to_csv(rows))
    return [md, cs]
