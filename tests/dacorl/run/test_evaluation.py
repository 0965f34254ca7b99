"""dacorl.evaluation.evaluate: every task run with its own key, results in task order.

``evaluate`` sorts the tasks by policy key to act in one slice per policy and must undo that
sort; with keys already sorted (the common case in a short test) a missing or inverted
un-sort is invisible, so these tests use unsorted keys.
"""

from __future__ import annotations

import numpy as np
import pytest

from dacorl.envs.base import BatchDynamics, TaskFamily
from dacorl.evaluation import evaluate
from dacorl.rollout import collect


class ConstantDynamics(BatchDynamics):
    """Raw observation 0; reward ``param + action``; episode ``b`` ends after ``1 + b % 2``
    steps when ``ends`` is set, else runs the whole horizon."""

    def __init__(self, params, ends):
        self.params = params[:, 0]
        self.ends = ends
        self.t = 0

    def reset(self):
        self.t = 0
        return np.zeros((len(self.params), 1))

    def step(self, actions, active):
        self.t += 1
        reward = self.params + actions[:, 0]
        done = np.zeros(len(self.params), dtype=bool)
        if self.ends:
            done = self.t >= 1 + np.arange(len(self.params)) % 2
        return np.zeros((len(self.params), 1)), reward, done


class ConstantFamily(TaskFamily):
    name = "constant"
    raw_obs_dim = 1
    act_dim = 1
    param_dim = 1
    horizon = 3
    param_low = np.zeros(1)
    param_high = np.ones(1)
    action_low = -np.ones(1)
    action_high = np.ones(1)

    def __init__(self, ends=False):
        self.ends = ends

    def make_dynamics(self, params, rng):
        return ConstantDynamics(params, self.ends)


class KeyedMethod:
    """Acts ``100 * key`` (+ noise unless deterministic) and checks each row's observation
    carries the parameter of the task its key belongs to."""

    def __init__(self, key_of_param):
        self.key_of_param = key_of_param
        self.calls = []

    def act_selected(self, obs, keys, rng, deterministic):
        self.calls.append((np.array(keys), deterministic))
        params = obs[:, 1]  # augmented observation [raw, param] (identity permutation)
        assert [self.key_of_param[round(p, 6)] for p in params] == list(keys)
        noise = 0.0 if deterministic else rng.normal(size=len(keys))
        return (100.0 * np.asarray(keys) + noise)[:, None]


PARAMS = np.array([[0.1], [0.2], [0.3], [0.4], [0.5]])
KEYS = np.array([2, 0, 1, 0, 2])


def run(keys, episodes=2, deterministic=True, family=None):
    family = family or ConstantFamily()
    method = KeyedMethod({round(p, 6): int(k) for p, k in zip(PARAMS[:, 0], keys, strict=True)})
    out = evaluate(
        method,
        family,
        PARAMS,
        np.arange(2),
        keys,
        episodes,
        np.random.default_rng(0),
        deterministic,
    )
    return out, method


def test_returns_come_back_in_task_order_with_unsorted_keys():
    # kills: results left in sorted order, the inverse permutation applied the wrong way,
    # tasks paired with the keys of other tasks
    out, method = run(KEYS)
    want = 3 * (PARAMS[:, 0] + 100.0 * KEYS)  # horizon 3, reward param + action
    assert np.allclose(out, want)
    keys_seen = method.calls[0][0]
    assert keys_seen.tolist() == sorted(np.repeat(KEYS, 2).tolist())  # one slice per policy


@pytest.mark.parametrize("keys", [[0, 0, 0, 0, 0], [4, 3, 2, 1, 0], [1, 0, 1, 0, 1]])
def test_task_order_for_other_key_patterns(keys):
    keys = np.array(keys)
    out, _ = run(keys)
    assert np.allclose(out, 3 * (PARAMS[:, 0] + 100.0 * keys))


def test_mean_over_the_episodes_of_each_task():
    # kills: the episodes of a task mixed with another task's, a sum instead of a mean
    fam = ConstantFamily(ends=True)  # episodes alternate 1 and 2 steps
    out, _ = run(KEYS, episodes=2, family=fam)
    per_step = PARAMS[:, 0] + 100.0 * KEYS
    assert np.allclose(out, per_step * (1 + 2) / 2)


def test_stochastic_acting_gets_the_generator_and_the_flag():
    out, method = run(KEYS, episodes=50, deterministic=False)
    assert method.calls[0][1] is False
    assert np.allclose(out, 3 * (PARAMS[:, 0] + 100.0 * KEYS), atol=1.5)
    assert not np.allclose(out, 3 * (PARAMS[:, 0] + 100.0 * KEYS), atol=1e-6)
    _, method = run(KEYS, deterministic=True)
    assert all(flag is True for _, flag in method.calls)


def test_evaluation_records_nothing():
    # evaluation needs no trajectories: record=False keeps rewards and mask only
    fam = ConstantFamily()
    from dacorl.envs.base import AugmentedBatch

    env = AugmentedBatch(fam, PARAMS, np.arange(2), np.random.default_rng(0))
    ro = collect(env, lambda o: np.zeros((len(o), 1)), fam.horizon, record=False)
    assert ro.obs is None and ro.actions is None
    assert np.allclose(ro.episode_returns, 3 * PARAMS[:, 0])


def test_stochastic_by_default_with_the_given_generator_and_no_trajectories(monkeypatch):
    # kills: deterministic acting by default, the evaluation generator not handed to the
    # simulator, trajectories recorded for nothing
    import dacorl.evaluation as ev

    seen = {}
    real_collect = ev.collect

    def spy(env, act, horizon, record=True):
        seen["record"] = record
        return real_collect(env, act, horizon, record=record)

    class Family(ConstantFamily):
        def make_dynamics(self, params, rng):
            seen["rng"] = rng
            return super().make_dynamics(params, rng)

    monkeypatch.setattr(ev, "collect", spy)
    method = KeyedMethod({round(p, 6): int(k) for p, k in zip(PARAMS[:, 0], KEYS, strict=True)})
    rng = np.random.default_rng(0)
    evaluate(method, Family(), PARAMS, np.arange(2), KEYS, 2, rng)
    assert method.calls[0][1] is False
    assert seen["rng"] is rng and seen["record"] is False
