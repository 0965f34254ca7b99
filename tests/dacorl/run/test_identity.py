"""A run's identity: which config differences refuse a resume."""

import json

import pytest
from omegaconf import OmegaConf

from dacorl import identity, runner
from dacorl.config import ConfigError
from dacorl.identity import ADDED_KEYS, differences


def test_a_key_added_later_matches_its_default_only():
    old = {"seed": 0, "context": {"alpha": 0.5, "sigma": 0.25}}  # recorded before the key
    same = {"seed": 0, "context": {"alpha": 0.5, "sigma": 0.25, "features": "mean"}}
    changed = {"seed": 0, "context": {"alpha": 0.5, "sigma": 0.25, "features": "standardized"}}
    assert ADDED_KEYS["context.features"] == "mean"
    assert differences(old, same) == []
    assert differences(old, changed) == ["context.features: 'mean' -> 'standardized'"]


def test_reinforce_runs_recorded_before_the_baseline_option_match_its_default():
    old = {"algo": {"name": "reinforce", "lr": 0.02}}
    now = {"algo": {"name": "reinforce", "lr": 0.02, "baseline": "none", "baseline_ridge": 1e-5}}
    assert differences(old, now) == []
    variant = {"algo": {**now["algo"], "baseline": "linear"}}
    assert differences(old, variant) == ["algo.baseline: 'none' -> 'linear'"]


def test_any_other_difference_is_named():
    a = {"seed": 0, "context": {"sigma": 0.25}}
    b = {"seed": 1, "context": {"sigma": 0.25, "extra": 3}}
    assert differences(a, b) == ["context.extra: '(absent)' -> 3", "seed: 0 -> 1"]
    assert differences(a, a) == []


def _dir_begun_at(tmp_path, commit: str, monkeypatch):
    monkeypatch.setattr(identity, "git_info", lambda: {"commit": commit, "dirty": "false"})
    (tmp_path / identity.IDENTITY).write_text(
        json.dumps({"config": {"seed": 0}, "git": identity.git_info()})
    )
    return tmp_path


def test_an_interrupted_run_resumes_only_at_the_commit_it_began_with(tmp_path, monkeypatch):
    run = _dir_begun_at(tmp_path, "a" * 40, monkeypatch)
    identity.check_commit(run)  # same commit: continues
    monkeypatch.setattr(identity, "git_info", lambda: {"commit": "b" * 40, "dirty": "false"})
    with pytest.raises(
        ConfigError, match="at commit bbbbbbb, but the run .* began at commit aaaaaaa"
    ):
        identity.check_commit(run)
    monkeypatch.setattr(identity, "git_info", lambda: {"commit": "unknown", "dirty": "unknown"})
    identity.check_commit(run)  # no git here: nothing to compare
    (run / identity.IDENTITY).write_text('{"config": {"seed": 0}}')  # recorded before commits
    monkeypatch.setattr(identity, "git_info", lambda: {"commit": "b" * 40, "dirty": "false"})
    identity.check_commit(run)


def test_the_runner_checks_the_commit_of_unfinished_runs_only(tmp_path, monkeypatch):
    run = _dir_begun_at(tmp_path, "a" * 40, monkeypatch)
    monkeypatch.setattr(identity, "git_info", lambda: {"commit": "b" * 40, "dirty": "false"})
    monkeypatch.setattr(runner, "check_identity", lambda out_dir, cfg: None)
    cfg = OmegaConf.create({"seed": 0})
    assert runner.check_run_dir(run, cfg, resume=True) is None  # nothing to continue yet
    (run / runner.LATEST).write_bytes(b"")  # an interrupted run: refused at another commit
    with pytest.raises(ConfigError, match="began at commit aaaaaaa"):
        runner.check_run_dir(run, cfg, resume=True)
    (run / "summary.json").write_text('{"R_bar_ave": 1.0}')  # finished: skipped, not refused
    assert runner.check_run_dir(run, cfg, resume=True) == {"R_bar_ave": 1.0}
