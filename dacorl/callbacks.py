"""What a run does around the continual loop: record it, checkpoint it, show progress, honour
signals. Each is a :class:`dacorl.loop.Callback`; the runner installs them in this order."""

from __future__ import annotations

import contextlib
import logging
import signal
import sys
from pathlib import Path

import torch
from tqdm import tqdm

from dacorl import signals, streams
from dacorl.checkpoint import save_checkpoint
from dacorl.loop import Callback, ContinualLoop
from dacorl.tracking import Tracker
from dacorl.tracking.episodes import period_episodes

log = logging.getLogger("dacorl")


class RecordCallback(Callback):
    """Every record to the tracker's sinks (MCAP, rerun); flushed after each test."""

    def __init__(self, tracker: Tracker):
        self.tracker = tracker

    def on_period(self, loop, record):
        self.tracker.log("/period", record)

    def on_iteration(self, loop, record):
        self.tracker.log("/train", record)

    def on_events(self, loop, global_iteration, events):
        for kind, text in events:
            self.tracker.log(
                "/event", {"global_iteration": global_iteration, "kind": kind, "text": text}
            )
            log.info("event at iteration %d: %s: %s", global_iteration, kind, text)

    def on_test(self, loop, record, period_done):
        self.tracker.log("/test", record)
        if period_done:  # what the agent does, for the viewer (its own stream: no result moves)
            episodes = period_episodes(
                loop, record, streams.learning(loop.s.seed, "episodes", record["period"])
            )
            if episodes is not None:
                self.tracker.log("/episodes", episodes)
            seq, p = loop.setup.tasks, record["period"]
            log.info(
                "period %d/%d: context %d (true %d), K=%d, R_ave %.3f",
                p + 1,
                seq.num_tasks,
                loop.state.context,
                seq.labels[p],
                loop.method.num_contexts,
                record["R_ave"],
            )


class FlushCallback(Callback):
    """Before the checkpoint, so the record on disk covers at least what the checkpoint does:
    a run killed in between resumes from the older checkpoint and redoes work the record
    already holds (a reader drops the repeat), never the other way round (a hole)."""

    def __init__(self, tracker: Tracker):
        self.tracker = tracker

    def on_test(self, loop, record, period_done):
        self.tracker.flush()

    def on_stop(self, loop):
        self.tracker.flush()


class CheckpointCallback(Callback):
    """The run state, the method's state and torch's generator after every test (and on a
    stop), as plain data (dacorl.checkpoint)."""

    def __init__(self, out_dir: Path, tracker: Tracker):
        self.out_dir, self.tracker = Path(out_dir), tracker

    def save(self, loop: ContinualLoop) -> None:
        st = loop.state
        st.log_counts = dict(self.tracker.counts)
        run = st.to_plain()
        run["elapsed_s"] = loop.elapsed()
        save_checkpoint(
            self.out_dir,
            {"run": run, "method": loop.method.state_dict(), "torch_rng": torch.get_rng_state()},
        )

    def on_test(self, loop, record, period_done):
        self.save(loop)

    def on_stop(self, loop):
        self.save(loop)


class ProgressCallback(Callback):
    """A terminal progress bar (stderr, only on a terminal; never in the log file)."""

    def __init__(self, total: int, done: int, enabled: bool):
        self.bar = tqdm(
            total=total,
            initial=done,
            file=sys.stderr,
            dynamic_ncols=True,
            leave=False,
            disable=not (enabled and sys.stderr.isatty()),
        )

    def on_iteration(self, loop, record):
        self.bar.update(1)

    def on_test(self, loop, record, period_done):
        self.bar.set_postfix(
            period=f"{record['period'] + 1}/{loop.setup.tasks.num_tasks}",
            R_ave=f"{record['R_ave']:.2f}",
            K=loop.method.num_contexts,
            refresh=False,
        )

    def close(self) -> None:
        self.bar.close()


class SignalCallback(Callback):
    """SIGTERM/SIGINT become a stop at the next iteration boundary (after a checkpoint)."""

    def stop_reason(self):
        return signals.requested()

    @contextlib.contextmanager
    def installed(self):
        """The handlers for the run's lifetime; the process's earlier ones come back after
        (unless the entry point installed them for the whole process: dacorl.signals)."""
        if signals._installed or not signals.managed_here():
            yield self
            return
        old = {s: signal.signal(s, signals._handle) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h)
