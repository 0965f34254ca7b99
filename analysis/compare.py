"""Runs side by side in one rerun recording, built from their MCAP records.

    python -m analysis compare RUN_OR_SWEEP_DIR [...] [-o compare.rrd] [--spawn]

rerun shows one recording at a time and cannot sync the timelines of several, so the runs are
copied into one: on the ``iteration`` timeline (global policy iteration),

- ``runs/<method>/seed<k>/{R_ave,R_bar_ave,forgetting,K}``: one entity per method and seed;
- ``mean/<metric>/<method>`` and ``band/<metric>/<method>/{lo,hi}``: the mean over the seeds
  at each test and its 95% interval (Student t, as the tables': ``analysis.stats``);
  ``K`` is K_t, the number of contexts at the test's period;
- ``table``: the final metrics per method and per run (a markdown document);
- ``behaviour/<method>``: the last recorded test episodes of the method's first seed, when the
  runs hold ``/episodes`` records (navigation paths).

The saved layout puts the means and bands on top, the per-seed curves and the table below.
A sweep still running is read up to each run's last flushed test (a run's tests, not its
iterations in flight); its table marks the runs that have no summary yet.

Methods are labelled by ``method.name``; runs whose configs differ otherwise (another env,
head_init, ...) get the differing keys added to the label.
"""

from __future__ import annotations

import argparse
import logging
import math
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

METRICS = {"R_ave": "R_ave (test return)", "R_bar_ave": "R-bar_ave so far",
           "forgetting": "Forgetting so far", "K": "K_t (contexts so far)"}
#: config keys that never tell two methods apart
_IGNORED = ("seed", "tracking", "progress", "resume", "hydra")
#: keys tried first to tell apart runs that share a method name
_LABEL_KEYS = ("env.name", "protocol.name", "head_init.name", "algo.name", "tasks.num_tasks")


@dataclass
class Run:
    path: Path
    config: dict
    method: str
    seed: int
    finished: bool
    gi: np.ndarray  # (n_tests,)
    values: dict[str, np.ndarray]  # metric -> (n_tests,)
    summary: dict | None
    episodes: dict | None = None  # the last /episodes record
    label: str = ""
    extras: dict = field(default_factory=dict)


def _flat(d, prefix: str = "") -> dict:
    out = {}
    for k, v in (d or {}).items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def run_dirs(paths: list[str | Path]) -> list[Path]:
    """Run directories: each path that holds ``metrics.mcap``, else those below it."""
    from analysis.load import discover

    out: list[Path] = []
    for p in map(Path, paths):
        if (p / "metrics.mcap").exists():
            out.append(p)
        elif p.is_dir():
            out += [d for d in discover(p) if (d / "metrics.mcap").exists()]
    seen, uniq = set(), []
    for d in out:
        if d.resolve() not in seen:
            seen.add(d.resolve())
            uniq.append(d)
    return uniq


def load_run(path: Path) -> Run | None:
    """One run's test series from its MCAP record(s); None if it has no config yet."""
    from dacorl.metrics import adjusted_rand_index
    from dacorl.tracking.reader import read_run

    logging.getLogger("dacorl.tracking.reader").setLevel(logging.ERROR)  # running: truncated
    topics, meta = read_run(path)
    text = meta.get("config", {}).get("yaml")
    if not text:
        return None
    cfg = yaml.safe_load(text)
    tests = topics.get("/test", [])
    periods = {int(p["period"]): p for p in topics.get("/period", [])}
    k = [periods.get(int(t["period"]), {}).get("num_contexts", math.nan) for t in tests]
    values = {
        "R_ave": np.array([t["R_ave"] for t in tests], dtype=float),
        "R_bar_ave": np.array([t["R_bar_ave"] for t in tests], dtype=float),
        "forgetting": np.array([math.nan if t.get("forgetting") is None else t["forgetting"]
                                for t in tests], dtype=float),
        "K": np.array(k, dtype=float),
    }
    summary = (topics.get("/summary") or [None])[-1]
    started = [periods[p] for p in sorted(periods)]
    ari = math.nan
    if started and all(p.get("true_context") is not None for p in started):
        ari = adjusted_rand_index([p["true_context"] for p in started],
                                  [p["context"] for p in started])
    eps = topics.get("/episodes") or []
    return Run(path=path, config=cfg, method=str(cfg["method"]["name"]),
               seed=int(cfg["seed"]), finished=summary is not None,
               gi=np.array([t["global_iteration"] for t in tests], dtype=np.int64),
               values=values, summary=summary, episodes=eps[-1] if eps else None,
               extras={"ari": ari, "K": k[-1] if k else math.nan,
                       "periods": len(started), "tests": len(tests),
                       "num_tasks": int(_flat(cfg).get("tasks.num_tasks", 0) or 0)})


def label_runs(runs: list[Run]) -> None:
    """``run.label``: the method name, plus the config keys that tell apart groups of runs
    sharing it."""
    def identity(r: Run) -> dict:
        return {k: v for k, v in _flat(r.config).items()
                if not k.startswith(_IGNORED) and "dir" not in k}

    by_method: dict[str, list[Run]] = {}
    for r in runs:
        by_method.setdefault(r.method, []).append(r)
    for method, rs in by_method.items():
        ids = [identity(r) for r in rs]
        keys = sorted({k for d in ids for k in d})
        differ = [k for k in keys if len({repr(d.get(k)) for d in ids}) > 1]
        shown = [k for k in _LABEL_KEYS if k in differ]

        for k in differ:
            if _distinct(ids, shown):
                break
            if k not in shown:
                shown.append(k)
        for r, d in zip(rs, ids, strict=True):
            extra = ", ".join(f"{k.split('.')[0] if k.endswith('.name') else k}="
                              f"{d.get(k)}" for k in shown)
            r.label = f"{method} ({extra})" if extra else method


def _distinct(ids: list[dict], keys: list[str]) -> bool:
    """Whether ``keys`` tell apart every distinct config of ``ids``."""
    return len({tuple(repr(d.get(k)) for k in keys) for d in ids}) == \
        len({tuple(sorted((k, repr(v)) for k, v in d.items())) for d in ids})


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", s).strip("_")


def band(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column of ``x`` (seeds x points, NaN where a seed has no value): the tables' 95%
    interval of the mean (``analysis.stats.t_interval``, Student t) over the seeds that have a
    value; NaN where fewer than two have one."""
    from analysis.stats import t_interval

    lo = np.full(x.shape[1], np.nan)
    hi = np.full(x.shape[1], np.nan)
    for c in range(x.shape[1]):
        v = x[~np.isnan(x[:, c]), c]
        if len(v) > 1:
            lo[c], hi[c] = t_interval(v)
    return lo, hi


def aggregate(runs: list[Run], metric: str):
    """(iterations, mean, lo, hi, n) over the runs at each test any of them reached."""
    gi = np.unique(np.concatenate([r.gi for r in runs])) if runs else np.array([], int)
    x = np.full((len(runs), len(gi)), np.nan)
    for i, r in enumerate(runs):
        x[i, np.searchsorted(gi, r.gi)] = r.values[metric]
    n = (~np.isnan(x)).sum(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a test no run reached: dropped
        mean = np.nanmean(x, axis=0)
    lo, hi = band(x)
    keep = n > 0
    return gi[keep], mean[keep], lo[keep], hi[keep], n[keep]


def _colour(method: str, i: int) -> tuple[int, int, int]:
    from analysis.style import METHOD_COLORS
    from dacorl.tracking.rerun_style import context_colour

    hexc = METHOD_COLORS.get(method)
    if hexc is None:
        return context_colour(i)
    rgb = tuple(int(hexc.lstrip("#")[j:j + 2], 16) for j in (0, 2, 4))
    return (68, 68, 68) if max(rgb) < 40 else rgb  # black is lost on the dark theme


def _light(c, f: float = 0.55):
    return tuple(int(v + (255 - v) * f) for v in c)


def _fmt(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def _cell(values: list[float]) -> str:
    from analysis.stats import make_cell

    c = make_cell(values, list(range(len(values))), [False] * len(values),
                  [""] * len(values))
    if not c.n:
        return "-"
    if c.n == 1:
        return _fmt(c.mean)
    lo, hi = c.ci95()
    return f"{_fmt(c.mean)} [{_fmt(lo)}, {_fmt(hi)}]"


def _common_root(paths: list[Path]) -> Path | None:
    import os

    try:
        return Path(os.path.commonpath([str(p.resolve()) for p in paths]))
    except ValueError:  # on different drives
        return None


def final_table(groups: dict[str, list[Run]]) -> str:
    """Markdown: per method the mean [95% CI] over its seeds, then one row per run (its
    directory relative to the runs' common parent)."""
    every = [r.path for rs in groups.values() for r in rs]
    root = _common_root(every) if len(every) > 1 else None

    def where(p: Path) -> str:
        if root is None:
            return str(p)
        rel = Path(p).resolve().relative_to(root)
        return str(rel) if str(rel) != "." else str(p)

    def final(r: Run, key: str):
        s = r.summary or {}
        if key == "R_bar_ave":
            return s.get(key, r.values["R_bar_ave"][-1] if r.gi.size else math.nan)
        if key == "R_ave":
            return r.values["R_ave"][-1] if r.gi.size else math.nan
        if key == "forgetting":
            f = r.values["forgetting"]
            return s.get(key, f[~np.isnan(f)][-1] if (~np.isnan(f)).any() else math.nan)
        if key == "num_contexts":
            return s.get(key, r.extras["K"])
        if key == "ari":
            return s.get(key, r.extras["ari"])
        return s.get(key, math.nan)

    cols = [("R_bar_ave", "R-bar_ave"), ("R_ave", "final R_ave"), ("forgetting", "forgetting"),
            ("num_contexts", "K_T"), ("ari", "ARI"), ("generalization", "generalization")]
    head = "| method | runs (finished) | " + " | ".join(c[1] for c in cols) + " |"
    lines = ["### Final metrics: mean [95% CI] over seeds", "", head,
             "|" + "---|" * (len(cols) + 2)]
    for label, rs in groups.items():
        vals = [_cell([float(final(r, k)) for r in rs if final(r, k) is not None])
                for k, _ in cols]
        lines.append(f"| {label} | {len(rs)} ({sum(r.finished for r in rs)}) | "
                     + " | ".join(vals) + " |")
    lines += ["", "### Runs († no summary yet: up to its last flushed test)"
              + (f" under `{root}`" if root is not None else ""), "",
              "| method | seed | tests | " + " | ".join(c[1] for c in cols) + " | path |",
              "|" + "---|" * (len(cols) + 4)]
    for label, rs in groups.items():
        for r in sorted(rs, key=lambda r: r.seed):
            mark = "" if r.finished else " †"
            lines.append(f"| {label} | {r.seed}{mark} | {r.extras['tests']} | "
                         + " | ".join(_fmt(final(r, k)) for k, _ in cols)
                         + f" | {where(r.path)} |")
    return "\n".join(lines) + "\n"


def compare_blueprint(groups: dict[str, list[Run]], behaviour: list[str]):
    import rerun.blueprint as rrb

    from dacorl.tracking.rerun_style import series

    def mean_view(m: str) -> rrb.TimeSeriesView:
        return series(f"{METRICS[m]}: mean and 95% CI per method", f"/mean/{m}",
                      [f"/mean/{m}/**", f"/band/{m}/**"])

    seeds = rrb.Tabs(*[series(f"{METRICS[m]} per seed", "/runs",
                              [f"/runs/{_slug(lab)}/seed{r.seed}/{m}"
                               for lab, rs in groups.items() for r in rs])
                       for m in METRICS])
    rows = [rrb.Horizontal(mean_view("R_ave"), mean_view("R_bar_ave")),
            rrb.Horizontal(mean_view("forgetting"), mean_view("K")),
            rrb.Horizontal(seeds, rrb.TextDocumentView(name="Final metrics", origin="/table"),
                           column_shares=[1, 1.3])]
    if behaviour:
        rows.append(rrb.Horizontal(*[
            rrb.Spatial2DView(name=f"{lab}: last test episodes", origin=f"/behaviour/{s}",
                              visual_bounds=rrb.VisualBounds2D(x_range=(-0.65, 0.65),
                                                               y_range=(-0.65, 0.65)))
            for lab, s in behaviour]))
    return rrb.Blueprint(
        rrb.Vertical(*rows, row_shares=[1, 1, 1.2, 1][: len(rows)]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="iteration", play_state="following", state="collapsed"))


def build(runs: list[Run], out: Path, *, name: str = "compare", compact: bool = True) -> dict:
    """Write the comparison recording ``out``; returns what it holds."""
    import rerun as rr

    from dacorl.tracking.rerun_draw import Behaviour
    from dacorl.tracking.rerun_style import context_annotation, context_colour
    from dacorl.tracking.rrd_compact import compact_rrd

    label_runs(runs)
    best: dict[tuple[str, int], Run] = {}  # one run per method and seed: finished, longest
    for r in runs:
        old = best.get((r.label, r.seed))
        if old is None or (r.finished, r.extras["tests"]) > (old.finished, old.extras["tests"]):
            best[(r.label, r.seed)] = r
    dropped = [str(r.path) for r in runs if best[(r.label, r.seed)] is not r]
    groups: dict[str, list[Run]] = {}
    for r in sorted(best.values(), key=lambda r: (r.label, r.seed)):
        groups.setdefault(r.label, []).append(r)
    with_eps = [(lab, rs[0]) for lab, rs in groups.items() if rs[0].episodes]
    behaviour = [(lab, _slug(lab)) for lab, _ in with_eps]
    rec = rr.RecordingStream("dacorl", batcher_config=rr.ChunkBatcherConfig(
        flush_tick=3600.0, flush_num_bytes=8 << 20))
    out.parent.mkdir(parents=True, exist_ok=True)
    rec.save(out, default_blueprint=compare_blueprint(groups, behaviour))
    rec.send_recording_name(name)
    rec.set_log_tick_enabled(False)
    rec.set_log_time_enabled(False)
    rec.log("/", context_annotation(), static=True)
    entities = []
    time = lambda gi: [rr.TimeColumn("iteration", sequence=gi)]  # noqa: E731
    used: set = set()
    for i, (label, rs) in enumerate(groups.items()):
        slug, col = _slug(label), _colour(rs[0].method, i)
        if col in used:  # another group of the same method: a colour of its own
            col = next(c for c in map(context_colour, range(i, i + 99)) if c not in used)
        used.add(col)
        n_fin = sum(r.finished for r in rs)
        for m in METRICS:
            for r in rs:
                path = f"runs/{slug}/seed{r.seed}/{m}"
                ok = ~np.isnan(r.values[m])
                rec.log(path, rr.SeriesLines(colors=[col], widths=1.0,
                                             names=[f"{label} seed{r.seed}"]), static=True)
                if ok.any():
                    rec.send_columns(path, indexes=time(r.gi[ok]),
                                     columns=rr.Scalars.columns(scalars=r.values[m][ok]))
                entities.append(path)
            gi, mean, lo, hi, n = aggregate(rs, m)
            if not gi.size:
                continue
            path = f"mean/{m}/{slug}"
            rec.log(path, rr.SeriesLines(colors=[col], widths=2.5,
                                         names=[f"{label} (n={len(rs)}, {n_fin} finished)"]),
                    static=True)
            rec.send_columns(path, indexes=time(gi), columns=rr.Scalars.columns(scalars=mean))
            entities.append(path)
            ok = ~np.isnan(lo)
            for side, v in (("lo", lo), ("hi", hi)):
                bpath = f"band/{m}/{slug}/{side}"
                rec.log(bpath, rr.SeriesLines(colors=[_light(col)], widths=1.0,
                                              names=[f"{label} 95% CI"]), static=True)
                if ok.any():
                    rec.send_columns(bpath, indexes=time(gi[ok]),
                                     columns=rr.Scalars.columns(scalars=v[ok]))
                entities.append(bpath)
    rec.log("table", rr.TextDocument(final_table(groups), media_type="text/markdown"),
            static=True)
    for (_, r), (_, slug) in zip(with_eps, behaviour, strict=True):
        nav = _flat(r.config).get("env.nav_type")
        if nav is None:
            continue
        rec.set_time("iteration", sequence=int(r.episodes.get("global_iteration", 0)))
        b = Behaviour(rec, int(nav), root=f"behaviour/{slug}")
        b.episodes(r.episodes)
    rec.flush()
    rec.disconnect()
    compacted = compact_rrd(out)[0] if compact else False
    kept = list(best.values())
    return {"out": str(out), "runs": len(kept), "finished": sum(r.finished for r in kept),
            "duplicates": dropped,
            "methods": {lab: [r.seed for r in rs] for lab, rs in groups.items()},
            "entities": entities, "behaviour": [s for _, s in behaviour],
            "compacted": compacted, "bytes": out.stat().st_size}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis compare", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="+", help="run directories and/or sweep directories")
    ap.add_argument("-o", "--out", default="compare.rrd", help="recording to write "
                    "(default: compare.rrd)")
    ap.add_argument("--spawn", action="store_true", help="open it in the rerun viewer")
    ap.add_argument("--name", default=None, help="recording name (default: the paths)")
    a = ap.parse_args(argv)
    dirs = run_dirs(a.paths)
    runs = [r for r in map(load_run, dirs) if r is not None]
    if not runs:
        print(f"no run with a record under {', '.join(a.paths)}", file=sys.stderr)
        return 2
    info = build(runs, Path(a.out), name=a.name or "compare: " + ", ".join(a.paths))
    methods = "; ".join(f"{m}: seeds {', '.join(map(str, s))}"
                        for m, s in info["methods"].items())
    print(f"{info['out']}: {info['runs']} runs ({info['finished']} finished) of "
          f"{len(info['methods'])} method(s): {methods}; {info['bytes']} bytes")
    if info["duplicates"]:
        print(f"{len(info['duplicates'])} run(s) repeat the method and seed of another and were "
              f"left out: {', '.join(info['duplicates'])}")
    if len(dirs) > len(runs):
        print(f"{len(dirs) - len(runs)} run(s) without a config record yet were skipped")
    if a.spawn:
        from dacorl.tracking.rerun_sink import _has_display
        from dacorl.tracking.rrd_compact import rerun_cli

        cli = rerun_cli()
        if cli is None or not _has_display():
            why = "no rerun executable found" if cli is None else "no display here"
            print(f"--spawn: {why}; open {info['out']} with `rerun` (or `make viewer-shot "
                  f"RUN={info['out']}`)", file=sys.stderr)
            return 1
        subprocess.Popen([cli, info["out"]], start_new_session=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
