"""A table in Markdown, LaTeX and CSV: the paper's layout, then ours beside the paper's.

Table VII (alpha ranges) has its own layout: :mod:`analysis.table7_writers`.
"""

from __future__ import annotations

import csv
import io

from analysis.select import Context
from analysis.stats import Cell
from analysis.style import ENV_LABELS, PAPER_RUNS, PROTOCOL_NOTES
from analysis.table7_writers import _interval_csv, _interval_latex, _interval_markdown
from analysis.table_model import ROMAN, Table
from analysis.table_text import _bold_set, _f, _paper_text, _plain, _text, latex_groups, latex_open


def _partial_paths(t: Table, ctx: Context) -> list[str]:
    return sorted({p for c in t.cells.values() if isinstance(c, Cell) for p in c.partial_paths})


def to_markdown(t: Table, ctx: Context) -> str:
    if t.kind == "interval":
        return _interval_markdown(t, ctx)
    bold = _bold_set(t)
    out = [f"# Table {ROMAN[t.number]}: {_plain(t.caption)}", ""]
    out += [_ours_line(t, bold, ctx) + ".", ""]
    header = [t.corner.replace("$", "").replace("\\bar{\\mathcal{R}}", "R")] + [
        lab for _, lab in t.cols
    ]
    out += ["| " + " | ".join(header) + " |", "|" + "|".join([":--"] + [":-:"] * len(t.cols)) + "|"]
    for r, rl in t.rows:
        out.append(
            "| "
            + " | ".join(
                [rl] + [_text(t, t.cells[(r, c)], False, (r, c) in bold) for c, _ in t.cols]
            )
            + " |"
        )
    out += _beside_lines(t, bold, header[0])
    notes = _markdown_notes(t, ctx)
    if notes:
        out += [""] + [f"- {n}" for n in notes]
    return "\n".join(out) + "\n"


def task_sequence(t: Table, ctx: Context) -> str:
    """The task sequence the table's envs are run on (their default, which the cells take),
    e.g. ``tasks.seed 0, 50 tasks``; per env where the envs differ; empty without envs."""
    envs = [k for k, _ in [*t.cols, *t.rows] if k in ctx.defaults]
    seqs = {
        e: f"tasks.seed {ctx.defaults[e]['tasks']['seed']}, "
        f"{ctx.defaults[e]['tasks']['num_tasks']} tasks"
        for e in envs
    }
    if len(set(seqs.values())) == 1:
        return next(iter(seqs.values()))
    return "; ".join(f"{ENV_LABELS.get(e, e)}: {s}" for e, s in seqs.items())


def _ours_line(t: Table, bold: set, ctx: Context) -> str:
    """What our cells hold: the statistic, the protocol, the task sequence, what bold means,
    where the rest is."""
    what = {
        "stat": f"mean ± std over seeds (sample std, ddof 1; one run: its value); n={PAPER_RUNS} "
        "seeds per cell as in the paper, unless the cell gives its n",
        "interval": "alpha interval [lowest, highest]",
        "count": "episodes per run (mean over runs)",
    }[t.kind]
    line = f"Ours: {what}"
    if t.protocol:
        line += f"; protocol `{t.protocol}`"
        if t.protocol in PROTOCOL_NOTES:
            line += f" ({PROTOCOL_NOTES[t.protocol]})"
    seq = task_sequence(t, ctx)
    if seq:
        line += f"; task sequence {seq}"
    if bold:
        line += (
            "; **bold**: "
            + ("top two" if t.bold_top == 2 else "best")
            + (
                " (Oracle left out, as in the paper)"
                if "oracle" in t.no_bold and any(r == "oracle" for r, _ in t.rows)
                else ""
            )
        )
    if t.kind == "stat":
        line += (
            f"; seeds and a 95% Student t interval of the mean per cell in {t.name}.csv "
            "(none for one run)"
        )
    return line


def _beside_lines(t: Table, bold: set, corner: str) -> list[str]:
    """The table again, each of our cells beside the paper's."""
    out = ["", "Beside the paper:", ""]
    header = [corner] + [f"{lab} {who}" for _, lab in t.cols for who in ("(ours)", "(paper)")]
    out += [
        "| " + " | ".join(header) + " |",
        "|" + "|".join([":--"] + [":-:"] * (2 * len(t.cols))) + "|",
    ]
    for r, rl in t.rows:
        vals = []
        for c, _ in t.cols:
            vals += [
                _text(t, t.cells[(r, c)], False, (r, c) in bold),
                _paper_text(t, t.paper[(r, c)], False),
            ]
        out.append("| " + " | ".join([rl] + vals) + " |")
    return out


def _markdown_notes(t: Table, ctx: Context) -> list[str]:
    """The table's notes, with which cells hold partial runs and which are missing."""
    notes = list(t.notes)
    partial = _partial_paths(t, ctx)
    if partial:
        notes.append(
            "† the cell includes partial runs (crashed or still running: no summary, "
            "or a truncated record), used up to what they hold: " + ", ".join(partial)
        )
    if any(v is None for v in t.cells.values()):
        notes.append(
            "*missing*: no run at the cell's settings yet; the commands that fill them are in "
            "missing.txt."
        )
    return notes


def to_latex(t: Table, ctx: Context) -> str:
    if t.kind == "interval":
        return _interval_latex(t)
    bold = _bold_set(t)
    n = len(t.cols)
    seq = task_sequence(t, ctx)
    lines = [
        f"% Table {ROMAN[t.number]}, generated by `python -m analysis tables`"
        + (f" from protocol={t.protocol} runs" if t.protocol else "")
        + (f" ({PROTOCOL_NOTES[t.protocol]})" if t.protocol in PROTOCOL_NOTES else "")
        + (f"; task sequence {seq}" if seq else "")
        + ".",
        "% Needs \\usepackage{booktabs}.",
        *latex_open(t.caption, t.label, f"l{'c' * n}"),
        " & ".join([t.corner] + [lab for _, lab in t.cols]) + " \\\\",
        "\\midrule",
    ]
    for r, rl in t.rows:
        if r in t.rule_before and any(rr == r for rr, _ in t.rows[1:]):
            lines.append("\\midrule")
        lines.append(
            " & ".join([rl] + [_text(t, t.cells[(r, c)], True, (r, c) in bold) for c, _ in t.cols])
            + " \\\\"
        )
    lines += ["\\bottomrule", "\\end{tabular}"]
    if _partial_paths(t, ctx):
        lines.append("\\\\[2pt]{\\footnotesize $^\\dagger$ includes partial runs.}")
    lines += ["\\end{table}", ""]
    # the comparison view: ours and the paper's value side by side
    lines += [
        *latex_open(
            f"{t.caption} (ours beside the paper's)", f"{t.label}:vs_paper", f"l{'cc' * n}"
        ),
        *latex_groups([lab for _, lab in t.cols], 2, t.corner, "ours & paper"),
    ]
    for r, rl in t.rows:
        vals = []
        for c, _ in t.cols:
            vals += [
                _text(t, t.cells[(r, c)], True, (r, c) in bold),
                _paper_text(t, t.paper[(r, c)], True),
            ]
        lines.append(" & ".join([rl] + vals) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}", ""]
    return "\n".join(lines)


CSV_FIELDS = (
    "table",
    "row",
    "column",
    "metric",
    "protocol",
    "mean",
    "std",
    "n",
    "ci95_low",
    "ci95_high",
    "seeds",
    "partial_runs",
    "paper_mean",
    "paper_std",
    "ours",
    "paper",
)


def to_csv(t: Table, ctx: Context) -> str:
    if t.kind == "interval":
        return _interval_csv(t, ctx)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    metric = t.metric or ("episodes" if t.kind == "count" else "")
    for r, _ in t.rows:
        for c, _ in t.cols:
            cell, p = t.cells[(r, c)], t.paper[(r, c)]
            pm, ps = (p if isinstance(p, list) else [p, None]) if p is not None else [None, None]
            if isinstance(cell, Cell):
                lo, hi = cell.ci95()
                row = [
                    cell.mean,
                    cell.std,
                    cell.n,
                    lo,
                    hi,
                    ";".join(map(str, cell.seeds)),
                    cell.partial,
                ]
            else:
                row = [None, None, 0, None, None, "", 0]
            w.writerow(
                [t.name, r, c, metric, t.protocol or ""]
                + [_f(x) for x in row]
                + [_f(pm), _f(ps), _text(t, cell, False).replace("*", ""), _paper_text(t, p, False)]
            )
    return buf.getvalue()
