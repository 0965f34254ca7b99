"""The old ``MultiHeadMethod`` as a composition, for the tests that pin its behaviour.

``multihead(cfg, obs_dim, act_dim, contexts, expandable=..., distill=..., rng=...)`` is DaCoRL's
(or Naive's, the Oracle's) composition: ``contexts`` (any model with assign/infer/centroids/
counts/num_contexts/last_posterior) x shared heads (``expandable`` or ``single``) x the
distillation guard (or none). One generator, ``rng``, is shared by the pieces.
"""

from __future__ import annotations

import numpy as np

from dacorl.context import OracleContexts
from dacorl.methods.compose import ComposedMethod
from dacorl.methods.contexts import FeatureContexts
from dacorl.methods.guards import Distillation
from dacorl.methods.layouts import SharedHeads


def multihead(
    cfg,
    obs_dim: int,
    act_dim: int,
    contexts,
    *,
    expandable: bool,
    distill: bool,
    rng: np.random.Generator,
) -> ComposedMethod:
    ctx = FeatureContexts(contexts, labelled=isinstance(contexts, OracleContexts))
    layout = SharedHeads(
        obs_dim,
        act_dim,
        cfg.algo,
        mode="expandable" if expandable else "single",
        head_init=cfg.head_init.name,
        rng=rng,
    )
    m = cfg.method
    guards = (
        [
            Distillation(
                m.kd_lambda, states=m.distill_states, current_head=m.distill_current_head, rng=rng
            )
        ]
        if distill
        else []
    )
    return ComposedMethod(str(m.name), ctx, layout, guards, rng=rng)
