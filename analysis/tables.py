"""Tables I-VIII of the paper: built from the runs, written as Markdown, LaTeX and CSV.

Every table comes in the paper's layout (rows, columns, bold best value), with the paper's
value beside ours in a second view, and a CSV holding, for every cell, the mean, the std, the
number of seeds and a bootstrap 95% confidence interval.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from analysis.select import Context, rerun_command
from analysis.stats import Cell, make_cell
from analysis.style import (
    BASELINES,
    ENV_LABELS,
    K_VALUES,
    METHOD_LABELS,
    METHODS,
    MUJOCO,
    NAVIGATION,
    PROTOCOL_NOTES,
)

PAPER_VALUES = Path(__file__).with_name("paper_values.json")
NA = "na"  # a cell that cannot exist (e.g. no alpha gives that K_T): the paper's "-"


@dataclass
class Table:
    number: int
    caption: str
    label: str  # the paper's LaTeX label
    corner: str
    rows: list[tuple[str, str]]  # (key, label)
    cols: list[tuple[str, str]]
    cells: dict[tuple[str, str], object]  # Cell | [lo, hi] | NA | None (missing)
    paper: dict[tuple[str, str], object]
    protocol: str | None
    better: str | None = "max"  # max | min | None: which value is bold
    bold_top: int = 1
    no_bold: tuple[str, ...] = ("oracle",)  # rows never bold (the paper leaves Oracle out)
    rule_before: tuple[str, ...] = ("oracle",)  # a \midrule above these rows
    kind: str = "stat"  # stat | interval | count
    notes: list[str] = field(default_factory=list)
    metric: str = ""
    #: Table VII: the same cells on the paper's linear alpha grid
    linear: dict[tuple[str, str], object] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return f"table{self.number}"


ROMAN = {1: "I", 2: "II", 3: "III", 4: "IV", 5: "V", 6: "VI", 7: "VII", 8: "VIII"}


def load_paper_values() -> dict:
    return json.loads(PAPER_VALUES.read_text())


# -- building --------------------------------------------------------------------------------
def _cells(runs: pd.DataFrame, rows, cols, row_key: str, col_key: str, metric: str) -> dict:
    out = {}
    for r, _ in rows:
        for c, _ in cols:
            sub = runs[(runs[row_key] == r) & (runs[col_key] == c)] if not runs.empty else runs
            cell = make_cell(sub[metric], sub["seed"], sub["partial"], sub["path"]) \
                if len(sub) else None
            out[(r, c)] = cell if cell is not None and cell.n else None
    return out


def _paper(pv: dict, rows, cols) -> dict:
    out = {}
    for r, _ in rows:
        for c, _ in cols:
            out[(r, c)] = pv.get(str(r), {}).get(c)
    return out


def _method_table(ctx: Context, pv: dict, number: int, envs, methods, metric: str,
                  caption: str, label: str, better: str, bold_top: int = 1) -> Table:
    runs, protocol = ctx.main_runs(envs)
    rows = [(m, METHOD_LABELS[m]) for m in methods]
    cols = [(e, ENV_LABELS[e]) for e in envs]
    cells = _cells(runs, rows, cols, "method", "env", metric)
    for (m, e), c in cells.items():
        if c is None:
            ctx.need_main(e, m, protocol)
    return Table(number, caption, label, "Task", rows, cols, cells,
                 _paper(pv[f"table{number}"], rows, cols), protocol, better, bold_top,
                 metric=metric, notes=_sequence_notes(ctx, runs, envs))


def _sequence_notes(ctx: Context, runs: pd.DataFrame, envs) -> list[str]:
    """Say so when an env's runs trained on a shorter task sequence than its default."""
    notes = []
    for e in envs:
        d = ctx.defaults.get(e)
        if d is None or runs.empty:
            continue
        n = sorted({int(x) for x in runs.loc[runs["env"] == e, "num_tasks"]})
        full = int(d["tasks"]["num_tasks"])
        if n and n != [full]:
            notes.append(f"{ENV_LABELS[e]}: runs on the first {'/'.join(map(str, n))} of the "
                         f"{full} tasks of the sequence (tasks.num_tasks), not the whole "
                         "sequence")
    return notes


def table3(ctx: Context, pv: dict) -> Table:
    runs, protocol = ctx.contexts_runs(NAVIGATION)
    rows = [(k, str(k)) for k in K_VALUES]
    cols = [(e, ENV_LABELS[e]) for e in NAVIGATION]
    if not runs.empty:
        runs = runs.assign(K=runs["num_contexts"])
    cells = _cells(runs, rows, cols, "K", "env", "R_bar_ave") if not runs.empty else \
        {(r, c): None for r, _ in rows for c, _ in cols}
    from analysis.detection import choose_alpha

    for (k, e), c in list(cells.items()):
        if c is not None:
            continue
        alpha = choose_alpha(ctx.intervals.get(e, {}), k) if e in ctx.intervals else None
        if e in ctx.intervals and alpha is None:
            cells[(k, e)] = NA  # no alpha of the grid gives this K_T on any seed
        else:
            if alpha is not None:
                ctx.need_alpha(e, alpha, protocol)
    t = Table(3, "Numerical results of $\\bar{\\mathcal{R}}_{ave}$ of DaCoRL with different "
                 "numbers of instantiated contexts in the robot Navigation tasks",
              "table:performance_Instantiated_Contexts", "$K_T$", rows, cols, cells,
              _paper(pv["table3"], rows, cols), protocol, "max", no_bold=(), rule_before=(),
              metric="R_bar_ave")
    t.notes.append("Rows are the K_T each run ended with (its summary's num_contexts), so runs "
                   "of one alpha may fall in different rows: exploration noise differs by "
                   "learning seed. Runs of different alphas that formed the same contexts are "
                   "the same computation and count once. The sweep's alpha per K_T "
                   "(`python -m analysis alphas`): among the alphas giving it on the most "
                   "learning seeds, the one nearest the log-middle of its range on seed 0 "
                   "(Table VII). '-': no alpha (0, or 1e-120 to 10 on Table VII's log grid) "
                   "gives that K_T on any of seeds 0-4.")
    return t


def table7(ctx: Context, pv: dict) -> Table:
    from analysis.detection import LINEAR, LOG_ALPHA_MAX, LOG_ALPHA_MIN, PER_DECADE

    rows = [(k, str(k)) for k in K_VALUES]
    cols = [(e, ENV_LABELS[e]) for e in NAVIGATION]
    cells, linear = {}, {}
    for k, _ in rows:
        for e, _ in cols:
            if e not in ctx.intervals:
                cells[(k, e)] = linear[(k, e)] = None
                continue
            iv = ctx.intervals[e].get("0", {}).get(str(k))
            cells[(k, e)] = iv if iv is not None else NA
            lin = ctx.intervals.get(LINEAR, {}).get(e, {}).get("0", {}).get(str(k))
            linear[(k, e)] = lin if lin is not None else NA
    t = Table(7, "Numerical range of the concentration parameter $\\alpha$ related to "
                 "different numbers of instantiated contexts in the navigation tasks",
              "table:concentration_parameter", "$K_T$", rows, cols, cells,
              _paper(pv["table7"], rows, cols), None, None, kind="interval", no_bold=(),
              rule_before=())
    t.linear = linear
    sig = ", ".join(f"{ENV_LABELS[e]} {ctx.defaults[e]['context']['sigma']:.3g}"
                    for e in NAVIGATION if e in ctx.defaults)
    t.notes += [
        "Context detection alone (no training) over each env's default task sequence, "
        "features explored as a run with learning seed 0 explores them (the CSV has seeds "
        f"0-4). alpha on a log grid: 0, then {PER_DECADE} points per decade from "
        f"1e{LOG_ALPHA_MIN} to {10 ** LOG_ALPHA_MAX:g} (adjacent points a factor "
        f"{10 ** (1 / PER_DECADE):.3f} apart); 'on the paper's grid': the same on the "
        "paper's grid, 0.001 steps in [0, 1]. A range is [lowest, highest] grid point giving "
        "the K_T, found by bisection assuming K_T non-decreasing in alpha (checked against "
        "every grid point in the tests).",
        f"Our sigma ({sig}; chosen blind, docs/hyperparameters.md) is not the paper's, "
        "which is unknown: the scale of alpha differs with it (the detector weighs "
        "log alpha against -|x - mu|^2 / 2 sigma^2), so our ranges sit decades below the "
        "paper's, and on the paper's grid most K_T get no alpha at all. What carries over is "
        "the paper's insensitivity claim: each K_T is given by a continuous range of alpha, "
        "whose width is measured here in decades.",
        "*decades*: log10(highest / lowest); 0.00: a single grid point (narrower than a grid "
        "step); ∞: the range reaches alpha = 0 (K_T = 1 for every alpha below its highest). "
        "'-': no alpha of the grid gives that K_T.",
    ]
    return t


def table8(ctx: Context, pv: dict) -> Table:
    runs, protocol = ctx.main_runs(NAVIGATION + MUJOCO)
    rows = [(m, METHOD_LABELS[m]) for m in BASELINES]
    cols = [("context_detection", "Context Detection"), ("policy_learning", "Policy Learning"),
            ("total", "Total")]
    cells = {}
    for m, _ in rows:
        sub = runs[runs["method"] == m] if not runs.empty else runs
        for c, _ in cols:
            cell = make_cell(sub[f"episodes_{c}"], sub["seed"], sub["partial"],
                             sub["path"]) \
                if len(sub) else None
            cells[(m, c)] = cell if cell is not None and cell.n else None
        if not len(sub):
            for e in NAVIGATION:
                ctx.need_main(e, m, protocol)
    t = Table(8, "Statistics of agent-environment interaction episodes in the training process "
                 "of all methods", "table:sample_efficiency", "Methods", rows, cols, cells,
              _paper(pv["table8"], rows, cols), protocol, None, kind="count", no_bold=(),
              rule_before=("cdkd",))
    if not runs.empty:
        extra = runs.groupby("method")[["episodes_test_selection", "episodes_evaluation"]].mean()
        parts = [f"{METHOD_LABELS[m]} {extra.loc[m].iloc[0]:,.0f} + "
                 f"{extra.loc[m].iloc[1]:,.0f}" for m in METHODS if m in extra.index]
        t.notes.append("Not counted by the paper (test-time policy selection + evaluation "
                       "episodes per run): " + "; ".join(parts) + ".")
    return t


def build_tables(ctx: Context) -> list[Table]:
    pv = load_paper_values()
    t1 = _method_table(ctx, pv, 1, NAVIGATION, METHODS, "R_bar_ave",
                       "Numerical results of $\\bar{\\mathcal{R}}_{ave}$ of all methods in the "
                       "Navigation tasks", "table:navi_performance", "max")
    t2 = _method_table(ctx, pv, 2, MUJOCO, METHODS, "R_bar_ave",
                       "Numerical results of $\\bar{\\mathcal{R}}_{ave}$ of all methods in the "
                       "MuJoCo Locomotion tasks", "table:mujoco_performance", "max")
    envs = NAVIGATION + MUJOCO
    t4 = _method_table(ctx, pv, 4, envs, BASELINES, "initial_performance",
                       "Numerical results in terms of the average initial performance over all "
                       "sequential tasks during training in the robot Navigation and MuJoCo "
                       "Locomotion tasks", "table:Forward_Transfer", "max")
    t5 = _method_table(ctx, pv, 5, envs, BASELINES, "generalization",
                       "Numerical results in terms of the average test return over 50 "
                       "different tasks that have not been seen during training in robot "
                       "Navigation and MuJoCo Locomotion tasks", "table:Generalization", "max")
    t6 = _method_table(ctx, pv, 6, envs, BASELINES, "forgetting",
                       "Numerical results in terms of the average forgetting performance over "
                       "all sequential tasks during training in the robot Navigation and MuJoCo "
                       "Locomotion tasks (the top two are in bold)", "table:Forgetting", "min",
                       bold_top=2)
    return [t1, t2, table3(ctx, pv), t4, t5, t6, table7(ctx, pv), table8(ctx, pv)]


# -- formatting ------------------------------------------------------------------------------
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
        vals = sorted({round(cell.mean, 2) for (r, cc), cell in t.cells.items()
                       if cc == c and isinstance(cell, Cell) and r not in t.no_bold},
                      reverse=t.better == "max")
        top = set(vals[:t.bold_top])
        out |= {(r, c) for (r, cc), cell in t.cells.items()
                if cc == c and isinstance(cell, Cell) and r not in t.no_bold
                and round(cell.mean, 2) in top}
    return out


def _text(t: Table, cell, tex: bool, bold: bool = False) -> str:
    """One cell of ours in Markdown or LaTeX."""
    if cell is None:
        return "\\textit{missing}" if tex else "*missing*"
    if cell is NA:
        return "$-$" if tex else "-"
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
        s += " ($n{=}1$)" if cell.n == 1 else ""
    else:
        s = f"{_num(cell.mean)} ± {_num(cell.std)}" if cell.n > 1 else _num(cell.mean)
        s = f"**{s}**" if bold else s
        s += " (n=1)" if cell.n == 1 else ""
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


# -- Table VII: alpha ranges at any scale -----------------------------------------------------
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
        return f"${_alpha(lo, True)}$" if lo == hi else \
            f"${_alpha(lo, True)}$--${_alpha(hi, True)}$"
    return _alpha(lo) if lo == hi else f"{_alpha(lo)} – {_alpha(hi)}"


def _decades(iv, tex: bool = False) -> str:
    """The width of [lo, hi] in decades of alpha (∞ from alpha = 0), "" without a range."""
    from analysis.detection import decades

    if not isinstance(iv, list | tuple):
        return ""
    w = decades(*iv)
    if math.isinf(w):
        return "$\\infty$" if tex else "∞"
    return f"{w:.2f}"


def _across_seeds(by_seed: dict, k: int) -> tuple[int, str, str]:
    """Over learning seeds: how many reach K_T = k, the min-max of their ranges' widths in
    decades, and the alphas giving k on every seed (the intersection of the ranges, "-"
    when some seed misses k or the ranges do not overlap)."""
    from analysis.detection import decades

    spans = [v[str(k)] for v in by_seed.values() if str(k) in v]
    if not spans:
        return 0, "-", "-"
    w = [decades(*iv) for iv in spans]
    fmt = [("∞" if math.isinf(x) else f"{x:.2f}") for x in (min(w), max(w))]
    widths = fmt[0] if fmt[0] == fmt[1] else f"{fmt[0]} – {fmt[1]}"
    lo, hi = max(iv[0] for iv in spans), min(iv[1] for iv in spans)
    common = "-" if len(spans) < len(by_seed) or lo > hi else \
        f"{_range([lo, hi])} ({_decades([lo, hi])} dec)"
    return len(spans), widths, common


def _interval_markdown(t: Table, ctx: Context) -> str:
    out = [f"# Table {ROMAN[t.number]}: {_plain(t.caption)}", "",
           "Ours: the alpha range [lowest, highest] giving each K_T, learning seed 0, on a log "
           "grid of alpha; *decades*: its width, log10(highest / lowest). Seeds 0-4 in "
           f"{t.name}.csv.", ""]
    header = [t.corner.replace("$", "")] + [x for _, lab in t.cols for x in (lab, "decades")]
    out += ["| " + " | ".join(header) + " |",
            "|" + "|".join([":--"] + [":-:", "--:"] * len(t.cols)) + "|"]
    for r, rl in t.rows:
        vals = [x for c, _ in t.cols
                for x in (_range(t.cells[(r, c)]), _decades(t.cells[(r, c)]) or "-")]
        out.append("| " + " | ".join([rl, *vals]) + " |")
    out += ["", "Beside the paper, per env: ours (log grid, seed 0), ours on the paper's grid "
            "(0.001 steps in [0, 1], seed 0), the paper's, widths in decades; and over "
            "learning seeds 0-4: how many reach the K_T, the widths of their ranges, and the "
            "alphas giving it on every seed.", ""]
    for c, lab in t.cols:
        by_seed = ctx.intervals.get(c, {})
        out += [f"{lab}:", "",
                "| K_T | ours | decades | ours, paper's grid | paper | decades (paper) | "
                "seeds | decades (seeds) | on every seed |",
                "|:--|:-:|--:|:-:|:-:|--:|--:|:-:|:-:|"]
        for r, rl in t.rows:
            ours, paper = t.cells[(r, c)], t.paper[(r, c)]
            n, widths, common = _across_seeds(by_seed, r) if by_seed else (0, "", "")
            out.append("| " + " | ".join([
                rl, _range(ours), _decades(ours) or "-", _range(t.linear.get((r, c))),
                _paper_text(t, paper, False), _decades(paper) or "-",
                f"{n}/{len(by_seed)}" if by_seed else "", widths, common]) + " |")
        out.append("")
    notes = list(t.notes)
    if any(v is None for v in t.cells.values()):
        notes.append("*missing*: no detection results for that env.")
    out += [f"- {n}" for n in notes]
    return "\n".join(out) + "\n"


def _interval_latex(t: Table) -> str:
    n = len(t.cols)
    lines = [f"% Table {ROMAN[t.number]}, generated by `python -m analysis tables`.",
             "% Needs \\usepackage{booktabs}.",
             "\\begin{table}[!t]", "\\centering", f"\\caption{{{t.caption}}}",
             f"\\label{{{t.label}}}", f"\\begin{{tabular}}{{l{'cr' * n}}}", "\\toprule",
             " & ".join([""] + [f"\\multicolumn{{2}}{{c}}{{{lab}}}" for _, lab in t.cols])
             + " \\\\",
             " ".join(f"\\cmidrule(lr){{{2 + 2 * i}-{3 + 2 * i}}}" for i in range(n)),
             " & ".join([t.corner] + ["$\\alpha$ & decades"] * n) + " \\\\", "\\midrule"]
    for r, rl in t.rows:
        lines.append(" & ".join([rl] + [x for c, _ in t.cols for x in (
            _range(t.cells[(r, c)], True), _decades(t.cells[(r, c)], True) or "$-$")])
            + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}", ""]
    lines += ["\\begin{table*}[!t]", "\\centering",
              f"\\caption{{{t.caption} (ours beside the paper's; widths in decades)}}",
              f"\\label{{{t.label}:vs_paper}}",
              f"\\begin{{tabular}}{{l{'crcr' * n}}}", "\\toprule",
              " & ".join([""] + [f"\\multicolumn{{4}}{{c}}{{{lab}}}" for _, lab in t.cols])
              + " \\\\",
              " ".join(f"\\cmidrule(lr){{{2 + 4 * i}-{5 + 4 * i}}}" for i in range(n)),
              " & ".join([t.corner] + ["ours & dec. & paper & dec."] * n) + " \\\\",
              "\\midrule"]
    for r, rl in t.rows:
        vals = []
        for c, _ in t.cols:
            ours, paper = t.cells[(r, c)], t.paper[(r, c)]
            vals += [_range(ours, True), _decades(ours, True) or "$-$",
                     _paper_text(t, paper, True), _decades(paper, True) or "$-$"]
        lines.append(" & ".join([rl, *vals]) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table*}", ""]
    return "\n".join(lines)


def _partial_paths(t: Table, ctx: Context) -> list[str]:
    return sorted({p for c in t.cells.values() if isinstance(c, Cell) for p in c.partial_paths})


def to_markdown(t: Table, ctx: Context) -> str:
    if t.kind == "interval":
        return _interval_markdown(t, ctx)
    bold = _bold_set(t)
    out = [f"# Table {ROMAN[t.number]}: {_plain(t.caption)}", ""]
    what = {"stat": "mean ± std over seeds (population std)",
            "interval": "alpha interval [lowest, highest]",
            "count": "episodes per run (mean over runs)"}[t.kind]
    line = f"Ours: {what}"
    if t.protocol:
        line += f"; protocol `{t.protocol}`"
        if t.protocol in PROTOCOL_NOTES:
            line += f" ({PROTOCOL_NOTES[t.protocol]})"
    if bold:
        line += "; **bold**: " + ("top two" if t.bold_top == 2 else "best") + \
            (" (Oracle left out, as in the paper)" if "oracle" in t.no_bold
             and any(r == "oracle" for r, _ in t.rows) else "")
    if t.kind == "stat":
        line += f"; seeds and bootstrap 95% CI per cell in {t.name}.csv"
    out += [line + ".", ""]
    header = [t.corner.replace("$", "").replace("\\bar{\\mathcal{R}}", "R")] + \
        [lab for _, lab in t.cols]
    out += ["| " + " | ".join(header) + " |", "|" + "|".join([":--"] + [":-:"] * len(t.cols))
            + "|"]
    for r, rl in t.rows:
        out.append("| " + " | ".join([rl] + [_text(t, t.cells[(r, c)], False, (r, c) in bold)
                                              for c, _ in t.cols]) + " |")
    out += ["", "Beside the paper:", ""]
    header = [header[0]] + [f"{lab} {who}" for _, lab in t.cols for who in ("(ours)", "(paper)")]
    out += ["| " + " | ".join(header) + " |",
            "|" + "|".join([":--"] + [":-:"] * (2 * len(t.cols))) + "|"]
    for r, rl in t.rows:
        vals = []
        for c, _ in t.cols:
            vals += [_text(t, t.cells[(r, c)], False, (r, c) in bold),
                     _paper_text(t, t.paper[(r, c)], False)]
        out.append("| " + " | ".join([rl] + vals) + " |")
    notes = list(t.notes)
    partial = _partial_paths(t, ctx)
    if partial:
        notes.append("† the cell includes partial runs (crashed or still running: no summary, "
                     "or a truncated record), used up to what they hold: " + ", ".join(partial))
    if any(v is None for v in t.cells.values()):
        notes.append("*missing*: no runs yet; the commands that fill them are in missing.txt.")
    if notes:
        out += [""] + [f"- {n}" for n in notes]
    return "\n".join(out) + "\n"


def _plain(s: str) -> str:
    return (s.replace("$\\bar{\\mathcal{R}}_{ave}$", "R̄_ave").replace("$\\alpha$", "alpha")
            .replace("$K_T$", "K_T"))


def to_latex(t: Table, ctx: Context) -> str:
    if t.kind == "interval":
        return _interval_latex(t)
    bold = _bold_set(t)
    n = len(t.cols)
    lines = [f"% Table {ROMAN[t.number]}, generated by `python -m analysis tables`"
             + (f" from protocol={t.protocol} runs" if t.protocol else "")
             + (f" ({PROTOCOL_NOTES[t.protocol]})" if t.protocol in PROTOCOL_NOTES else "")
             + ".",
             "% Needs \\usepackage{booktabs}.",
             "\\begin{table}[!t]", "\\centering", f"\\caption{{{t.caption}}}",
             f"\\label{{{t.label}}}", f"\\begin{{tabular}}{{l{'c' * n}}}", "\\toprule",
             " & ".join([t.corner] + [lab for _, lab in t.cols]) + " \\\\", "\\midrule"]
    for r, rl in t.rows:
        if r in t.rule_before and any(rr == r for rr, _ in t.rows[1:]):
            lines.append("\\midrule")
        lines.append(" & ".join([rl] + [_text(t, t.cells[(r, c)], True, (r, c) in bold)
                                        for c, _ in t.cols]) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}"]
    if _partial_paths(t, ctx):
        lines.append("\\\\[2pt]{\\footnotesize $^\\dagger$ includes partial runs.}")
    lines += ["\\end{table}", ""]
    # the comparison view: ours and the paper's value side by side
    lines += ["\\begin{table}[!t]", "\\centering",
              f"\\caption{{{t.caption} (ours beside the paper's)}}",
              f"\\label{{{t.label}:vs_paper}}",
              f"\\begin{{tabular}}{{l{'cc' * n}}}", "\\toprule",
              " & ".join([""] + [f"\\multicolumn{{2}}{{c}}{{{lab}}}" for _, lab in t.cols])
              + " \\\\",
              " ".join(f"\\cmidrule(lr){{{2 + 2 * i}-{3 + 2 * i}}}" for i in range(n)),
              " & ".join([t.corner] + ["ours & paper"] * n) + " \\\\", "\\midrule"]
    for r, rl in t.rows:
        vals = []
        for c, _ in t.cols:
            vals += [_text(t, t.cells[(r, c)], True, (r, c) in bold),
                     _paper_text(t, t.paper[(r, c)], True)]
        lines.append(" & ".join([rl] + vals) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}", ""]
    return "\n".join(lines)


CSV_FIELDS = ("table", "row", "column", "metric", "protocol", "mean", "std", "n",
              "ci95_low", "ci95_high", "seeds", "partial_runs", "paper_mean", "paper_std",
              "ours", "paper")


def _f(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    return f"{x:.6g}" if isinstance(x, float) else str(x)


def to_csv(t: Table, ctx: Context) -> str:
    buf = io.StringIO()
    if t.kind == "interval":
        from analysis.detection import LINEAR, decades

        # alpha_low/high: our range on the log grid; linear_low/high: on the paper's grid;
        # width_decades: log10(high / low) (inf from alpha = 0); empty: no alpha gives K_T
        fields = ("table", "row", "column", "seed", "alpha_low", "alpha_high", "width_decades",
                  "linear_low", "linear_high", "paper_low", "paper_high",
                  "paper_width_decades")
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(fields)
        for r, _ in t.rows:
            for c, _ in t.cols:
                p = t.paper[(r, c)] or [None, None]
                pw = decades(*p) if p[0] is not None else None
                by_seed = ctx.intervals.get(c, {})
                lin_by_seed = ctx.intervals.get(LINEAR, {}).get(c, {})
                for s in sorted(by_seed, key=int):
                    iv = by_seed[s].get(str(r)) or [None, None]
                    lin = lin_by_seed.get(s, {}).get(str(r)) or [None, None]
                    iw = decades(*iv) if iv[0] is not None else None
                    w.writerow([t.name, r, c, s, _f(iv[0]), _f(iv[1]), _f(iw), _f(lin[0]),
                                _f(lin[1]), _f(p[0]), _f(p[1]), _f(pw)])
        return buf.getvalue()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    metric = t.metric or ("episodes" if t.kind == "count" else "")
    for r, _ in t.rows:
        for c, _ in t.cols:
            cell, p = t.cells[(r, c)], t.paper[(r, c)]
            pm, ps = (p if isinstance(p, list) else [p, None]) if p is not None else [None, None]
            if isinstance(cell, Cell):
                lo, hi = cell.ci95()
                row = [cell.mean, cell.std, cell.n, lo, hi,
                       ";".join(map(str, cell.seeds)), cell.partial]
            else:
                row = [None, None, 0, None, None, "", 0]
            w.writerow([t.name, r, c, metric, t.protocol or ""] + [_f(x) for x in row]
                       + [_f(pm), _f(ps), _text(t, cell, False).replace("*", ""),
                          _paper_text(t, p, False)])
    return buf.getvalue()


def write_tables(ctx: Context, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for t in build_tables(ctx):
        for ext, fn in (("md", to_markdown), ("tex", to_latex), ("csv", to_csv)):
            p = out / f"{t.name}.{ext}"
            p.write_text(fn(t, ctx))
            written.append(p)
    from analysis.claims import write_claims
    from analysis.sensitivity import write_sensitivity

    return written + write_sensitivity(ctx, out) + write_claims(ctx, load_paper_values(), out)


def partial_commands(ctx: Context) -> list[str]:
    if ctx.runs.empty:
        return []
    return sorted({rerun_command(row) for _, row in ctx.runs[ctx.runs["partial"]].iterrows()})
