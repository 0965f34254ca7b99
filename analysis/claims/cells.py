"""The ledger's cells as text: numbers, p values, effects with their intervals, seed counts
and the paper's own values (:mod:`analysis.claims.render`, :mod:`analysis.claims.latex`)."""

from __future__ import annotations

import math

import numpy as np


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


def _cell(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    return repr(float(x)) if isinstance(x, float | np.floating) else str(x)
