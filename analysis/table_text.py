"""The text of one cell, ours or the paper's, in Markdown or LaTeX; alphas at any scale."""

from __future__ import annotations

import math

from analysis.grids import decades
from analysis.stats import Cell
from analysis.style import PAPER_RUNS
from analysis.table_model import EMPTY, NA, Table


def _num(x: float, digits: int = 2) -> str:
    s = f"{x:.{digits}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s  # no "-0.00"


def _count(x: float) -> str:
    return "-" if x is None or math.isnan(x) or x == 0 else f"{x:,.0f}"


def _bold_set(t: Table) -> set[tuple[str, str]]:
    if t.better is None or t.kind != "stat":
        return set()
    out = set()
    for c, _ in t.cols:
        vals = sorted(
            {
                round(cell.mean, 2)
                for (r, cc), cell in t.cells.items()
                if cc == c and isinstance(cell, Cell) and r not in t.no_bold
            },
            reverse=t.better == "max",
        )
        top = set(vals[: t.bold_top])
        out |= {
            (r, c)
            for (r, cc), cell in t.cells.items()
            if cc == c
            and isinstance(cell, Cell)
            and r not in t.no_bold
            and round(cell.mean, 2) in top
        }
    return out


def _text(t: Table, cell, tex: bool, bold: bool = False) -> str:
    """One cell of ours in Markdown or LaTeX."""
    if cell is None:
        return "\\textit{missing}" if tex else "*missing*"
    if cell is NA:
        return "$-$" if tex else "-"
    if cell is EMPTY:
        return "\\textit{no runs}" if tex else "no runs"
    if t.kind == "interval":
        return _range(cell, tex)
    if t.kind == "count":
        s = _count(cell.mean)
        if cell.std > 0:
            s += f" (varies, sd {cell.std:,.0f})"
        s = s.replace(",", "{,}") if tex and s != "-" else s
        s = ("$-$" if s == "-" else f"${s}$") if tex else s
    elif tex:
        # one seed has no spread to print: say n = 1 rather than a std of 0
        body = f"{_num(cell.mean)}\\pm{_num(cell.std)}" if cell.n > 1 else _num(cell.mean)
        s = f"$\\mathbf{{{body}}}$" if bold else f"${body}$"
        s += f" ($n{{=}}{cell.n}$)" if cell.n != PAPER_RUNS else ""
    else:
        s = f"{_num(cell.mean)} ± {_num(cell.std)}" if cell.n > 1 else _num(cell.mean)
        s = f"**{s}**" if bold else s
        s += f" (n={cell.n})" if cell.n != PAPER_RUNS else ""
    if cell.partial:
        s += "$^\\dagger$" if tex else " †"
    return s


def _paper_text(t: Table, v, tex: bool) -> str:
    if v is None:
        return "$-$" if tex else "-"
    if t.kind == "interval":  # as the paper prints them
        return f"$[{v[0]:.3f},{v[1]:.3f}]$" if tex else f"[{v[0]:.3f}, {v[1]:.3f}]"
    if t.kind == "count":
        s = _count(v)
        return ("$-$" if s == "-" else "$" + s.replace(",", "{,}") + "$") if tex else s
    return f"${_num(v[0])}\\pm{_num(v[1])}$" if tex else f"{_num(v[0])} ± {_num(v[1])}"


def _alpha(x: float, tex: bool = False) -> str:
    """An alpha, readable at any scale: 0, 0.0018, 0.31, 3.2e-36 (LaTeX 3.2\\times10^{-36})."""
    if x == 0:
        return "0"
    if 1e-3 <= x < 100:
        return f"{x:.2g}"
    m, e = f"{x:.1e}".split("e")
    return f"{m}{{\\times}}10^{{{int(e)}}}" if tex else f"{m}e{int(e)}"


def _range(iv, tex: bool = False) -> str:
    """[lo, hi] as "lo – hi"; "-" (no alpha gives the K_T) and "missing" pass through."""
    if iv is None:
        return "\\textit{missing}" if tex else "*missing*"
    if iv is NA:
        return "$-$" if tex else "-"
    lo, hi = iv
    if tex:
        return (
            f"${_alpha(lo, True)}$" if lo == hi else f"${_alpha(lo, True)}$--${_alpha(hi, True)}$"
        )
    return _alpha(lo) if lo == hi else f"{_alpha(lo)} – {_alpha(hi)}"


def _decades(iv, tex: bool = False) -> str:
    """The width of [lo, hi] in decades of alpha (∞ from alpha = 0), "" without a range."""
    if not isinstance(iv, list | tuple):
        return ""
    w = decades(*iv)
    if math.isinf(w):
        return "$\\infty$" if tex else "∞"
    return f"{w:.2f}"


def _plain(s: str) -> str:
    return (
        s.replace("$\\bar{\\mathcal{R}}_{ave}$", "R̄_ave")
        .replace("$\\alpha$", "alpha")
        .replace("$K_T$", "K_T")
    )


def _f(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    return f"{x:.6g}" if isinstance(x, float) else str(x)


def latex_open(caption: str, label: str, colspec: str, env: str = "table") -> list[str]:
    """A LaTeX table's lines from ``\\begin{table}`` down to its top rule."""
    return [
        f"\\begin{{{env}}}[!t]",
        "\\centering",
        f"\\caption{{{caption}}}",
        f"\\label{{{label}}}",
        f"\\begin{{tabular}}{{{colspec}}}",
        "\\toprule",
    ]


def latex_groups(groups: list[str], width: int, corner: str, sub: str) -> list[str]:
    """A header of column groups, ``width`` columns each: the group names over their rules,
    then the corner and each group's column names (``sub``), then the mid rule."""
    return [
        " & ".join([""] + [f"\\multicolumn{{{width}}}{{c}}{{{g}}}" for g in groups]) + " \\\\",
        " ".join(
            f"\\cmidrule(lr){{{2 + width * i}-{1 + width * (i + 1)}}}" for i in range(len(groups))
        ),
        " & ".join([corner] + [sub] * len(groups)) + " \\\\",
        "\\midrule",
    ]
