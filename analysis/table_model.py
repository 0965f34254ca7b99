"""One paper table as data: its rows, columns and cells, with the paper's values beside them.

The builders (:mod:`analysis.tables_methods`, :mod:`analysis.tables_contexts`) fill a
:class:`Table`; the writers (:mod:`analysis.table_writers`, :mod:`analysis.table7_writers`)
print it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from analysis.stats import make_cell

PAPER_VALUES = Path(__file__).with_name("paper_values.json")
NA = "na"  # a cell that cannot exist (e.g. no alpha gives that K_T): the paper's "-"
EMPTY = "empty"  # a cell no sweep aims at and no run reached (Table III's K_T >= 9)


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


def _cells(runs: pd.DataFrame, rows, cols, row_key: str, col_key: str, metric: str) -> dict:
    out = {}
    for r, _ in rows:
        for c, _ in cols:
            sub = runs[(runs[row_key] == r) & (runs[col_key] == c)] if not runs.empty else runs
            cell = (
                make_cell(sub[metric], sub["seed"], sub["partial"], sub["path"])
                if len(sub)
                else None
            )
            out[(r, c)] = cell if cell is not None and cell.n else None
    return out


def _paper(pv: dict, rows, cols) -> dict:
    out = {}
    for r, _ in rows:
        for c, _ in cols:
            out[(r, c)] = pv.get(str(r), {}).get(c)
    return out
