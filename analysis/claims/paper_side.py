"""The paper's own value of each comparison of the claims ledger, from its tables
(:func:`_paper_effect`), and whether that value bears its own sentence out
(:func:`_paper_agrees`)."""

from __future__ import annotations

import math

import numpy as np

from analysis.claims.model import PAPER_K, TRUE_K, Cmp
from analysis.style import NAVIGATION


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
    table = {
        "table1": "table1",
        "table2": "table2",
        "spread": "table1" if cmp.env in NAVIGATION else "table2",
    }.get(cmp.family, cmp.family)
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
    return (
        "yes"
        if cmp.sign * (pe - cmp.null) > 0 or (cmp.margin and math.isclose(pe, cmp.null))
        else "no"
    )
