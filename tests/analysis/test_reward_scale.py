"""The reference returns that bracket a navigation return (docs/choices.md, the reward)."""

import numpy as np
import pytest

from analysis.reward_scale import default_dynamics, reference_returns, straight_walks


@pytest.fixture(scope="module")
def type1():
    dyn, horizon, _ = default_dynamics(1, 0)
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


def test_straight_walks_stop_where_a_puddle_blocks_and_reach_free_goals():
    got, free, labels = straight_walks(2, 0)
    assert len(got) == len(labels) == 50
    full = np.sqrt(2)  # (-0.5, -0.5) to (0.5, 0.5)
    assert free.any() and (got[free] > full - 0.02).all()  # a free walk reaches the goal box
    assert (got[~free] < full - 0.1).all() and (~free).any()  # others stop part of the way
    dyn, _, _ = default_dynamics(2, 0)
    # a blocked walk ends next to a puddle: one more straight step would enter it (on Type II
    # the walk stays on the diagonal, the per-axis clip cutting both components alike)
    unit = (dyn.goals - dyn.start) / full
    stop = dyn.start + unit * got[:, None]
    ahead = stop + np.clip(dyn.goals - stop, -0.1, 0.1)
    d = np.linalg.norm(ahead[:, None, :] - dyn.centres, axis=2)
    assert ((d <= np.array([0.1, 0.15, 0.2])).any(axis=1) | free).all()
