"""The claims ledger: every claim the paper makes about its navigation and MuJoCo results
(Sections V-C to V-E and Appendix C), checked on our runs: ``claims.{md,csv,tex}``.

The paper's statements: :mod:`analysis.claims.statements`; how each comparison is decided (the
rules): :mod:`analysis.claims.decide`; the rows: :mod:`analysis.claims.ledger`; md, csv and tex:
:mod:`analysis.claims.render`.
"""

from __future__ import annotations

from pathlib import Path

from analysis.claims.decide import SHAPE
from analysis.claims.ledger import build_claims, build_ledger, claim_text
from analysis.claims.model import (
    DETECTING,
    ENVS,
    FAMILIES,
    FIRST,
    K_GROUPS,
    PAPER_K,
    TRIVIAL_SHARE,
    TRUE_K,
    VERDICT_PROTOCOL,
    Cmp,
    Statement,
    margins,
)
from analysis.claims.render import (
    CSV_COLUMNS,
    STATEMENT_COLUMNS,
    header,
    statements_csv,
    to_csv,
    to_latex,
    to_markdown,
)
from analysis.claims.statements import comparisons, statements
from analysis.select import Context

__all__ = [
    "CSV_COLUMNS",
    "DETECTING",
    "ENVS",
    "FAMILIES",
    "FIRST",
    "K_GROUPS",
    "PAPER_K",
    "SHAPE",
    "STATEMENT_COLUMNS",
    "TRIVIAL_SHARE",
    "TRUE_K",
    "VERDICT_PROTOCOL",
    "Cmp",
    "Statement",
    "build_claims",
    "build_ledger",
    "claim_text",
    "comparisons",
    "header",
    "margins",
    "statements",
    "statements_csv",
    "to_csv",
    "to_latex",
    "to_markdown",
    "write_claims",
]


def write_claims(ctx: Context, pv: dict, out: Path) -> list[Path]:
    srows, crows = build_ledger(ctx, pv)
    files = {
        "claims.md": to_markdown(srows, crows, ctx, pv),
        "claims_summary.md": to_markdown(srows, crows, ctx, pv, summary=True),
        "claims.csv": to_csv(srows, crows),
        "claims_statements.csv": statements_csv(srows),
        "claims.tex": to_latex(srows, crows, ctx),
    }
    for name, text in files.items():
        (out / name).write_text(text)
    return [out / n for n in files]
