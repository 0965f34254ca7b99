"""What each table and figure is built from: which runs feed it, and the sweep commands that
fill the cells still missing (:class:`Context`; importable from :mod:`analysis.select` too)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import pandas as pd

from analysis.style import (
    ALL_METHODS,
    DEFAULT_HEAD_INIT,
    ENVS,
    FIG7_EXPERIMENT,
    HEAD_INITS,
    MAIN_EXPERIMENT,
    PROTOCOL_RANK,
    TABLE3_EXPERIMENT,
)


@dataclass
class Context:
    """Everything the tables and figures are built from."""

    runs: pd.DataFrame  # RunSet.runs
    defaults: dict[str, dict]  # env -> composed default config (context, tasks, env)
    intervals: dict[str, dict]  # env -> seed -> K -> [lo, hi] (Table VII)
    protocol: str | None = None  # forced protocol (else the best one present per table)
    missing: dict[str, set] = field(default_factory=dict)  # command key -> values
    #: runs left out of a cell because another run there has the same seed: (cell, paths)
    conflicts: dict[str, list[str]] = field(default_factory=dict)

    def default_alpha(self, env: str) -> float | None:
        d = self.defaults.get(env)
        return None if d is None else float(d["context"]["alpha"])

    def default_tasks_seed(self, env: str) -> int | None:
        d = self.defaults.get(env)
        return None if d is None else int(d["tasks"]["seed"])

    # -- run selection ---------------------------------------------------------------------
    def variants(self) -> pd.DataFrame:
        """Runs whose overrides take them away from their cell's experiment
        (:mod:`analysis.departures`): in no main table, Table III or Fig. 7."""
        r = self.runs
        if r.empty or "departures" not in r:
            return r.iloc[0:0]
        return r[r["departures"].fillna("") != ""]

    def _base(self, envs: Iterable[str]) -> pd.DataFrame:
        r = self.runs
        if r.empty:
            return r
        r = r[r["env"].isin(list(envs))]
        if "departures" in r:
            r = r[r["departures"].fillna("") == ""]
        keep = []
        for _, row in r.iterrows():
            ts = self.default_tasks_seed(row["env"])
            keep.append(ts is None or row["tasks_seed"] == ts)
        return r[keep] if len(r) else r

    def pick_protocol(self, r: pd.DataFrame) -> str:
        """The forced protocol, else the most faithful one that has any of the runs ``r``
        (all candidates of a group of tables, so the tables of one group agree)."""
        if self.protocol:
            return self.protocol
        present = set(r["protocol"]) if not r.empty else set()
        for p in PROTOCOL_RANK:
            if p in present:
                return p
        return sorted(present)[0] if present else PROTOCOL_RANK[0]

    def main_runs(self, envs: Iterable[str]) -> tuple[pd.DataFrame, str]:
        """The main comparison (Tables I, II, IV-VI, VIII; Figs. 3-6): every method with the
        default head init; DaCoRL at the env's default alpha (other alphas are Table III's)."""
        r = self._base(ENVS)  # the protocol is chosen over navigation and MuJoCo together
        if not r.empty:
            r = r[r["head_init"] == DEFAULT_HEAD_INIT]
            alpha_ok = [
                row["method"] != "dacorl"
                or self.default_alpha(row["env"]) is None
                or math.isclose(row["alpha"], self.default_alpha(row["env"]))
                for _, row in r.iterrows()
            ]
            r = r[alpha_ok] if len(r) else r
        p = self.pick_protocol(r)
        if r.empty:
            return r, p
        r = r[(r["protocol"] == p) & r["env"].isin(list(envs))]
        return self._one_per_seed(r, ["env", "method"]), p

    def contexts_runs(self, envs: Iterable[str]) -> tuple[pd.DataFrame, str]:
        """Table III / Fig. 9: DaCoRL with the default head init at any alpha, grouped by K_T."""
        r = self._base(envs)
        if not r.empty:
            r = r[(r["method"] == "dacorl") & (r["head_init"] == DEFAULT_HEAD_INIT)]
            # alphas that form the same contexts (the same task-to-context assignment of the
            # same seed) are one experiment: alpha acts through the assignments (and, a little,
            # through the centroids' updates, so such runs may differ in the last digits).
            # One run per (seed, assignment) counts, the lowest alpha's.
            r = r.sort_values(["alpha", "path"])
            if len(r):
                keys = [_same_contexts_key(row) for _, row in r.iterrows()]
                r = r[~pd.Series(keys, index=r.index).duplicated()].sort_index()
        p = self.pick_protocol(r)
        return (r[r["protocol"] == p] if not r.empty else r), p

    def head_init_runs(self, envs: Iterable[str]) -> tuple[pd.DataFrame, str]:
        """Fig. 7: DaCoRL at the default alpha, every head init."""
        r = self._base(envs)
        if not r.empty:
            r = r[r["method"] == "dacorl"]
            alpha_ok = [
                self.default_alpha(row["env"]) is None
                or math.isclose(row["alpha"], self.default_alpha(row["env"]))
                for _, row in r.iterrows()
            ]
            r = r[alpha_ok] if len(r) else r
        p = self.pick_protocol(r)
        r = r[r["protocol"] == p] if not r.empty else r
        return self._one_per_seed(r, ["env", "head_init"]), p

    def _one_per_seed(self, r: pd.DataFrame, cell: list[str]) -> pd.DataFrame:
        """``r`` without the runs that share a cell and a seed: they differ in a setting the
        cell does not name (a config changed without an override, or another code version),
        so no one of them is the cell's run. Each such group is reported, never averaged."""
        if r.empty:
            return r
        cols = [*cell, "protocol", "seed"]
        same = r.duplicated(subset=cols, keep=False)
        for key, g in r[same].groupby(cols, sort=True):
            name = " ".join(f"{c}={v}" for c, v in zip(cols, key, strict=True))
            self.conflicts[name] = sorted(g["path"])
        return r[~same]

    # -- what is missing ---------------------------------------------------------------------
    def need_main(self, env: str, method: str, protocol: str) -> None:
        self.missing.setdefault((MAIN_EXPERIMENT[env], protocol, "env", env, "method"), set()).add(
            method
        )

    def need_alpha(self, env: str, alpha: float, protocol: str) -> None:
        self.missing.setdefault(
            (TABLE3_EXPERIMENT[env], protocol, None, None, "context.alpha"), set()
        ).add(alpha)

    def need_head_init(self, env: str, head_init: str, protocol: str) -> None:
        self.missing.setdefault((FIG7_EXPERIMENT, protocol, "env", env, "head_init"), set()).add(
            head_init
        )

    def commands(self) -> list[str]:
        """One sweep command per (experiment, protocol, fixed key): the runs that fill every
        missing cell, and no others (the swept key lists only what is missing)."""
        # fixed values missing the very same swept values share one command (still exact:
        # the product of the two lists is what is missing)
        merged: dict[tuple, list] = {}
        for (exp, protocol, fkey, fval, skey), vals in self.missing.items():
            swept = ",".join(_fmt(v) for v in sorted(vals, key=_order))
            merged.setdefault((exp, protocol, fkey, skey, swept), []).append(fval)
        out = []
        for (exp, protocol, fkey, skey, swept), fvals in merged.items():
            parts = ["python launch/train.py -m", f"+experiment={exp}", f"protocol={protocol}"]
            if fkey is not None:
                parts.append(f"{fkey}={','.join(sorted(fvals, key=_env_order))}")
            parts.append(f"{skey}={swept}")
            out.append(" ".join(parts))
        return sorted(out)


def _same_contexts_key(row: pd.Series) -> tuple:
    """What identifies one Table III experiment: env, seed, protocol, task sequence and the
    context assignments; a run without recorded assignments is only ever equal to itself."""
    assign = row.get("assignments")
    assign = assign if isinstance(assign, str) and assign else ("path", row["path"])
    return (row["env"], row["seed"], row["protocol"], row["tasks_seed"], row["num_tasks"], assign)


_ORDER = {**{m: i for i, m in enumerate(ALL_METHODS)}, **{h: i for i, h in enumerate(HEAD_INITS)}}


def _order(v):
    return (_ORDER.get(v, 99), v) if isinstance(v, str) else (0, v)


def _env_order(e: str) -> tuple[int, str]:
    return (ENVS.index(e) if e in ENVS else 99, e)


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def rerun_command(row: pd.Series) -> str:
    """The command that runs a partial run again from scratch (same options, same place when
    it came from an experiment sweep under <runs>/<experiment>/...)."""
    exp = row["path"].split("/", 1)[0]
    known = set(MAIN_EXPERIMENT.values()) | set(TABLE3_EXPERIMENT.values()) | {FIG7_EXPERIMENT}
    opts = [
        f"protocol={row['protocol']}",
        f"env={row['env']}",
        f"method={row['method']}",
        f"seed={row['seed']}",
        f"head_init={row['head_init']}",
        f"context.alpha={_fmt(float(row['alpha']))}",
    ]
    if exp in known:
        return " ".join(["python launch/train.py -m", f"+experiment={exp}", *opts])
    return " ".join(["python launch/train.py", *opts])
