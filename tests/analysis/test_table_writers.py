"""What a table says about the runs it holds: the task sequence beside protocol and n."""

from __future__ import annotations

import pandas as pd

from analysis.select import Context
from analysis.table_model import Table
from analysis.table_writers import to_latex, to_markdown


def _table(cols: list[str]) -> Table:
    cells = {("naive", c): None for c in cols}
    return Table(
        number=2,
        caption="R",
        label="tab:r",
        corner="Task",
        rows=[("naive", "Naive")],
        cols=[(c, c) for c in cols],
        cells=cells,
        paper=dict(cells),
        protocol="paper",
    )


def _ctx(**tasks: tuple[int, int]) -> Context:
    defaults = {e: {"tasks": {"seed": s, "num_tasks": n}} for e, (s, n) in tasks.items()}
    return Context(runs=pd.DataFrame(), defaults=defaults, intervals={})


def test_a_table_names_the_task_sequence_of_its_envs():
    t = _table(["hopper", "ant"])
    one = _ctx(hopper=(0, 50), ant=(0, 50))
    assert "; task sequence tasks.seed 0, 50 tasks;" in to_markdown(t, one).splitlines()[2]
    assert "task sequence tasks.seed 0, 50 tasks." in to_latex(t, one).splitlines()[0]
    # envs on different sequences: each its own, read from its default (seed, then count)
    two = _ctx(hopper=(3, 10), ant=(0, 50))
    line = to_markdown(t, two).splitlines()[2]
    assert "task sequence Hopper: tasks.seed 3, 10 tasks; Ant: tasks.seed 0, 50 tasks" in line
    # a table over no env (none of its keys has defaults) claims no sequence
    assert "task sequence" not in to_markdown(_table(["x"]), one)
