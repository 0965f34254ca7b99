import numpy as np
import pytest

from dacorl.metrics import adjusted_rand_index, forgetting, r_bar_ave
from dacorl.rollout import Rollout


def test_forgetting_on_a_hand_made_transfer_matrix():
    # R[i, j]: task i at the end of period j
    R = np.array([[-10.0, -12.0, -15.0], [-30.0, -8.0, -9.0], [-40.0, -35.0, -5.0]])
    # F_i = R_i(i) - R_i(T): 5, 1, 0 -> 2
    assert forgetting(R) == pytest.approx(2.0)
    # during the run (two periods done): F over tasks 0, 1 against column 1
    assert forgetting(R[:, :2]) == pytest.approx(((-10 + 12) + 0) / 2)


def test_negative_forgetting_is_backward_transfer():
    R = np.array([[-10.0, -5.0], [-20.0, -6.0]])
    assert forgetting(R) == pytest.approx(((-10 + 5) + 0) / 2)


def test_r_bar_ave_is_the_mean_of_all_tests():
    assert r_bar_ave([-1.0, -2.0, -6.0]) == pytest.approx(-3.0)
    assert np.isnan(r_bar_ave([]))


@pytest.mark.parametrize(
    "a,b,want",
    [
        ([0, 0, 1, 1], [1, 1, 0, 0], 1.0),  # same partition, other names
        ([0, 0, 0, 0], [0, 0, 0, 0], 1.0),
        ([0, 0, 1, 1], [0, 0, 0, 0], 0.0),  # one cluster for everything: chance level
        ([0, 0, 1, 1, 2, 2], [0, 0, 1, 2, 2, 2], 0.4444444444444444),
    ],
)
def test_adjusted_rand_index_by_hand(a, b, want):
    assert adjusted_rand_index(a, b) == pytest.approx(want)


def test_ari_hand_computation():
    # contingency [[2,0,0],[0,1,1],[0,0,2]]: sum_ij C2 = 1+0+1 = 2; rows 1,1,1 -> 3; cols
    # (2,1,3) -> 1+0+3 = 4; expected 3*4/15 = 0.8; max (3+4)/2 = 3.5 -> (2-0.8)/(3.5-0.8)
    assert adjusted_rand_index([0, 0, 1, 1, 2, 2], [0, 0, 1, 2, 2, 2]) == pytest.approx(1.2 / 2.7)


def test_discounted_returns_to_go_stop_at_the_episode_end():
    rewards = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 0.0]])
    mask = np.array([[True, True], [True, True], [True, False]])
    ro = Rollout(None, None, rewards, mask, None)
    g = ro.discounted_returns(0.5)
    assert np.allclose(g[:, 0], [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3])
    assert np.allclose(g[:, 1], [1.5, 1, 0])
    assert np.allclose(ro.episode_returns, [6, 2])
