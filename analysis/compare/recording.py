"""Building the comparison recording: one run per method and seed, each group's per-seed
curves, mean and band in a colour of its own, the final table and the last test episodes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.compare.blueprint import compare_blueprint
from analysis.compare.runs import METRICS, Run, _flat, _slug, label_runs
from analysis.compare.table import aggregate, final_table


def _colour(method: str, i: int) -> tuple[int, int, int]:
    from analysis.style import METHOD_COLORS
    from dacorl.tracking.rerun_style import context_colour

    hexc = METHOD_COLORS.get(method)
    if hexc is None:
        return context_colour(i)
    rgb = tuple(int(hexc.lstrip("#")[j : j + 2], 16) for j in (0, 2, 4))
    return (68, 68, 68) if max(rgb) < 40 else rgb  # black is lost on the dark theme


def _light(c, f: float = 0.55):
    return tuple(int(v + (255 - v) * f) for v in c)


def _time(gi) -> list:
    import rerun as rr

    return [rr.TimeColumn("iteration", sequence=gi)]


def _one_per_seed(runs: list[Run]) -> tuple[dict, list[str], dict[str, list[Run]]]:
    """(the run kept per label and seed, the paths of those left out, the kept runs by
    label)."""
    best: dict[tuple[str, int], Run] = {}  # one run per method and seed: finished, longest
    for r in runs:
        old = best.get((r.label, r.seed))
        if old is None or (r.finished, r.extras["tests"]) > (old.finished, old.extras["tests"]):
            best[(r.label, r.seed)] = r
    dropped = [str(r.path) for r in runs if best[(r.label, r.seed)] is not r]
    groups: dict[str, list[Run]] = {}
    for r in sorted(best.values(), key=lambda r: (r.label, r.seed)):
        groups.setdefault(r.label, []).append(r)
    return best, dropped, groups


def _log_series(rec, groups: dict[str, list[Run]]) -> list[str]:
    """Every group's curves, a colour per group; the entity paths logged."""
    from dacorl.tracking.rerun_style import context_colour

    entities = []
    used: set = set()
    for i, (label, rs) in enumerate(groups.items()):
        col = _colour(rs[0].method, i)
        if col in used:  # another group of the same method: a colour of its own
            col = next(c for c in map(context_colour, range(i, i + 99)) if c not in used)
        used.add(col)
        for m in METRICS:
            entities += _log_metric(rec, label, rs, m, col)
    return entities


def _log_metric(rec, label: str, rs: list[Run], m: str, col) -> list[str]:
    """One metric of one group: a line per seed, the mean over seeds and its band."""
    import rerun as rr

    slug = _slug(label)
    n_fin = sum(r.finished for r in rs)
    entities = []
    for r in rs:
        path = f"runs/{slug}/seed{r.seed}/{m}"
        ok = ~np.isnan(r.values[m])
        rec.log(
            path,
            rr.SeriesLines(colors=[col], widths=1.0, names=[f"{label} seed{r.seed}"]),
            static=True,
        )
        if ok.any():
            rec.send_columns(
                path, indexes=_time(r.gi[ok]), columns=rr.Scalars.columns(scalars=r.values[m][ok])
            )
        entities.append(path)
    gi, mean, lo, hi, n = aggregate(rs, m)
    if not gi.size:
        return entities
    path = f"mean/{m}/{slug}"
    rec.log(
        path,
        rr.SeriesLines(
            colors=[col], widths=2.5, names=[f"{label} (n={len(rs)}, {n_fin} finished)"]
        ),
        static=True,
    )
    rec.send_columns(path, indexes=_time(gi), columns=rr.Scalars.columns(scalars=mean))
    entities.append(path)
    ok = ~np.isnan(lo)
    for side, v in (("lo", lo), ("hi", hi)):
        bpath = f"band/{m}/{slug}/{side}"
        rec.log(
            bpath,
            rr.SeriesLines(colors=[_light(col)], widths=1.0, names=[f"{label} 95% CI"]),
            static=True,
        )
        if ok.any():
            rec.send_columns(
                bpath, indexes=_time(gi[ok]), columns=rr.Scalars.columns(scalars=v[ok])
            )
        entities.append(bpath)
    return entities


def _log_behaviour(rec, with_eps: list[tuple[str, Run]], behaviour: list[tuple[str, str]]):
    """The last test episodes of each group's first seed (navigation envs only)."""
    from dacorl.tracking.rerun_draw import Behaviour

    for (_, r), (_, slug) in zip(with_eps, behaviour, strict=True):
        nav = _flat(r.config).get("env.nav_type")
        if nav is None:
            continue
        rec.set_time("iteration", sequence=int(r.episodes.get("global_iteration", 0)))
        b = Behaviour(rec, int(nav), root=f"behaviour/{slug}")
        b.episodes(r.episodes)


def build(runs: list[Run], out: Path, *, name: str = "compare", compact: bool = True) -> dict:
    """Write the comparison recording ``out``; returns what it holds."""
    import rerun as rr

    from dacorl.tracking.rerun_style import context_annotation
    from dacorl.tracking.rrd_compact import compact_rrd

    label_runs(runs)
    best, dropped, groups = _one_per_seed(runs)
    with_eps = [(lab, rs[0]) for lab, rs in groups.items() if rs[0].episodes]
    behaviour = [(lab, _slug(lab)) for lab, _ in with_eps]
    rec = rr.RecordingStream(
        "dacorl", batcher_config=rr.ChunkBatcherConfig(flush_tick=3600.0, flush_num_bytes=8 << 20)
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    rec.save(out, default_blueprint=compare_blueprint(groups, behaviour))
    rec.send_recording_name(name)
    rec.set_log_tick_enabled(False)
    rec.set_log_time_enabled(False)
    rec.log("/", context_annotation(), static=True)
    entities = _log_series(rec, groups)
    rec.log("table", rr.TextDocument(final_table(groups), media_type="text/markdown"), static=True)
    _log_behaviour(rec, with_eps, behaviour)
    rec.flush()
    rec.disconnect()
    compacted = compact_rrd(out)[0] if compact else False
    kept = list(best.values())
    return {
        "out": str(out),
        "runs": len(kept),
        "finished": sum(r.finished for r in kept),
        "duplicates": dropped,
        "methods": {lab: [r.seed for r in rs] for lab, rs in groups.items()},
        "entities": entities,
        "behaviour": [s for _, s in behaviour],
        "compacted": compacted,
        "bytes": out.stat().st_size,
    }
