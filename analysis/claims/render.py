"""The ledger written out: ``claims.md`` (and its summary), ``claims.csv``,
``claims_statements.csv`` and ``claims.tex``."""

from __future__ import annotations

import csv
import io
from collections import Counter

from analysis.claims.cells import _cell, _effect, _n, _p, _paper_cell
from analysis.claims.decide import _shape_protocol
from analysis.claims.latex import to_latex
from analysis.claims.model import FAMILIES, margins
from analysis.select import Context
from analysis.stats import ALPHA
from analysis.style import ENV_LABELS

__all__ = [
    "CSV_COLUMNS",
    "STATEMENT_COLUMNS",
    "header",
    "statements_csv",
    "to_csv",
    "to_latex",
    "to_markdown",
]


def header(ctx: Context, pv: dict) -> list[str]:
    d = margins(pv)
    sp = _shape_protocol(ctx)
    return [
        "Every claim the paper makes about its navigation and MuJoCo results (Sections V-C to "
        "V-E, Appendix C), as a row: the paper's words, the comparisons they stand on, our "
        "estimate and a verdict. *Verdicts come only from runs at protocol `paper`*; "
        + (
            f"runs at protocol `{sp}` give the *shape* (the same rule applied to them: same "
            "way / other way / unclear), never a verdict."
            if sp
            else "no runs of another protocol are present, so no shapes."
        ),
        "",
        "- **difference** (first minus second, in the metric's units): Welch's t interval, "
        "unpaired, since a learning seed drives different random streams in different methods; "
        "Fig. 7's head inits paired by seed where the two runs formed the same contexts (the "
        "same seed explores the same features, so only the new heads' starting weights differ); "
        "Table III's pooled K_T 5-8 averaged per seed first. Superiority claims test a "
        "difference of 0; non-inferiority claims (≥ b - delta) a difference of delta, the "
        "largest gap the paper calls by the same word: "
        f'"comparable" / "on a par" {d["navigation"]:g} (navigation) and '
        f'{d["mujoco"]:g} (MuJoCo), "relatively minor" {d["table3"]:g} (Table III).',
        "- **ratio** of across-seed stds: the F test of a ratio of 1. **K_T**: the t test of "
        "the paper's count; holds when every run ends with it or the interval of the mean lies "
        "within 0.5 of it; the K_T of context detection alone on learning seeds 0-4, which is "
        "the K_T a run of each seed forms at any protocol (its exploration does not depend on "
        "what it learns). **alpha ranges**: context detection alone (no training: the same at "
        "every protocol). **episodes**: exact counts.",
        f"- **Holm** within each family (the paper table the comparison reads), over every "
        f"comparison planned in it, runs or not; a verdict needs an adjusted p below {ALPHA:g} "
        "on the claimed side (*holds*) or the other (*contradicted*); otherwise *unresolved*, "
        "with the reason. A statement holds when every comparison it stands on holds, and is "
        "contradicted when any is.",
        "- *paper*: the paper's own value of the comparison from its tables (*disagrees*: its "
        "table does not bear out its own sentence). n = seeds per side.",
    ]


def to_markdown(
    srows: list[dict], crows: list[dict], ctx: Context, pv: dict, summary: bool = False
) -> str:
    """The ledger: the statements, then every comparison by family (``summary``: the
    statements only, pointing to claims.md for the comparisons)."""
    sp = _shape_protocol(ctx)
    out = ["# The paper's claims, ledger", ""] + header(ctx, pv) + [""]
    out += _statement_lines(srows, crows)
    if summary:
        return (
            "\n".join(
                out
                + [
                    "",
                    "Every comparison (c1, c2, ...), with its estimate, interval, "
                    "test and Holm-adjusted p: claims.md and claims.csv.",
                ]
            )
            + "\n"
        )
    for fam, (title, _, better) in FAMILIES.items():
        mine = [r for r in crows if r["family"] == fam]
        if not mine:
            continue
        out += _family_lines(title, better, mine, sp)
    return "\n".join(out) + "\n"


def _statement_lines(srows: list[dict], crows: list[dict]) -> list[str]:
    """The statements section: the verdict counts and one row per statement."""
    counts = Counter(r["verdict"].split(" (")[0].split(":")[0] for r in srows)
    out = [
        "## Statements",
        "",
        "Verdicts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f" (of "
        f"{len(srows)} statements; {len(crows)} comparisons).",
        "",
        "| id | where | the paper says | comparisons | verdict | its own table | shape |",
        "|:--|:--|:--|:--|:--|:--|:--|",
    ]
    for r in srows:
        out.append(
            f'| {r["sid"]} | {r["where"]} | "{r["quote"]}" | {_span(r["comparisons"])} '
            f"| {r['verdict']} | {r['paper_agrees'] or '-'} | {r['shape'] or '-'} |"
        )
    return out


def _family_lines(title: str, better: str, mine: list[dict], sp: str | None) -> list[str]:
    """One family's section: its title, then one row per comparison."""
    way = {"max": " (higher is better)", "min": " (lower is better)"}.get(better, "")
    out = [
        "",
        f"## {title}{way}",
        "",
        f"| id | statements | env | claim | paper | n | ours (paper protocol) | test | "
        f"Holm p | verdict | n ({sp or '-'}) | {sp or '-'} | shape |",
        "|:--|:--|:--|:--|--:|:-:|:--|:--|--:|:--|:-:|:--|:--|",
    ]
    out += [_comparison_row(r) for r in mine]
    return out


def _comparison_row(r: dict) -> str:
    return " | ".join(
        [
            f"| {r['id']}",
            r["statements"],
            ENV_LABELS.get(r["env"], r["env"]),
            r["claim"],
            _paper_cell(r),
            _n(r, ""),
            _effect(r, ""),
            (r["test"] or "")
            + (f", {r['note']}" if r["note"] and r["kind"] == "diff" and r["test"] else ""),
            _p(r["p_holm"]),
            r["verdict"],
            _n(r, "shape_"),
            _effect(r, "shape_"),
            (r["shape"] or "-") + " |",
        ]
    )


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


CSV_COLUMNS = (
    "id",
    "statements",
    "family",
    "env",
    "kind",
    "a",
    "b",
    "sign",
    "margin",
    "claim",
    "paper_effect",
    "paper_agrees",
    "protocol",
    "n_a",
    "n_b",
    "effect",
    "lo",
    "hi",
    "p",
    "p_holm",
    "test",
    "note",
    "verdict",
    "shape_protocol",
    "shape_n_a",
    "shape_n_b",
    "shape_effect",
    "shape_lo",
    "shape_hi",
    "shape_p",
    "shape_p_holm",
    "shape_test",
    "shape_note",
    "shape",
)
STATEMENT_COLUMNS = ("sid", "where", "quote", "comparisons", "verdict", "paper_agrees", "shape")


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
