"""The continual loop of Algorithm 1: periods, policy iterations, tests. No file I/O.

Per period t: explore the task (if the method uses features), let the method start the period
(its context z_t, a head), then ``iterations_per_task`` policy iterations, a test on every
task after each ``eval_every`` of them. What happens is told to the callbacks (the record,
checkpoints, the progress bar, signals: :mod:`dacorl.callbacks`), in this order:
``on_period`` (the period's context record), ``on_iteration`` (one iteration's record),
``on_events`` (the method's events), ``on_test`` (one test; the state is then consistent: a
checkpoint may be taken). After each iteration a callback may ask the loop to stop
(``stop_reason``): the loop tells ``on_stop`` and raises :class:`Interrupted`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dacorl import streams
from dacorl.build import RunSetup
from dacorl.context import explore
from dacorl.context.features import Exploration
from dacorl.envs import AugmentedBatch
from dacorl.evaluation import evaluate
from dacorl.methods.base import Method
from dacorl.metrics import forgetting, r_bar_ave
from dacorl.rollout import collect
from dacorl.run_state import RunState


class Interrupted(Exception):
    """SIGTERM/SIGINT arrived: the run checkpointed and stops; ``resume=true`` continues it."""


class Callback:
    """Every hook is optional."""

    def on_period(self, loop: ContinualLoop, record: dict) -> None: ...

    def on_iteration(self, loop: ContinualLoop, record: dict) -> None: ...

    def on_events(
        self, loop: ContinualLoop, global_iteration: int, events: list[tuple[str, str]]
    ) -> None: ...

    def on_test(self, loop: ContinualLoop, record: dict, period_done: bool) -> None: ...

    def stop_reason(self) -> str | None:
        return None

    def on_stop(self, loop: ContinualLoop) -> None: ...


@dataclass(frozen=True)
class LoopSettings:
    """The loop's own values (from ``protocol``, ``algo``, ``context``, ``eval``, ``seed``)."""

    seed: int
    iterations_per_task: int
    eval_every: int
    batch_episodes: int
    feature_episodes: int
    eval_episodes: int
    deterministic: bool

    @classmethod
    def from_config(cls, cfg) -> LoopSettings:
        return cls(
            int(cfg.seed),
            int(cfg.protocol.iterations_per_task),
            int(cfg.protocol.eval_every),
            int(cfg.algo.batch_episodes),
            int(cfg.context.feature_episodes),
            int(cfg.eval.episodes),
            bool(cfg.eval.deterministic),
        )


class ContinualLoop:
    def __init__(
        self,
        setup: RunSetup,
        method: Method,
        state: RunState,
        settings: LoopSettings,
        callbacks: list[Callback],
        elapsed: Callable[[], float],
    ):
        self.setup, self.method, self.state, self.s = setup, method, state, settings
        self.callbacks, self.elapsed = callbacks, elapsed
        self.test_expl: Exploration | None = None
        self.unseen_expl: Exploration | None = None
        if method.uses_features:
            # test-time selection features do not depend on the policy: computed once per run
            # (and recomputed identically on resume: their generator is seeded afresh)
            seq, m = setup.tasks, settings.feature_episodes
            rng = streams.learning(settings.seed, "test_selection")
            self.test_expl = explore(setup.family, seq.params, seq.perm, m, rng)
            self.unseen_expl = explore(setup.family, seq.unseen_params, seq.perm, m, rng)
            state.episodes["test_selection"] = (seq.num_tasks + len(seq.unseen_params)) * m

    def _tell(self, hook: str, *args) -> None:
        for c in self.callbacks:
            getattr(c, hook)(self, *args)

    def _drain_events(self, global_iteration: int) -> None:
        if self.method.events:
            self._tell("on_events", global_iteration, list(self.method.events))
        self.method.events.clear()

    def run(self) -> None:
        """Train every remaining period; raises :class:`Interrupted` when a callback stops it."""
        while self.state.period < self.setup.tasks.num_tasks:
            self._period()

    def _start_period(self, period: int) -> None:
        st, seq, method = self.state, self.setup.tasks, self.method
        expl = None
        if method.uses_features:
            expl = explore(
                self.setup.family,
                seq.params[period : period + 1],
                seq.perm,
                self.s.feature_episodes,
                st.feat_rng,
            )
            st.episodes["context_detection"] += self.s.feature_episodes
        k_before = method.num_contexts if period else 0
        st.context = method.start_period(period, expl, int(seq.labels[period]))
        self._tell(
            "on_period",
            {
                "period": period,
                "context": st.context,
                "true_context": int(seq.labels[period]),
                "new_context": method.num_contexts > k_before,
                "feature": None if expl is None else expl.features[0],
                "task_params": seq.params[period],
                **method.context_state(),
            },
        )
        self._drain_events(period * self.s.iterations_per_task)

    def _period(self) -> None:
        st, seq, method, ipt = self.state, self.setup.tasks, self.method, self.s.iterations_per_task
        period = st.period
        if st.iteration == 0:
            self._start_period(period)
        env = AugmentedBatch(
            self.setup.family,
            np.repeat(seq.params[period][None], self.s.batch_episodes, axis=0),
            seq.perm,
            st.rng,
        )
        while st.period == period:
            it = st.iteration
            ro = collect(env, lambda o: method.act(o, st.rng), self.setup.family.horizon)
            train_return = float(ro.episode_returns.mean())
            if it == 0:
                st.initial.append(train_return)
            losses = method.update(ro)
            st.episodes["policy_learning"] += self.s.batch_episodes
            st.env_steps += ro.num_steps
            st.iteration = it + 1
            gi = period * ipt + it + 1
            self._tell(
                "on_iteration",
                {
                    "global_iteration": gi,
                    "period": period,
                    "iteration": it + 1,
                    "context": st.context,
                    "train_return": train_return,
                    **losses,
                    "wall_time_s": self.elapsed(),
                },
            )
            self._drain_events(gi)
            if (it + 1) % self.s.eval_every == 0:
                self._test(period, it + 1, gi)
            reason = next((r for r in (c.stop_reason() for c in self.callbacks) if r), None)
            if reason:
                self._tell("on_stop")
                raise Interrupted(
                    f"interrupted by {reason} at global iteration {gi}; "
                    "checkpointed, resumable: run the same command with "
                    "resume=true"
                )

    def _test(self, period: int, iteration: int, gi: int) -> None:
        st, seq, method = self.state, self.setup.tasks, self.method
        keys = method.select(self.test_expl, seq.labels)
        rng = streams.learning(self.s.seed, "tests", st.n_tests)
        returns = evaluate(
            method,
            self.setup.family,
            seq.params,
            seq.perm,
            keys,
            self.s.eval_episodes,
            rng,
            self.s.deterministic,
        )
        st.n_tests += 1
        st.episodes["evaluation"] += seq.num_tasks * self.s.eval_episodes
        st.r_ave.append(float(returns.mean()))
        st.eval_iters.append(gi)
        period_done = iteration == self.s.iterations_per_task
        if period_done:
            st.transfer[:, period] = returns
        record = {
            "global_iteration": gi,
            "period": period,
            "iteration": iteration,
            "returns": returns,
            "policy_keys": keys,
            "R_ave": st.r_ave[-1],
            "R_bar_ave": r_bar_ave(st.r_ave),
            "forgetting": forgetting(st.transfer[:, :period]) if period else None,
            "wall_time_s": self.elapsed(),
        }
        if period_done:  # the state (and a checkpoint of it) resumes at the next period
            st.period, st.iteration = period + 1, 0
        self._tell("on_test", record, period_done)

    def generalization(self, episodes: int) -> float:
        """Mean return on the unseen tasks, each with the policy the method selects (SPEC 5)."""
        seq = self.setup.tasks
        if not len(seq.unseen_params) or episodes <= 0:
            return float("nan")
        keys = self.method.select(self.unseen_expl, seq.unseen_labels)
        g = evaluate(
            self.method,
            self.setup.family,
            seq.unseen_params,
            seq.perm,
            keys,
            episodes,
            streams.learning(self.s.seed, "generalization"),
            self.s.deterministic,
        )
        self.state.episodes["evaluation"] += len(seq.unseen_params) * episodes
        return float(g.mean())
