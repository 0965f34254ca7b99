"""``/episodes``: what the agent does, recorded at the end of each period.

For navigation, a few test episodes of the period's task, run with the head the method selects
for it at that test, as 2-D paths, with the task's goal and puddles: the record the rerun sink
draws in its behaviour view. Other families return ``None`` for now: rendered MuJoCo episodes
(``render_mode="rgb_array"``, a video per period) are the hook's next user.

The episodes draw from their own random stream (``rng``: pass a dedicated learning stream, e.g.
``streams.learning(seed, "episodes", period)``) and use only ``method.act_selected``, which
draws from that generator: the run's other streams, and so its results, are unchanged.
"""

from __future__ import annotations

import numpy as np

from dacorl.envs.base import AugmentedBatch
from dacorl.rollout import collect

EPISODES = 3  # paths per period: about 2.4 kB each in run.rrd


def period_episodes(loop, test: dict, rng: np.random.Generator,
                    episodes: int = EPISODES) -> dict | None:
    """The ``/episodes`` record for the period ``test`` (the period's last ``/test`` record)
    ended; ``loop`` is the :class:`dacorl.loop.ContinualLoop` (its setup, method, settings)."""
    from dacorl.envs.navigation import PUDDLE_RADII, NavigationFamily, split_params

    family = loop.setup.family
    if not isinstance(family, NavigationFamily) or episodes <= 0:
        return None
    seq, p = loop.setup.tasks, int(test["period"])
    key = int(np.asarray(test["policy_keys"])[p])
    params = np.asarray(seq.params[p], dtype=np.float64)
    env = AugmentedBatch(family, np.repeat(params[None], episodes, axis=0), seq.perm, rng)
    keys = np.full(episodes, key)
    ro = collect(env, lambda o: loop.method.act_selected(o, keys, rng, loop.s.deterministic),
                 family.horizon)
    inv = np.argsort(seq.perm)  # observations are concat(raw, params)[:, perm]
    raw = ro.obs[:, :, inv][:, :, :2]
    last = ro.last_obs[:, inv][:, :2]
    paths = [np.vstack([raw[ro.mask[:, b], b], last[b:b + 1]]).round(4).tolist()
             for b in range(episodes)]
    goals, centres = split_params(family.nav_type, params)
    return {"global_iteration": int(test["global_iteration"]), "period": p, "task": p,
            "policy_keys": keys.tolist(),
            "returns": [round(float(x), 4) for x in ro.episode_returns],
            "paths": paths, "start": np.asarray(family.start, float).tolist(),
            "goal": goals[0].tolist(),
            "puddles": [] if centres is None else
            np.column_stack([centres[0], PUDDLE_RADII]).tolist()}
