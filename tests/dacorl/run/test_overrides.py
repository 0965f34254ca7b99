"""A run made through dacorl.runner.run, without launch/train.py, records the overrides its
config carries (dacorl/overrides.py), so the analysis keeps an edited run out of its cell."""

from __future__ import annotations

import pytest

from analysis.departures import departures, read_overrides
from dacorl.config import compose_config
from dacorl.overrides import inferred_overrides
from dacorl.runner import run
from dacorl.tracking import read_mcap

SMOKE = ["protocol=smoke", "tasks.num_tasks=2", "tracking.rerun=false", "progress=false"]


def _departures_of_run(tmp_path, cfg) -> str:
    out = tmp_path / "run"
    run(cfg, out)
    assert not (out / ".hydra").exists()  # what the analysis reads is the MCAP's copy
    _, meta = read_mcap(out / "metrics.mcap")
    return departures(read_overrides(out, meta), cfg.method.name)


def test_a_config_edited_in_python_is_a_variant_of_its_cell(tmp_path):
    cfg = compose_config(["env=navigation_type2", "method=naive", *SMOKE])
    cfg.algo.lr = 0.05
    assert _departures_of_run(tmp_path, cfg) == "algo.lr=0.05"


def test_an_unedited_config_departs_from_nothing(tmp_path):
    cfg = compose_config(["env=navigation_type1", "method=naive", "seed=3", *SMOKE])
    assert _departures_of_run(tmp_path, cfg) == ""


def test_the_overrides_name_the_group_choices_and_every_changed_leaf():
    cfg = compose_config(["env=navigation_type3", "algo=ppo", "method=oracle", "seed=2"])
    got = inferred_overrides(cfg)
    assert got[:5] == [
        "env=navigation_type3",
        "algo=ppo",
        "method=oracle",
        "head_init=nearest_head",
        "protocol=quick",
    ]
    assert got[5:] == ["seed=2"]  # algo=ppo is a choice here, not a list of changed leaves
    cfg.context.sigma = 0.1
    assert inferred_overrides(cfg)[5:] == ["context.sigma=0.1", "seed=2"]
    # the env's own algo is no choice of the run's (as on a command line without algo=)
    assert inferred_overrides(compose_config(["env=navigation_type3", "method=oracle"])) == [
        "env=navigation_type3",
        "method=oracle",
        "head_init=nearest_head",
        "protocol=quick",
    ]


@pytest.mark.parametrize("edit", ["method.name=oracle_networks"])
def test_a_name_that_is_no_option_file_records_nothing_rather_than_a_guess(edit):
    cfg = compose_config(["method=oracle", edit])
    assert inferred_overrides(cfg) is None
