"""Context models as a method sees them (registry.CONTEXT_MODELS): where z_t comes from.

Each adapts one model to the same hooks: ``assign`` (a task begins: its label z_t),
``after_update`` (a training batch was used: a detected shift, or None), ``select`` (test
time: a context key per task), and what the run record logs about it. The models themselves
live with their maths: :mod:`dacorl.context` (CRP, labels), :mod:`dacorl.methods.cdkd`
(k-means), :mod:`dacorl.methods.llirl` (environment models), :mod:`dacorl.methods.crlunsup`
(reward shifts).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dacorl.context import SingleContext
from dacorl.context.features import Exploration
from dacorl.methods.crlunsup import RewardShiftDetector
from dacorl.methods.llirl import ModelLibrary, ModelStack, make_windows, raw_rollout
from dacorl.rollout import Rollout
from dacorl.state import load_vars, plain_vars


class Shift(NamedTuple):
    """A change detected inside a task: the new label, how many batches back the drop began."""

    segment: int
    onset: int
    text: str


class ContextModel:
    """Default hooks; ``uses_features``: the model needs each task's random-policy episodes."""

    uses_features = True

    def __init__(self):
        self.events: list[tuple[str, str]] = []  # (kind, text), drained by the method

    @property
    def num_contexts(self) -> int:
        raise NotImplementedError

    def assign(self, exploration: Exploration | None, label: int) -> int:
        raise NotImplementedError

    def after_update(self, rollout: Rollout, losses: dict, update: int) -> Shift | None:
        return None

    def select(self, exploration: Exploration | None, labels: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def context_state(self) -> dict:
        return {"num_contexts": self.num_contexts}

    def summary_extra(self) -> dict:
        return {}

    def state_dict(self) -> dict:
        raise NotImplementedError

    def load_state_dict(self, state: dict) -> None:
        raise NotImplementedError


class FeatureContexts(ContextModel):
    """A model over task features with ``assign``/``infer`` (CRP, labels, single, k-means);
    ``labelled``: it is also told each task's generating cluster (the Oracle)."""

    def __init__(self, model, *, labelled: bool = False):
        super().__init__()
        self.model = model
        self.labelled = labelled
        self.uses_features = not isinstance(model, SingleContext)

    @property
    def num_contexts(self) -> int:
        return self.model.num_contexts

    @property
    def centroids(self) -> np.ndarray:
        return self.model.centroids

    def assign(self, exploration, label):
        feature = None if exploration is None else exploration.features[0]
        observe = getattr(self.model, "observe", None)  # context.features=standardized
        if observe is not None:
            observe(exploration)
        if self.labelled:
            return self.model.assign(feature, label)
        return self.model.assign(feature)

    def select(self, exploration, labels):
        features = exploration.features
        if self.labelled:
            pairs = zip(features, labels, strict=True)
            return np.array([self.model.infer(x, y) for x, y in pairs])
        return np.array([self.model.infer(x) for x in features])

    def context_state(self):
        c = self.model
        return {
            "num_contexts": c.num_contexts,
            "posterior": np.asarray(c.last_posterior).tolist(),
            "posterior_new": bool(getattr(c, "posterior_has_new", True)),
            "counts": c.counts.tolist(),
            "centroids": c.centroids.tolist(),
        }

    def state_dict(self):
        return {"model": plain_vars(self.model)}

    def load_state_dict(self, state):
        load_vars(self.model, state["model"])


class KMeansContexts(FeatureContexts):
    """CDKD's sequential k-means; K and where it came from (``fixed`` or ``auto``)."""

    def __init__(self, model, k_source: str):
        super().__init__(model)
        self.k_source = k_source

    @property
    def k(self) -> int:
        return self.model.k

    def summary_extra(self):
        return {
            "cdkd": {
                "K": self.model.k,
                "K_source": self.k_source,
                "counts": self.model.counts.tolist(),
            }
        }


class RewardShiftContexts(ContextModel):
    """CRL-Unsup: a new segment whenever the training return drops (no exploration)."""

    uses_features = False

    def __init__(self, detector: RewardShiftDetector):
        super().__init__()
        self.detector = detector
        self.segment = 0
        self.detected_shifts: list[int] = []  # updates (= global iterations) of the detections

    @property
    def num_contexts(self) -> int:
        return self.segment + 1  # detected segments

    def assign(self, exploration, label):
        return self.segment

    def after_update(self, rollout, losses, update):
        d = self.detector
        fired = d.push(float(rollout.episode_returns.mean()))
        if np.isfinite(d.diff):
            losses["reward_diff"] = d.diff
        if not fired:
            return None
        self.segment += 1  # detections lag the change they see: this period starts it
        self.detected_shifts.append(update)
        return Shift(
            self.segment,
            d.onset,
            f"reward shift detected: diff {d.diff:.3f} < "
            f"threshold {d.threshold:g}; segment {self.segment}",
        )

    def select(self, exploration, labels):
        return np.zeros(len(labels), dtype=int)

    def state_dict(self):
        return {
            "detector": plain_vars(self.detector),
            "segment": self.segment,
            "detected_shifts": list(self.detected_shifts),
        }

    def load_state_dict(self, state):
        load_vars(self.detector, state["detector"])
        self.segment = int(state["segment"])
        self.detected_shifts = list(state["detected_shifts"])

    def summary_extra(self):
        d = self.detector
        return {
            "detected_shifts": list(self.detected_shifts),
            "crlunsup": {
                "threshold": d.threshold,
                "long_window": d.long.maxlen,
                "short_window": d.short.maxlen,
                "cooldown": d.cooldown,
            },
        }


class EnvModelContexts(ContextModel):
    """LLIRL: a CRP mixture of environment models over windows of each task's raw-state
    exploration episodes (the library is sized at the first task, by the raw observation)."""

    def __init__(
        self,
        act_dim: int,
        *,
        window: int,
        stride: int,
        target: str,
        variant: str,
        library_args: dict,
        rng: np.random.Generator,
    ):
        super().__init__()
        if window < 1 or stride < 1:
            raise ValueError("method.window and method.window_stride must be >= 1")
        self.act_dim, self.H, self.stride, self.target = act_dim, window, stride, target
        self.variant, self.library_args, self.rng = variant, dict(library_args), rng
        self.library: ModelLibrary | None = None
        self.raw_dim = 0  # the raw observation's size, known at the first task
        self._sel_cache: dict[int, dict] = {}

    @property
    def num_contexts(self) -> int:
        return 0 if self.library is None else self.library.num_clusters

    def _windows(self, rollout: Rollout, raw_index):
        return make_windows(raw_rollout(rollout, raw_index), self.H, self.target, self.stride)

    def _make_library(self, raw_dim: int) -> ModelLibrary:
        n_in = self.H * (raw_dim + self.act_dim)
        n_out = self.H * {"reward": 1, "next_state": raw_dim, "both": 1 + raw_dim}[self.target]
        return ModelLibrary(n_in, n_out, rng=self.rng, variant=self.variant, **self.library_args)

    def state_dict(self):
        lib = self.library
        if lib is None:
            return {"library": None}
        rest = plain_vars(lib, skip=("rng", "models", "shared"))  # rng: the method's, shared
        return {
            "library": rest,
            "models": lib.models.params,
            "shared": lib.shared.params,
            "raw_dim": self.raw_dim,
        }

    def load_state_dict(self, state):
        self._sel_cache = {}
        if state["library"] is None:
            self.library = None
            return
        self.raw_dim = int(state["raw_dim"])
        self.library = self._make_library(self.raw_dim)
        load_vars(self.library, state["library"])
        self.library.models = ModelStack(list(state["models"]))
        self.library.shared = ModelStack(list(state["shared"]))

    def assign(self, exploration, label):
        if self.library is None:
            self.raw_dim = len(exploration.raw_index)
            self.library = self._make_library(self.raw_dim)
        x, y, _ = self._windows(exploration.task_rollout(0), exploration.raw_index)
        z, added = self.library.assign(x, y)
        if added:
            self.events.append(("new_cluster", f"cluster {z} added (K={self.num_contexts})"))
        return z

    def select(self, exploration, labels):
        # The runner passes the same Exploration at every test (computed once per run): its
        # windows are cut once and each model's likelihoods computed once per parameter state.
        cached = self._sel_cache.get(id(exploration))
        if cached is None or cached["exploration"] is not exploration:
            x, y, cols = self._windows(exploration.rollout, exploration.raw_index)
            cached = {
                "exploration": exploration,
                "x": x,
                "y": y,
                "task": cols // exploration.episodes,
                "ll": {},
            }
            self._sel_cache[id(exploration)] = cached
        return self.library.infer_many(
            cached["x"], cached["y"], cached["task"], exploration.num_tasks, cached["ll"]
        )

    def context_state(self):
        last = {} if self.library is None else self.library.last
        return {
            "num_contexts": self.num_contexts,
            "counts": [] if self.library is None else list(self.library.counts),
            "posterior": last.get("posterior", []),
            "posterior_new": True,  # the K clusters and a new one (the first task: the new)
            "log_likelihood": last.get("log_likelihood", []),
        }

    def summary_extra(self):
        return {
            "llirl": {
                "target": self.target,
                "window": self.H,
                "variant": self.variant,
                "cluster_counts": [] if self.library is None else list(self.library.counts),
            }
        }
