"""Test-time policy selection (SPEC 2.5): keys from the detector's ``infer`` on the cached
exploration features, the Oracle by label, Naive always 0; acting with per-row heads."""

from __future__ import annotations

import numpy as np
import torch
from compose_helpers import multihead
from omegaconf import OmegaConf

from dacorl.config import AlgoConfig
from dacorl.context import CRPContextDetector, Exploration, OracleContexts, SingleContext

torch.set_num_threads(1)

OBS, ACT = 2, 2
CENTRES = [(0.0, 0.0), (3.0, 0.0), (0.0, 3.0)]


def config():
    return OmegaConf.create(
        {
            "method": {
                "name": "dacorl",
                "kd_lambda": 1.0,
                "distill_current_head": True,
                "distill_states": 0,
            },
            "algo": OmegaConf.structured(AlgoConfig(name="reinforce", hidden=12)),
            "head_init": {"name": "random"},
        }
    )


def expl(xs) -> Exploration:
    return Exploration(np.asarray(xs, dtype=float).reshape(len(xs), -1), None, 1)


def make(contexts, expandable=True):
    torch.manual_seed(0)
    return multihead(
        config(),
        OBS,
        ACT,
        contexts,
        expandable=expandable,
        distill=expandable,
        rng=np.random.default_rng(0),
    )


def test_dacorl_keys_are_the_detector_infer_on_the_cached_features():
    # kills: keys not from infer (e.g. assign, which moves the detector), all zeros, the
    # features of another task, the training-time head used for every task
    m = make(CRPContextDetector(0.5, 0.3))
    for t, c in enumerate(CENTRES):
        m.start_period(t, expl([c]), 0)
    assert m.num_contexts == 3
    feats = [(2.9, 0.3), (0.1, -0.2), (0.2, 2.6), (3.1, 0.0), (-0.1, 3.3), (1.4, 0.0)]
    det = m.contexts.model
    state = (det.centroids.copy(), det.counts.copy())
    keys = m.select(expl(feats), np.array([9, 9, 9, 9, 9, 9]))
    assert keys.tolist() == [det.infer(np.asarray(x)) for x in feats] == [1, 0, 2, 1, 2, 0]
    assert np.array_equal(det.centroids, state[0]) and np.array_equal(det.counts, state[1])
    assert m.num_contexts == 3 and m.layout.head == 2  # selection leaves training state alone


def test_oracle_routes_by_label_not_by_feature():
    # kills: the Oracle inferring from features, labels ignored, the label index not kept
    m = make(OracleContexts())
    for t, (c, label) in enumerate(zip(CENTRES, [7, 3, 9], strict=True)):
        m.start_period(t, expl([c]), label)
    # features that sit on another context's centroid: the label decides
    feats = [CENTRES[2], CENTRES[0], CENTRES[1], CENTRES[0]]
    keys = m.select(expl(feats), np.array([3, 9, 7, 3]))
    assert keys.tolist() == [1, 2, 0, 1]


def test_oracle_unknown_label_goes_to_the_nearest_centroid():
    m = make(OracleContexts())
    for t, (c, label) in enumerate(zip(CENTRES, [7, 3, 9], strict=True)):
        m.start_period(t, expl([c]), label)
    keys = m.select(expl([(2.5, 0.4), (0.3, 2.0)]), np.array([42, 43]))
    assert keys.tolist() == [1, 2]


def test_oracle_contexts_number_labels_by_first_appearance_with_running_centroids():
    o = OracleContexts()
    assert o.assign(np.array([1.0, 1.0]), 5) == 0
    assert o.assign(np.array([4.0, 0.0]), 2) == 1
    assert o.assign(np.array([3.0, 3.0]), 5) == 0
    assert np.allclose(o.centroids, [[2.0, 2.0], [4.0, 0.0]])
    assert np.allclose(o.counts, [2, 1]) and o.num_contexts == 2
    assert np.array_equal(o.last_posterior, [1.0, 0.0])
    assert o.infer(np.array([4.0, 0.0]), 5) == 0 and o.infer(np.array([2.1, 2.0]), 1) == 0


def test_naive_selects_its_single_head_for_every_task():
    m = make(SingleContext(), expandable=False)
    m.start_period(0, None, 0)
    keys = m.select(None, np.array([0, 3, 1]))
    assert keys.tolist() == [0, 0, 0] and len(keys) == 3
    assert keys.dtype.kind == "i"  # policy keys are integers (logged as such)
    assert SingleContext().infer() == 0 and m.num_contexts == 1


def test_act_selected_acts_each_row_with_its_key_in_any_order():
    # kills: one head for every row, runs of keys mis-sliced when rows are not sorted
    m = make(CRPContextDetector(0.5, 0.3))
    for t, c in enumerate(CENTRES):
        m.start_period(t, expl([c]), 0)
    with torch.no_grad():
        for k, h in enumerate(m.layout.policy.heads):
            h.out.bias.fill_(10.0 * k)
            h.log_std.fill_(-20.0)
    obs = np.random.default_rng(0).normal(size=(7, OBS))
    keys = np.array([2, 0, 0, 1, 2, 2, 0])
    det = m.act_selected(obs, keys, None, True)
    want = np.stack(
        [
            m.layout.policy.act_numpy(obs[i : i + 1], int(k), None, True)[0]
            for i, k in enumerate(keys)
        ]
    )
    assert np.allclose(det, want, atol=1e-5)
    sto = m.act_selected(obs, keys, np.random.default_rng(1), False)
    assert np.allclose(sto, want, atol=1e-4)  # std e^-20: sampling adds nothing visible
    assert not np.allclose(det[0], det[1])  # the heads really differ


def test_context_state_reports_the_detector():
    m = make(CRPContextDetector(0.5, 0.3))
    for t, c in enumerate(CENTRES[:2]):
        m.start_period(t, expl([c]), 0)
    s = m.context_state()
    assert s["num_contexts"] == 2
    assert np.allclose(s["centroids"], m.contexts.model.centroids)
    assert s["counts"] == [1.0, 1.0]
    assert np.allclose(s["posterior"], m.contexts.model.last_posterior)
    assert len(s["posterior"]) == 2  # over the context kept and the new one
    assert s["posterior_new"] is True  # the viewer labels the last bar "new"
    o = make(OracleContexts())
    o.start_period(0, expl([CENTRES[0]]), 0)
    o.start_period(1, expl([CENTRES[1]]), 1)
    assert o.context_state()["posterior"] == [0.0, 1.0]  # one-hot over the existing two
    assert o.context_state()["posterior_new"] is False


def test_oracle_selection_refuses_features_and_labels_of_different_lengths():
    import pytest

    m = make(OracleContexts())
    m.start_period(0, expl([CENTRES[0]]), 1)
    with pytest.raises(ValueError):
        m.select(expl([CENTRES[0], CENTRES[1]]), np.array([1]))
