"""The ledger's rows: one per statement and one per comparison, with our estimate, the verdict
at protocol ``paper`` and the shape at a shorter protocol (:func:`build_ledger`)."""

from __future__ import annotations

from collections import Counter

from analysis.claims.decide import SHAPE, _evaluate, _Runs, _shape_protocol, _verdict
from analysis.claims.model import PAPER_K, TRIVIAL_SHARE, VERDICT_PROTOCOL, Cmp, _lab
from analysis.claims.paper_side import _paper_agrees, _paper_effect
from analysis.claims.statements import _canon, comparisons, statements
from analysis.select import Context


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
        row = {
            "id": f"c{i}",
            "statements": " ".join(cited[c]),
            "family": c.family,
            "env": c.env,
            "kind": c.kind,
            "a": c.a,
            "b": c.b,
            "sign": c.sign,
            "margin": c.margin,
            "claim": claim_text(c),
            "paper_effect": pe,
            "paper_agrees": _paper_agrees(c, pe),
            "protocol": VERDICT_PROTOCOL,
        }
        row.update(_fields(g, ""))
        row["verdict"] = _verdict(g["decision"], paper.any())
        row["shape_protocol"] = sp or ""
        row.update(_fields(s, "shape_") if s is not None else _fields(None, "shape_"))
        row["shape"] = "" if s is None or c.kind == "alpha" else SHAPE.get(s["decision"], "unclear")
        crow.append(row)
    by_id = {c: r for c, r in zip(cmps, crow, strict=True)}
    srow = []
    for st in sts:
        mine = [by_id[_canon(c)] for c in st.cmps]
        srow.append(
            {
                "sid": st.sid,
                "where": st.where,
                "quote": st.quote,
                "comparisons": " ".join(r["id"] for r in mine),
                "verdict": _statement_verdict([r["verdict"] for r in mine]),
                "shape": _statement_shape([r["shape"] for r in mine], sp),
                "paper_agrees": _paper_summary([r["paper_agrees"] for r in mine]),
            }
        )
    return srow, crow


def claim_text(c: Cmp) -> str:
    a, b = _lab(c.a), _lab(c.b)
    if c.kind == "kvalue":
        return f"K_T = {PAPER_K[c.env]}"
    if c.kind == "alpha":
        return f"one alpha range gives {c.a} on every seed"
    if c.kind == "count":
        return {
            "share": f"{a}: detection ≤ {100 * TRIVIAL_SHARE:g}% of policy-learning episodes",
            "equal": f"{a} = {b} (episodes)",
            "more": f"{a} > {b} (episodes)",
        }[c.rule]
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
        out.update(
            {
                pre + "n_a": e.n_a,
                pre + "n_b": e.n_b,
                pre + "effect": e.effect,
                pre + "lo": e.lo,
                pre + "hi": e.hi,
                pre + "p": e.p,
                pre + "p_holm": g.get("p_holm"),
                pre + "test": e.method if e.method != "-" else "",
                pre + "note": g.get("how", ""),
            }
        )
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


def build_claims(ctx: Context, pv: dict) -> list[dict]:
    """The comparison rows (as before the ledger had statements)."""
    return build_ledger(ctx, pv)[1]
