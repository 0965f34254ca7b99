"""The claims ledger of analysis/claims/: what it lists, how it decides, what it refuses."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from analysis.claims import (
    FAMILIES,
    build_ledger,
    comparisons,
    margins,
    statements,
    to_csv,
    to_latex,
    to_markdown,
)
from analysis.select import Context
from analysis.table_model import load_paper_values

PV = load_paper_values()
DEFAULTS = {
    e: {"context": {"alpha": 0.5, "sigma": 0.1}, "tasks": {"seed": 0, "num_tasks": 50}}
    for e in (
        "navigation_type1",
        "navigation_type2",
        "navigation_type3",
        "hopper",
        "halfcheetah",
        "ant",
    )
}


def _runs(rows):
    base = {
        "tasks_seed": 0,
        "protocol": "paper",
        "head_init": "nearest_head",
        "alpha": 0.5,
        "partial": False,
        "forgetting": 0.0,
        "initial_performance": 0.0,
        "generalization": 0.0,
        "train_return_first100": 0.0,
        "num_contexts": 4,
        "num_tasks": 50,
        "assignments": "0 1 2 3",
        "episodes_context_detection": 800.0,
        "episodes_policy_learning": 800_000.0,
        "episodes_total": 800_800.0,
    }
    return pd.DataFrame([{**base, **r} for r in rows])


def _ledger(rows):
    ctx = Context(runs=_runs(rows), defaults=DEFAULTS, intervals={})
    s, c = build_ledger(ctx, PV)
    return {r["sid"]: r for r in s}, c


def _find(crows, family, env, a, b):
    return next(
        r
        for r in crows
        if r["family"] == family
        and r["env"] == env
        and {r["a"], r["b"]} == {a, b}
        and r["kind"] == "diff"
        and not r["margin"]
    )


def test_every_section_of_the_paper_has_its_statements():
    sts = statements(PV)
    sids = [s.sid for s in sts]
    assert len(sids) == len(set(sids))
    wheres = " ".join(s.where for s in sts)
    for part in (
        "V-D",
        "V-E 1)",
        "V-E 2)",
        "V-E 3)",
        "V-E 4)",
        "V-E 5)",
        "App. C-A",
        "App. C-B",
        "App. C-C",
        "Fig. 3",
        "Fig. 4",
        "Fig. 5",
        "Fig. 6",
        "Fig. 7",
        "Table III",
        "Table IV",
        "Table V",
        "Table VII",
        "Table VIII",
    ):
        assert part in wheres, part
    cmps, cited = comparisons(sts)
    assert len(cmps) == len(set(cmps)) and all(c.family in FAMILIES for c in cmps)
    # the same comparison claimed by two statements is one row: "F(Naive) > F(LLIRL)" (C2)
    # is "F(LLIRL) < F(Naive)" (C4)
    naive_llirl = [
        c
        for c in cmps
        if c.family == "table6" and c.env == "hopper" and {c.a, c.b} == {"naive", "llirl"}
    ]
    assert len(naive_llirl) == 1 and {"C2", "C4"} <= set(cited[naive_llirl[0]])
    # Fig. 7 as the paper states it: random head below random on Type III, above on I and II
    fig7 = {(c.env, c.a, c.b): c.sign for c in cmps if c.family == "fig7"}
    assert fig7[("navigation_type3", "random_head", "random")] == -1
    assert fig7[("navigation_type1", "random_head", "random")] == 1


def test_margins_are_the_gaps_the_paper_calls_comparable():
    d = margins(PV)
    assert d["navigation"] == pytest.approx(0.88)  # Type III: DaCoRL -19.58, Oracle -20.46
    assert d["mujoco"] == pytest.approx(1.91)  # Ant: DaCoRL 52.18, Oracle 54.09
    assert d["table3"] == pytest.approx(2.03)  # Type II: K_T 6-7 against 4


def _nav(method, values, env="navigation_type1", **kw):
    return [
        {
            "path": f"{method}{env}{s}{kw.get('protocol', '')}",
            "env": env,
            "method": method,
            "seed": s,
            "R_bar_ave": v,
            **kw,
        }
        for s, v in enumerate(values)
    ]


def test_verdicts_come_from_paper_runs_with_welch_and_holm():
    rows = (
        _nav("dacorl", [-12.0, -12.3, -11.8, -12.1, -11.9])
        + _nav("naive", [-20.0, -21.0, -19.5, -20.6, -20.2])
        + _nav("cdkd", [-12.2, -11.7, -12.5, -12.0, -11.6])
    )
    sts, crows = _ledger(rows)
    naive = _find(crows, "table1", "navigation_type1", "dacorl", "naive")
    assert naive["verdict"] == "holds" and naive["test"] == "Welch t"
    assert naive["effect"] == pytest.approx(8.24) and naive["lo"] < 8.24 < naive["hi"]
    assert naive["p_holm"] >= naive["p"]  # adjusted within its family
    cdkd = _find(crows, "table1", "navigation_type1", "dacorl", "cdkd")
    assert cdkd["verdict"] == "unresolved: not significant after Holm"
    other = _find(crows, "table1", "navigation_type2", "dacorl", "naive")
    assert other["verdict"] == "unresolved: no paper-protocol runs"
    # N1 needs all twelve comparisons: some hold, none contradicted
    assert sts["N1"]["verdict"].startswith("unresolved (1 of 12 hold)")
    assert sts["C3"]["verdict"] == "unresolved: names no comparison to test"


def test_a_contradiction_needs_the_other_side_after_holm():
    rows = _nav("crlunsup_ewc", [-30.0, -30.5, -29.8, -30.2, -30.1]) + _nav(
        "naive", [-20.0, -21.0, -19.5, -20.6, -20.2]
    )
    sts, crows = _ledger(rows)
    r = _find(crows, "table1", "navigation_type1", "crlunsup_ewc", "naive")
    assert r["verdict"] == "contradicted" and r["effect"] < 0
    assert sts["N3"]["verdict"] == "contradicted (1 of 3)"
    # the paper's own Table I has CRLUnsup below Naive on Type I too
    assert r["paper_agrees"] == "no"


def test_quick_runs_give_shapes_never_verdicts():
    rows = _nav("dacorl", [-12.0, -12.3, -11.8, -12.1, -11.9], protocol="quick") + _nav(
        "naive", [-20.0, -21.0, -19.5, -20.6, -20.2], protocol="quick"
    )
    sts, crows = _ledger(rows)
    r = _find(crows, "table1", "navigation_type1", "dacorl", "naive")
    assert r["verdict"] == "unresolved: no paper-protocol runs"
    assert r["shape_protocol"] == "quick" and r["shape"] == "same way"
    assert r["shape_effect"] == pytest.approx(8.24)
    assert all(
        not s["verdict"].startswith(("holds", "contradicted")) or s["sid"] == "A6"
        for s in sts.values()
    )


def test_non_inferiority_uses_the_margin():
    # DaCoRL 0.3 below its Oracle on Type III, tightly: within the 0.88 the paper calls "on a par"
    env = "navigation_type3"
    rows = _nav("dacorl", [-20.3, -20.35, -20.25, -20.3, -20.32], env) + _nav(
        "oracle", [-20.0, -20.05, -19.95, -20.0, -20.02], env
    )
    _, crows = _ledger(rows)
    par = next(
        r
        for r in crows
        if r["family"] == "table1" and r["env"] == env and r["b"] == "oracle" and r["margin"]
    )
    assert par["claim"] == "DaCoRL ≥ DaCoRL (Oracle) - 0.88"
    assert par["effect"] == pytest.approx(-0.3, abs=0.01) and par["verdict"] == "holds"


def test_head_inits_are_paired_by_seed_when_the_contexts_agree():
    rows = []
    for s in range(4):
        base = -40.0 + 3 * s  # a seed effect that pairing removes
        for h, off in (("nearest_head", 0.5), ("random_head", 0.0), ("random", -3.0)):
            rows.append(
                {
                    "path": f"{h}{s}",
                    "env": "navigation_type1",
                    "method": "dacorl",
                    "seed": s,
                    "head_init": h,
                    "R_bar_ave": -20.0,
                    "train_return_first100": base + off * (1 + 0.1 * s),
                    "assignments": f"0 1 2 {s}",
                }
            )
    _, crows = _ledger(rows)
    r = _find(crows, "fig7", "navigation_type1", "nearest_head", "random_head")
    assert r["test"].startswith("paired t") and r["verdict"] == "holds"
    # different contexts for one seed: no pairing
    rows[0]["assignments"] = "0 0 0 0"
    _, crows = _ledger(rows)
    r = _find(crows, "fig7", "navigation_type1", "nearest_head", "random_head")
    assert r["test"] == "Welch t" and "contexts differ" in r["note"]


def test_table3_groups_are_exact_and_count_one_run_per_seed_and_assignment():
    rows = []
    for s in range(3):
        rows.append(
            {
                "path": f"k4{s}",
                "env": "navigation_type1",
                "method": "dacorl",
                "seed": s,
                "alpha": 0.5,
                "num_contexts": 4,
                "R_bar_ave": -15.0 - s / 10,
                "assignments": f"0 1 2 3 {s}",
            }
        )
        # the same assignment at another alpha, a hair apart: the same experiment
        rows.append(
            {
                "path": f"k4b{s}",
                "env": "navigation_type1",
                "method": "dacorl",
                "seed": s,
                "alpha": 0.6,
                "num_contexts": 4,
                "R_bar_ave": -15.01 - s / 10,
                "assignments": f"0 1 2 3 {s}",
            }
        )
        rows.append(
            {
                "path": f"k6{s}",
                "env": "navigation_type1",
                "method": "dacorl",
                "seed": s,
                "alpha": 0.8,
                "num_contexts": 6,
                "R_bar_ave": -15.5,
                "assignments": f"0 1 2 3 4 5 {s}",
            }
        )
        rows.append(
            {
                "path": f"k12{s}",
                "env": "navigation_type1",
                "method": "dacorl",
                "seed": s,
                "alpha": 0.9,
                "num_contexts": 12,
                "R_bar_ave": -40.0,
                "assignments": f"0 1 2 3 4 5 6 7 8 9 10 11 {s}",
            }
        )
    ctx = Context(runs=_runs(rows), defaults=DEFAULTS, intervals={})
    runs, _ = ctx.contexts_runs(["navigation_type1"])
    assert sorted(runs["path"]) == sorted(f"k{k}{s}" for k in (4, 6, 12) for s in range(3))
    _, crows = build_ledger(ctx, PV)
    beyond = next(
        r for r in crows if r["family"] == "table3" and r["a"] == "K_T 5-8" and r["sign"] == 1
    )
    # the K_T 12 runs are not in 5-8: -15.5 against -15.1, not dragged down to -40
    assert beyond["n_a"] == 3 and beyond["effect"] == pytest.approx(-0.4)


def test_alpha_insensitivity_is_read_off_detection_alone():
    iv = {
        "navigation_type1": {
            "0": {"4": [1e-7, 1e-4], "5": [2e-4, 8e-4]},
            "1": {"4": [2e-6, 2e-4], "5": [9e-4, 1e-3]},
        }
    }
    ctx = Context(runs=_runs([]), defaults=DEFAULTS, intervals=iv)
    _, crows = build_ledger(ctx, PV)
    got = {r["a"]: r for r in crows if r["family"] == "table7" and r["env"] == "navigation_type1"}
    assert got["K_T 4"]["verdict"] == "holds"
    assert got["K_T 4"]["effect"] == pytest.approx(math.log10(50))  # [2e-6, 1e-4] on both
    assert got["K_T 5"]["verdict"] == "contradicted"  # the seeds' ranges do not overlap


def test_ledger_files_are_written_and_consistent():
    rows = _nav("dacorl", [-12.0, -12.3]) + _nav("naive", [-20.0, -21.0])
    ctx = Context(runs=_runs(rows), defaults=DEFAULTS, intervals={})
    s, c = build_ledger(ctx, PV)
    md, cs, tex = to_markdown(s, c, ctx, PV), to_csv(s, c), to_latex(s, c, ctx)
    assert md.count("\n| c") == len(c) and all(f"| {r['sid']} |" in md for r in s)
    assert len(cs.strip().splitlines()) == len(c) + 1
    assert "\\begin{longtable}" in tex and "\\_" not in tex.split("\\begin")[0]
    assert not math.isnan(c[0]["effect"])


def _published_record():
    import json

    from analysis.results_read import PUBLISHED

    return json.loads((PUBLISHED / "sigma_selection.json").read_text())


def _current(record, **change):
    """Defaults whose detector setting is the one each record was made at."""
    return {
        r["env"]: {
            **DEFAULTS[r["env"]],
            "context": {"sigma": r["sigma"], "alpha": r["alpha"], **change},
        }
        for r in record
    }


def test_detected_contexts_need_the_current_detector_setting(tmp_path):
    from analysis.claims.contexts import detected_contexts

    rec = [
        {"env": "hopper", "sigma": 0.03, "alpha": 1e-30, "seeds": [0, 1, 2],
         "check": {"0": {"K_T": [9, 8, 7]}, "1": {"K_T": [1, 1, 1]}}},
    ]  # fmt: skip
    f = tmp_path / "sigma_selection.json"
    f.write_text(__import__("json").dumps(rec))
    ok = {"hopper": {"context": {"sigma": 0.03, "alpha": 1e-30, "features": "mean"}}}
    assert detected_contexts(ok, f) == {"hopper": {0: 9, 1: 8, 2: 7}}  # tables' seq., by seed
    for stale in ({"sigma": 0.04}, {"alpha": 1e-29}, {"features": "standardized"}):
        d = {"hopper": {"context": {**ok["hopper"]["context"], **stale}}}
        assert detected_contexts(d, f) == {}
    assert detected_contexts(ok, tmp_path / "none.json") == {}


def test_kt_claims_read_detection_alone_where_the_record_is_current():
    record = _published_record()
    want = {r["env"]: r["check"]["0"]["K_T"] for r in record}
    rows = [
        {"env": "navigation_type2", "method": "dacorl", "seed": 0, "R_bar_ave": -20.0, "path": "r"}
    ]
    for defaults, n, effect in (
        (_current(record), 5, sum(want["navigation_type2"]) / 5),
        (DEFAULTS, 1, 4.0),  # another sigma: the runs' own K_T (4 in _runs)
    ):
        ctx = Context(runs=_runs(rows), defaults=defaults, intervals={})
        _, crows = build_ledger(ctx, PV)
        r = next(r for r in crows if r["family"] == "contexts" and r["env"] == "navigation_type2")
        assert (r["n_a"], r["effect"]) == (n, pytest.approx(effect))
    hop = next(r for r in build_ledger(Context(_runs([]), _current(record), {}), PV)[1]
               if r["family"] == "contexts" and r["env"] == "hopper")  # fmt: skip
    assert hop["n_a"] == 5 and hop["verdict"] == "contradicted"  # K_T 15-21, not 4


def test_published_dacorl_runs_formed_the_detected_kt():
    """The premise of reading K_T off detection: every published DaCoRL run at the current
    detector setting formed exactly the record's K_T for its learning seed."""
    from analysis.claims.contexts import detected_contexts
    from analysis.detection import compose_env_defaults
    from analysis.results_read import PUBLISHED

    found = detected_contexts(compose_env_defaults(list(DEFAULTS)))
    runs = pd.read_csv(PUBLISHED / "runs.csv")
    runs = runs[
        (runs["method"] == "dacorl")
        & (runs["head_init"] == "nearest_head")
        & (runs["tasks_seed"] == 0)
        & (runs["num_tasks"] == 50)
        & runs["env"].isin(list(found))
    ]
    sigma = {r["env"]: r["sigma"] for r in _published_record()}
    checked = 0
    for _, r in runs.iterrows():
        if not math.isclose(r["sigma"], sigma[r["env"]], rel_tol=1e-5):
            continue  # made at an earlier detector setting
        assert int(r["num_contexts"]) == found[r["env"]][int(r["seed"])], r["path"]
        checked += 1
    assert checked >= 6  # the paper-protocol runs of Types I-III published by 2026-12-16
