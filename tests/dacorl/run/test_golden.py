"""The golden summaries (tests/golden_runs.py) are reproduced byte for byte, on one of the CPU
kinds they were recorded on."""

import golden_runs
import pytest
from golden_runs import (
    CASES,
    GOLDEN,
    PLATFORM_FILE,
    RESUMED,
    golden_texts,
    matching_kind,
    platform_kind,
    run_case,
    run_killed_then_resumed,
    write,
)


def test_recording_a_case_makes_other_kinds_stale_unless_adding_a_cpu(tmp_path, monkeypatch):
    monkeypatch.setattr(golden_runs, "GOLDEN", tmp_path)
    other = tmp_path / "other-cpu"
    other.mkdir()
    (other / PLATFORM_FILE).write_text("{}")
    (other / "case.json").write_text("old\n")
    write("case", "new\n", keep_others=True)
    here = platform_kind()[0]
    assert golden_texts("case") == {"other-cpu": "old\n", here: "new\n"}
    assert matching_kind("case", "old\n") == "other-cpu"
    assert matching_kind("case", "new\n") == here
    assert matching_kind("case", "neither\n") is None
    write("case", "newer\n")
    assert golden_texts("case") == {here: "newer\n"}


def test_every_case_has_a_recorded_summary_and_every_kind_says_where():
    for d in GOLDEN.iterdir():
        assert (d / PLATFORM_FILE).is_file(), f"{d.name}: a golden set without {PLATFORM_FILE}"
        assert {p.stem for p in d.glob("*.json")} - {"platform"} <= set(CASES), d.name
    for name in CASES:
        assert golden_texts(name), f"{name}: no golden summary on any CPU kind"


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_summary_is_byte_identical(name):
    text = run_case(name)
    assert matching_kind(name, text) is not None, (
        f"{name}: results differ from every recorded CPU kind's ({', '.join(golden_texts(name))}; "
        f"this one is {platform_kind()[0]}); if on purpose, re-run that method's published runs "
        f"at the new commit and record with `python tests/golden_runs.py --write {name}`"
    )


@pytest.mark.parametrize("name", RESUMED)
def test_a_run_killed_and_resumed_gives_the_golden_summary(name):
    assert matching_kind(name, run_killed_then_resumed(name)) is not None
