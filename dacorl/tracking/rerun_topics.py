"""What :class:`~dacorl.tracking.rerun_sink.RerunSink` logs for each record: the per-topic
entities of ``run.rrd`` (``metrics/``, ``train/``, ``test/``, ``context/``, ``behaviour/``,
``events``, ``run/``; the table is in docs/record.md). The sink's lifecycle (opening the
recording, flushing, closing) is :mod:`dacorl.tracking.rerun_sink`."""

from __future__ import annotations

import json

import numpy as np
import rerun as rr

from dacorl.tracking.rerun_style import context_annotation, up

#: /train keys that index the record rather than measure something
_TRAIN_IDS = {"global_iteration", "period", "iteration", "context", "wall_time_s"}


class TopicLogging:
    """The sink's per-topic logging, on the state :class:`RerunSink` sets up: ``rec`` (the
    recording), ``ipt`` (iterations per task), ``map_space``, the drawings ``_heat``, ``_ctx``,
    ``_behaviour`` and the buffers ``_gi``, ``_annotated``, ``_train_cols``."""

    def _set_time(self, gi: int, time_ns: int) -> None:
        self.rec.set_time("iteration", sequence=int(gi))
        self.rec.set_time("wall_time", timestamp=np.datetime64(int(time_ns), "ns"))

    def _event(self, text: str, level: str = "INFO") -> None:
        self.rec.log("events", rr.TextLog(text, level=level))

    def metadata(self, name: str, data: dict[str, str]) -> None:
        if name == "config" and "yaml" in data:
            self.rec.log("run/config", rr.TextDocument(data["yaml"]), static=True)
        elif name == "tasks" and self.map_space == "task_params" and "params" in data:
            p = np.asarray(json.loads(data["params"]), dtype=float)
            if p.ndim == 2 and p.shape[1] == 2:
                self.rec.log(
                    "context/map/all_tasks",
                    rr.Points2D(up(p), radii=0.006, colors=[160, 160, 160, 120]),
                    static=True,
                )
        else:
            self.rec.send_property(name, rr.AnyValues(**{k: str(v) for k, v in data.items()}))

    def log(self, topic: str, record: dict, time_ns: int) -> None:
        if topic == "/train":
            self._train(record, time_ns)
        elif topic == "/test":
            self._test(record, time_ns)
        elif topic == "/period":
            self._period(record, time_ns)
        elif topic == "/episodes":
            self._episodes(record, time_ns)
        elif topic == "/event":
            self._gi = int(record.get("global_iteration", self._gi))
            self._set_time(self._gi, time_ns)
            self._event(f"{record.get('kind', 'event')}: {record.get('text', '')}", "WARN")
        elif topic == "/summary":
            self._summary(record, time_ns)

    def _train(self, r: dict, time_ns: int) -> None:
        """Buffered: one column per entity is sent at the next flush (a log call per value
        was most of the sink's cost); the flushed file holds the same rows."""
        self._gi = int(r["global_iteration"])
        for k, v in r.items():
            if k in _TRAIN_IDS or not isinstance(v, int | float) or isinstance(v, bool):
                continue
            if k == "train_return":
                path = "train/return"
            elif k.startswith("loss_"):
                path = f"train/loss/{k[5:]}"
            else:
                path = f"train/{k}"
            col = self._train_cols.setdefault(path, ([], [], []))
            col[0].append(self._gi)
            col[1].append(time_ns)
            col[2].append(float(v))

    def _send_train(self) -> None:
        for path, (its, ts, vals) in self._train_cols.items():
            self.rec.send_columns(
                path,
                indexes=[
                    rr.TimeColumn("iteration", sequence=its),
                    rr.TimeColumn("wall_time", timestamp=np.array(ts, dtype="datetime64[ns]")),
                ],
                columns=rr.Scalars.columns(scalars=vals),
            )
        self._train_cols = {}

    def _test(self, r: dict, time_ns: int) -> None:
        self._gi = int(r["global_iteration"])
        self._set_time(self._gi, time_ns)
        self.rec.log("metrics/R_ave", rr.Scalars(r["R_ave"]))
        self.rec.log("metrics/R_bar_ave", rr.Scalars(r["R_bar_ave"]))
        if r.get("forgetting") is not None:
            self.rec.log("metrics/forgetting", rr.Scalars(r["forgetting"]))
        returns = np.asarray(r["returns"], dtype=np.float32)
        self.rec.log("test/returns", rr.BarChart(returns))
        keys = r.get("policy_keys")
        if keys is not None and len(keys) and int(np.max(keys)) >= self._annotated:
            self._annotated = 2 * int(np.max(keys)) + 1
            self.rec.log("/", context_annotation(self._annotated), static=True)
        self._heat.test(r, self.ipt)

    def _period(self, r: dict, time_ns: int) -> None:
        p, z = int(r["period"]), int(r["context"])
        self._gi = p * self.ipt
        self._set_time(self._gi, time_ns)
        k = int(r.get("num_contexts", z + 1))
        if k > self._annotated:
            self._annotated = 2 * k
            self.rec.log("/", context_annotation(self._annotated), static=True)
        truth = f" (true {r['true_context']})" if r.get("true_context") is not None else ""
        self._event(f"period {p} starts: context {z}{truth}, K={k}")
        if r.get("new_context"):
            self._event(f"new context {z} at period {p} (K={k})", "WARN")
        self._ctx.period(r, p, z)
        if self._behaviour is not None:
            self._behaviour.period_start(r.get("task_params"), p)

    def _episodes(self, r: dict, time_ns: int) -> None:
        """Test episodes at a period's end: navigation paths, MuJoCo video."""
        self._gi = int(r.get("global_iteration", self._gi))
        self._set_time(self._gi, time_ns)
        if self._behaviour is not None:
            self._behaviour.episodes(r, time_ns)

    def _summary(self, s: dict, time_ns: int) -> None:
        self._gi = int(s.get("iterations", self._gi))
        self._set_time(self._gi, time_ns)
        self._heat.heatmap()  # every test, if the last period did not log them

        def fmt(v):
            return f"{v:.4g}" if isinstance(v, float) else str(v)

        keys = (
            "env",
            "method",
            "seed",
            "protocol",
            "R_bar_ave",
            "forgetting",
            "initial_performance",
            "generalization",
            "num_contexts",
            "ari",
            "iterations",
            "env_steps",
            "wall_time_s",
        )
        rows = "\n".join(f"| {k} | {fmt(s[k])} |" for k in keys if k in s)
        self.rec.log(
            "run/summary",
            rr.TextDocument(f"| key | value |\n|---|---|\n{rows}\n", media_type="text/markdown"),
        )
        self._event(
            f"run finished: R_bar_ave {fmt(s.get('R_bar_ave'))}, K_T {s.get('num_contexts')}"
        )
