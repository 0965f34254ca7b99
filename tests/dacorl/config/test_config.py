from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from dacorl.config import ConfigError, register_configs, validate

CONF = Path(__file__).resolve().parents[3] / "conf"
GROUPS = ["env", "method", "algo", "head_init", "protocol"]
register_configs()


def options(group):
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def cfg_for(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in options(g)])
def test_every_option_composes_and_validates(group, option):
    cfg = cfg_for(f"{group}={option}")
    validate(cfg)
    node = cfg[group] if group != "env" else cfg.env
    assert node.name == option
    OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)


def test_required_groups_and_pinned_keys():
    assert {"navigation_type1", "navigation_type2", "navigation_type3"} <= set(options("env"))
    assert {"dacorl", "oracle", "naive"} <= set(options("method"))
    assert set(options("head_init")) == {"random", "random_head", "nearest_head"}
    assert {"paper", "quick", "smoke"} <= set(options("protocol"))
    cfg = cfg_for()
    assert cfg.head_init.name == "nearest_head" and cfg.protocol.name == "quick"
    for key in [
        "seed",
        "tasks.seed",
        "tasks.num_tasks",
        "protocol.iterations_per_task",
        "protocol.eval_every",
        "context.alpha",
        "context.sigma",
        "method.kd_lambda",
        "eval.episodes",
    ]:
        assert OmegaConf.select(cfg, key) is not None, key


def test_protocol_presets():
    p = cfg_for("protocol=paper").protocol
    q = cfg_for("protocol=quick").protocol
    assert (p.iterations_per_task, p.eval_every) == (1000, 100)
    assert (q.iterations_per_task, q.eval_every) == (100, 10)
    # the same number of tests per task
    assert p.iterations_per_task // p.eval_every == q.iterations_per_task // q.eval_every


def test_each_env_selects_its_algorithm_and_the_user_can_override():
    assert cfg_for("env=navigation_type2").algo.name == "reinforce"
    assert cfg_for("env=navigation_type2", "algo.lr=0.01").algo.lr == 0.01


def test_typos_and_wrong_types_fail_at_compose():
    with pytest.raises(Exception, match="alpah"):
        cfg_for("context.alpah=0.3")
    with pytest.raises(Exception, match="abc"):
        cfg_for("context.alpha=abc")
    with pytest.raises(Exception, match="kd_lamda"):
        cfg_for("method=naive", "method.kd_lamda=0.5")
    with pytest.raises(Exception, match="long_window"):  # the reward-shift detector's key
        cfg_for("method=dacorl", "method.long_window=5")


@pytest.mark.parametrize(
    "override,key",
    [
        ("context.alpha=-0.1", "context.alpha"),
        ("context.sigma=0", "context.sigma"),
        ("method.kd_lambda=1.5", "method.kd_lambda"),
        ("protocol.eval_every=7", "protocol.eval_every"),
        ("tasks.num_tasks=60", "tasks.num_tasks"),
    ],
)
def test_validate_names_the_key(override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        validate(cfg_for(override))


@pytest.mark.parametrize(
    "overrides,needle",
    [
        (["env=navigation_type9"], "navigation_type1"),  # lists the options
        (["method=foo"], "dacorl"),
        (["context.alpha=-1"], "context.alpha must be >= 0"),
        (["context.sigma=0"], "context.sigma must be > 0"),
        (["method.kd_lambda=2"], "method.kd_lambda must be in [0, 1]"),
        (["protocol.eval_every=3"], "protocol.eval_every must be a divisor"),
    ],
)
def test_bad_input_stops_with_one_line_and_leaves_no_run_dir(
    run_train, tmp_path, overrides, needle
):
    run_dir = tmp_path / "run"
    proc = run_train(*overrides, "protocol=smoke", f"hydra.run.dir={run_dir}", check=False)
    assert proc.returncode != 0
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not run_dir.exists()


_REFUSE_IN_PROCESS = """
import runpy, sys
sys.argv = ["launch/train.py", "context.alpha=-1", "protocol=smoke", "hydra.run.dir={run}"]
try:
    runpy.run_path("launch/train.py", run_name="__main__")
except SystemExit as e:
    print("exit", e.code)
print("torch loaded:", "torch" in sys.modules)
"""


def test_bad_input_is_refused_before_torch_loads(tmp_path):
    """The entry point imports the runner (torch) only after the checks: a refusal costs about
    a second, not torch's import (docs/speed.md, "Start-up")."""
    import subprocess
    import sys

    repo = CONF.parent
    code = _REFUSE_IN_PROCESS.format(run=tmp_path / "run")
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=repo, capture_output=True, text=True, timeout=120
    )
    assert "context.alpha must be >= 0" in proc.stderr
    assert proc.stdout.split("\n")[:2] == ["exit 2", "torch loaded: False"], proc.stdout
    assert not (tmp_path / "run").exists()


def test_non_writable_output_dir(run_train, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        import os

        if os.access(locked, os.W_OK):  # root ignores permission bits
            target = "/proc/dacorl_run"
        else:
            target = str(locked / "run")
        proc = run_train("protocol=smoke", f"hydra.run.dir={target}", check=False)
        assert proc.returncode != 0
        assert "writable" in proc.stderr and "Traceback" not in proc.stderr
        assert not Path(target).exists()
    finally:
        locked.chmod(0o700)


def test_bad_value_in_a_sweep_job_leaves_no_job_dir(run_train, tmp_path):
    proc = run_train(
        "-m",
        "protocol=smoke",
        "context.alpha=-1",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
        check=False,
    )
    assert proc.returncode != 0 and "context.alpha must be >= 0" in proc.stderr
    assert not any((tmp_path / "sweep").glob("*/summary.json"))
    assert not any(p.is_dir() for p in (tmp_path / "sweep").glob("0_*"))


@pytest.mark.parametrize(
    "overrides,key",
    [
        (["context.alpha=nan"], "context.alpha"),
        (["context.sigma=inf"], "context.sigma"),
        (["algo.lr=nan"], "algo.lr"),
        (["tasks.cluster_std=nan"], "tasks.cluster_std"),
        (["algo.gamma=2"], "algo.gamma"),
        (["algo.gamma=0"], "algo.gamma"),
        (["algo.hidden=0"], "algo.hidden"),
        (["seed=-1"], "seed"),
        (["seed=4294967296"], "seed"),
        (["tasks.seed=-3"], "tasks.seed"),
        (["env=hopper", "algo.clip=0"], "algo.clip"),
        (["env=hopper", "algo.gae_lambda=1.5"], "algo.gae_lambda"),
        (["method=cdkd", "method.num_contexts=0"], "method.num_contexts"),
        (["method=cdkd", "method.num_contexts=many"], "method.num_contexts"),
    ],
)
def test_non_finite_and_out_of_range_values_are_refused_by_name(overrides, key):
    with pytest.raises(ConfigError, match=rf"^{key.replace('.', r'[.]')} must be"):
        validate(cfg_for(*overrides))


def test_cdkd_takes_auto_or_a_fixed_k():
    validate(cfg_for("method=cdkd"))
    assert cfg_for("method=cdkd").method.num_contexts == "auto"
    validate(cfg_for("method=cdkd", "method.num_contexts=4"))


def test_a_refused_sweep_job_never_deletes_a_finished_run(run_train, tmp_path):
    import shutil

    fixture = (
        CONF.parent
        / "tests/fixtures/runs/table1_navigation/smoke/navigation_type1"
        / "dacorl/seed0"
    )
    job = tmp_path / "sweep" / "0_navigation_type1_dacorl_seed0"
    shutil.copytree(fixture, job)
    before = (job / "summary.json").read_bytes()
    proc = run_train(
        "-m",
        "protocol=smoke",
        "seed=0,1",
        "eval.episodes=0",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
        check=False,
    )
    assert proc.returncode != 0 and "eval.episodes must be >= 1" in proc.stderr
    assert (job / "summary.json").read_bytes() == before  # the finished run is still there
    assert (job / "metrics.mcap").exists()


@pytest.mark.parametrize(
    "override,key",
    [
        ("method.variant=foo", "method.variant"),
        ("method.target=x", "method.target"),
        ("method.sigma=0", "method.sigma"),
        ("method.window=0", "method.window"),
    ],
)
def test_llirl_keys_are_checked_before_any_work(override, key):
    with pytest.raises(ConfigError, match=rf"^{key.replace('.', r'[.]')} must be"):
        validate(cfg_for("method=llirl", override))


@pytest.mark.parametrize(
    "group,schema",
    [
        ("env", "env_schema"),
        ("method", "method_schema"),
        ("algo", "ppo_schema"),
        ("protocol", "protocol_schema"),
    ],
)
def test_schemas_are_not_options_of_their_groups(tmp_path, run_train, group, schema):
    # the typed schemas live in the schema/<group> groups: `env=env_schema` is no option
    from hydra.core.config_store import ConfigStore

    from dacorl.config import register_configs

    register_configs()
    assert not any(schema in k for k in ConfigStore.instance().repo.get(group, {}))
    smoke = [] if group == "protocol" else ["protocol=smoke"]  # a later override would win
    out = run_train(f"{group}={schema}", *smoke, f"hydra.run.dir={tmp_path / 'r'}", check=False)
    assert out.returncode != 0 and f"Could not find '{group}/{schema}'" in out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "r").exists()
