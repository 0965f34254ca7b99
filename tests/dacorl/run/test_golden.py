"""The golden summaries (tests/golden_runs.py) are reproduced byte for byte."""

import pytest
from golden_runs import CASES, GOLDEN, RESUMED, run_case, run_killed_then_resumed


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_summary_is_byte_identical(name):
    expected = (GOLDEN / f"{name}.json").read_text()
    assert run_case(name) == expected, (
        f"{name}: results changed; if on purpose, re-run that method's published runs at the "
        "new commit and rewrite with `python tests/golden_runs.py --write " + name + "`"
    )


@pytest.mark.parametrize("name", RESUMED)
def test_a_run_killed_and_resumed_gives_the_golden_summary(name):
    assert run_killed_then_resumed(name) == (GOLDEN / f"{name}.json").read_text()
