"""The reference returns that bracket a navigation return (docs/choices.md, the reward)."""

import numpy as np
import pytest

from analysis.reward_scale import default_dynamics, reference_returns


@pytest.fixture(scope="module")
def type1():
    dyn, horizon = default_dynamics(1, 0)
    assert horizon == 100 and (dyn.start == 0).all()
    return reference_returns(1, 0), np.linalg.norm(dyn.goals, axis=1)


def test_standing_still_pays_the_start_distance_at_every_step(type1):
    r, dist = type1
    assert r["still", "plain"] == pytest.approx(-100 * dist.mean())
    assert r["still", "squared"] == pytest.approx(-100 * (dist**2).mean())


def test_walking_straight_reaches_the_goal_and_ends(type1):
    r, dist = type1
    # at most ceil(d / 0.1) steps of at most d each, plus a little control cost
    bound = -(dist * np.ceil(dist / 0.1 + 1)).mean() - 0.02 * 100
    assert r["still", "plain"] / 10 < r["straight", "plain"]
    assert bound < r["straight", "plain"]
    assert r["straight", "squared"] > r["straight", "plain"]  # all distances are below 1


def test_the_blocked_walk_on_type2_is_worse_than_walking_free():
    r = reference_returns(2, 0)
    # start (-0.5, -0.5), goal (0.5, 0.5): 100 steps still is exactly sqrt(2) a step
    assert r["still", "plain"] == pytest.approx(-100 * np.sqrt(2))
    assert r["still", "squared"] == pytest.approx(-200)
    assert r["straight", "plain"] < -15  # free, the diagonal walk would return about -6.4
