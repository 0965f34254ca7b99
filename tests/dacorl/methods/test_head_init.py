"""How a new context's head is initialised (SPEC 2.3, SharedHeads._add_head).

``random``: fresh weights, a copy of no head; ``random_head``: a copy of a uniformly chosen
existing head; ``nearest_head``: a copy of the head whose context centroid is nearest to the
new context's. The review of issue 13 found ``random`` copying head 0 left the suite green.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from compose_helpers import multihead
from omegaconf import OmegaConf

from dacorl.config import AlgoConfig
from dacorl.context import CRPContextDetector, Exploration, OracleContexts, SingleContext

torch.set_num_threads(1)

OBS, ACT = 2, 2


def config(head_init):
    return OmegaConf.create(
        {
            "method": {
                "name": "dacorl",
                "kd_lambda": 1.0,
                "distill_current_head": True,
                "distill_states": 0,
            },
            "algo": OmegaConf.structured(AlgoConfig(name="reinforce", hidden=12)),
            "head_init": {"name": head_init},
        }
    )


def expl(x) -> Exploration:
    return Exploration(np.asarray([x], dtype=float), None, 1)


def make(head_init, seed=0, contexts=None):
    torch.manual_seed(seed)
    contexts = contexts if contexts is not None else CRPContextDetector(0.5, 0.3)
    return multihead(
        config(head_init),
        OBS,
        ACT,
        contexts,
        expandable=True,
        distill=True,
        rng=np.random.default_rng(seed),
    )


def mark_heads(m):
    """Make the newest head distinct from every other (as training it would)."""
    k = m.layout.policy.num_heads - 1
    with torch.no_grad():
        for p in m.layout.policy.heads[k].parameters():
            p.add_(0.01 * (k + 1))


def same(a, b) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a.parameters(), b.parameters(), strict=True))


def copies_of(m, new):
    return [k for k in range(m.layout.policy.num_heads - 1) if same(m.layout.policy.heads[k], new)]


def grow(m, centres):
    """Found one context per centre (far apart: the detector opens each), marking heads."""
    for t, c in enumerate(centres):
        assert m.start_period(t, expl(c), 0) == t
        mark_heads(m)


def test_random_copies_no_head():
    # kills: random copying head 0 (or any head)
    m = make("random")
    grow(m, [(0, 0), (3, 0), (0, 3)])
    m.start_period(3, expl((3, 3)), 0)
    new = m.layout.policy.heads[3]
    assert copies_of(m, new) == []
    for k in range(3):  # not even one tensor of it is a copy
        for x, y in zip(m.layout.policy.heads[k].parameters(), new.parameters(), strict=True):
            assert not torch.equal(x, y)
    assert torch.equal(new.log_std, torch.zeros(ACT))  # fresh: log-std 0


def test_random_head_copies_the_head_the_method_rng_draws():
    # kills: not a copy, a copy of a fixed head, a draw that misses the last head
    m = make("random_head", seed=3)
    rng = np.random.default_rng(3)
    grow(m, [(0, 0)])
    sources = []
    for t in range(1, 9):
        m.start_period(t, expl((3.0 * t, 0)), 0)
        want = int(rng.integers(t))
        assert copies_of(m, m.layout.policy.heads[t]) == [want]
        sources.append(want)
        mark_heads(m)
    assert len(set(sources)) >= 3 and max(sources) >= 4


def test_random_head_reaches_every_existing_head():
    hits = set()
    for seed in range(12):
        m = make("random_head", seed=seed)
        grow(m, [(0, 0), (3, 0), (0, 3)])
        m.start_period(3, expl((3, 3)), 0)
        hits.update(copies_of(m, m.layout.policy.heads[3]))
    assert hits == {0, 1, 2}


@pytest.mark.parametrize(
    "new_centre,nearest", [((4.5, 0.5), 1), ((0.5, 4.5), 2), ((-1.5, -1.0), 0), ((-5.0, 4.0), 2)]
)
def test_nearest_head_copies_the_head_of_the_nearest_centroid(new_centre, nearest):
    # kills: argmax instead of argmin, a distance other than the Euclidean one, the new
    # context's own centroid compared, the last or first head copied regardless
    m = make("nearest_head")
    grow(m, [(0, 0), (3, 0), (0, 3)])
    det = m.contexts.model
    z = m.start_period(3, expl(new_centre), 0)
    assert z == 3 and m.layout.policy.num_heads == 4
    cents = det.centroids
    assert int(np.argmin(((cents[:3] - cents[3]) ** 2).sum(axis=1))) == nearest
    assert copies_of(m, m.layout.policy.heads[3]) == [nearest]


def test_nearest_head_with_oracle_centroids():
    m = make("nearest_head", contexts=OracleContexts())
    for t, (x, label) in enumerate([((0, 0), 7), ((4, 0), 3), ((0, 4), 9)]):
        m.start_period(t, expl(x), label)
        mark_heads(m)
    m.start_period(3, expl((3.5, 0.5)), 5)  # a new label nearest the label-3 context
    assert copies_of(m, m.layout.policy.heads[3]) == [1]


@pytest.mark.parametrize("head_init", ["random", "random_head", "nearest_head"])
def test_the_new_head_is_trained(head_init):
    # kills: the new head's parameters never registered with the optimiser
    m = make(head_init)
    grow(m, [(0, 0), (3, 0)])
    w = m.layout.policy.heads[1].out.weight.detach().clone()
    rng = np.random.default_rng(0)
    from dacorl.rollout import Rollout

    obs = rng.normal(size=(5, 4, m.layout.policy.obs_dim))
    act = np.stack([m.act(o, rng) for o in obs])
    m.update(Rollout(obs, act, rng.normal(size=(5, 4)), np.ones((5, 4), dtype=bool), obs[-1]))
    assert not torch.equal(m.layout.policy.heads[1].out.weight, w)
    registered = {id(p) for g in m.layout.algo.opt.param_groups for p in g["params"]}
    assert all(id(p) in registered for p in m.layout.policy.parameters())


def test_a_known_context_adds_no_head_and_trains_its_own():
    m = make("nearest_head")
    grow(m, [(0, 0), (3, 0)])
    assert m.start_period(2, expl((0.05, 0)), 0) == 0
    assert m.layout.policy.num_heads == 2 and m.layout.head == 0 and m.assignments == [0, 1, 0]
    assert m.num_contexts == 2


def test_naive_never_grows():
    torch.manual_seed(0)
    m = multihead(
        config("nearest_head"),
        OBS,
        ACT,
        SingleContext(),
        expandable=False,
        distill=False,
        rng=np.random.default_rng(0),
    )
    for t in range(3):
        assert m.start_period(t, None, t) == 0
    assert m.layout.policy.num_heads == 1 and m.layout.head == 0
    assert m.guards == []  # no distillation guard: no teacher
    with pytest.raises(KeyError):
        m.guard("distill")
    assert m.layout.mode == "single"
    assert not m.uses_features
