"""Aggregate metrics over envs and seeds, as the field now reports them (the ``rliable``
library, Agarwal et al., NeurIPS 2021): ``aggregate.{md,csv,tex}`` and, in the figures,
``performance_profile`` and ``aggregate_intervals``.

For each family of envs (navigation: Table I; MuJoCo: Table II) and each method, over all its
(env x seed) runs of the main comparison:

- **normalised score**: per env, R̄_ave mapped linearly so that 0 is the lowest and 1 the
  highest *per-method mean* among the methods that are not told the labels (the Oracle is left
  out of the scale, as the paper leaves it out of "best"; it is scored on the same scale and
  may exceed 1). Why: R̄_ave has different units in each env (navigation: distances summed
  over 100 steps; MuJoCo: alive bonus minus velocity error), the runs record no random-policy
  or expert return to anchor a scale on, and the score must read run results only, never the
  generating labels. It is relative: 1 means "as good as the best of the compared methods'
  means in that env", so the aggregates rank methods, they do not say how good any is;
- **IQM** (the mean of the middle 50% of all runs' scores) and the **mean**, with 95%
  stratified-bootstrap percentile intervals (runs resampled within each env);
- **P(DaCoRL > X)**, the probability of improvement (per env, the chance that a random run of
  DaCoRL beats one of X, averaged over envs), with its bootstrap interval;
- the **performance profile**: the fraction of runs whose score exceeds tau, with bands.

A method enters a family only with runs on every env of it (the bootstrap stratifies by env);
seeds are those it has on every env. These are descriptions of the runs at the tables'
protocol, not verdicts: the claims ledger makes those.
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import io
import math
import sys
import types
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from analysis.select import Context
from analysis.style import BASELINES, ENV_LABELS, METHOD_LABELS, METHODS, MUJOCO, NAVIGATION

REPS = 2_000  # bootstrap resamples (rliable's default for profiles)
SEED = 0  # numpy's global generator, which rliable draws from, is seeded with it per call
LEVEL = 0.95
FAMILIES = (
    ("navigation", "Navigation (Table I)", NAVIGATION),
    ("mujoco", "MuJoCo (Table II)", MUJOCO),
)
TAUS = np.linspace(-0.5, 1.5, 81)  # the performance profile's thresholds
METRIC = "R_bar_ave"


def rliable():
    """(rliable.library, rliable.metrics). rliable 1.2 pins arch < 8, whose package
    ``__init__`` imports arch's univariate models, which fail to import with pandas >= 3
    (``pandas.util._decorators.deprecate_kwarg`` changed). rliable uses only
    ``arch.bootstrap``: when the plain import fails that way, ``arch`` is loaded as a bare
    namespace so that ``arch.bootstrap`` imports without the models."""
    try:
        from rliable import library, metrics
    except TypeError:
        for k in [k for k in sys.modules if k.split(".")[0] in ("arch", "rliable")]:
            del sys.modules[k]
        spec = importlib.util.find_spec("arch")
        bare = types.ModuleType("arch")
        bare.__path__ = list(spec.submodule_search_locations)
        bare.__spec__, bare.__file__ = spec, spec.origin
        sys.modules["arch"] = bare
        from rliable import library, metrics
    return library, metrics


@contextlib.contextmanager
def _seeded(seed: int = SEED):
    """rliable's bootstrap draws from numpy's global generator: seed it, then put it back."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def poi(x: np.ndarray, y: np.ndarray) -> float:
    """rliable.metrics.probability_of_improvement (the Mann-Whitney U over runs, per env,
    averaged over envs) without a scipy call per env: the same numbers, fast enough to
    bootstrap (a test checks it against rliable's)."""
    gt = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    eq = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(gt + 0.5 * eq))


@dataclass
class Family:
    key: str
    title: str
    envs: tuple[str, ...]  # the envs scored (those with a scale)
    protocol: str
    scale: dict[str, tuple[float, float]]  # env -> (score 0, score 1) in R_bar_ave
    scores: dict[str, np.ndarray]  # method -> (seeds x envs) normalised scores
    seeds: dict[str, list[int]]
    left_out: dict[str, str]  # method -> why it is not aggregated
    point: dict[str, tuple[float, float]] = field(default_factory=dict)  # (IQM, mean)
    interval: dict[str, tuple[tuple[float, float], tuple[float, float]]] = field(
        default_factory=dict
    )
    poi: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # vs DaCoRL

    @property
    def n_runs(self) -> dict[str, int]:
        return {m: int(s.size) for m, s in self.scores.items()}


def _per_seed(runs: pd.DataFrame, env: str, method: str) -> dict[int, float]:
    r = runs[(runs["env"] == env) & (runs["method"] == method) & runs[METRIC].notna()]
    return {int(s): float(g[METRIC].mean()) for s, g in r.groupby("seed")}


def family(ctx: Context, key: str, title: str, envs, reps: int = REPS) -> Family:
    runs, protocol = replace_missing(ctx).main_runs(envs)
    scale, scored = {}, []
    for e in envs if not runs.empty else ():
        means = [np.mean(list(v.values())) for m in BASELINES if (v := _per_seed(runs, e, m))]
        if len(means) >= 2 and max(means) > min(means):
            scale[e] = (float(min(means)), float(max(means)))
            scored.append(e)
    fam = Family(key, title, tuple(scored), protocol, scale, {}, {}, {})
    if runs.empty or not scored:
        why = "no runs" if runs.empty else "fewer than two methods with runs on any env"
        fam.left_out = dict.fromkeys(METHODS, why)
        return fam
    for m in METHODS:
        by_env = {e: _per_seed(runs, e, m) for e in scored}
        missing = [ENV_LABELS[e] for e, v in by_env.items() if not v]
        if missing:
            fam.left_out[m] = "no runs on " + ", ".join(missing)
            continue
        seeds = sorted(set.intersection(*(set(v) for v in by_env.values())))
        if not seeds:
            fam.left_out[m] = "no seed with runs on every env"
            continue
        lo_hi = [scale[e] for e in scored]
        fam.scores[m] = np.array(
            [
                [(by_env[e][s] - lo) / (hi - lo) for e, (lo, hi) in zip(scored, lo_hi, strict=True)]
                for s in seeds
            ]
        )
        fam.seeds[m] = seeds
    _estimate(fam, reps)
    return fam


def replace_missing(ctx: Context) -> Context:
    """The context with its own record of missing cells (the tables record theirs)."""
    from dataclasses import replace

    return replace(ctx, missing={})


def _estimate(fam: Family, reps: int) -> None:
    if not fam.scores:
        return
    library, metrics = rliable()

    def iqm_mean(s):
        return np.array([metrics.aggregate_iqm(s), metrics.aggregate_mean(s)])

    with _seeded():
        point, ci = library.get_interval_estimates(
            fam.scores, iqm_mean, reps=reps, confidence_interval_size=LEVEL
        )
    for m in fam.scores:
        fam.point[m] = (float(point[m][0]), float(point[m][1]))
        fam.interval[m] = (
            (float(ci[m][0][0]), float(ci[m][1][0])),
            (float(ci[m][0][1]), float(ci[m][1][1])),
        )
    if "dacorl" not in fam.scores:
        return
    pairs = {m: [fam.scores["dacorl"], fam.scores[m]] for m in fam.scores if m != "dacorl"}
    with _seeded():
        point, ci = library.get_interval_estimates(
            pairs, poi, reps=reps, confidence_interval_size=LEVEL
        )
    for m in pairs:
        fam.poi[m] = (float(point[m]), float(ci[m][0][0]), float(ci[m][1][0]))


def profiles(fam: Family, reps: int = REPS):
    """The performance profile (score distribution) of each method, with its bands."""
    if not fam.scores:
        return {}, {}
    library, _ = rliable()
    with _seeded():
        return library.create_performance_profile(fam.scores, TAUS, reps=reps)


def build(ctx: Context, reps: int = REPS) -> list[Family]:
    return [family(ctx, k, t, envs, reps) for k, t, envs in FAMILIES]


# -- writing ---------------------------------------------------------------------------------
def _f(x: float) -> str:
    return "-" if x is None or math.isnan(x) else f"{x:.2f}"


def _ci(p: float, lo: float, hi: float) -> str:
    return f"{_f(p)} [{_f(lo)}, {_f(hi)}]"


def _rows(fam: Family) -> list[dict]:
    out = []
    for m in METHODS:
        row = {
            "family": fam.key,
            "method": m,
            "label": METHOD_LABELS[m],
            "protocol": fam.protocol,
            "envs": len(fam.envs),
            "seeds": ";".join(map(str, fam.seeds.get(m, []))),
            "runs": fam.n_runs.get(m, 0),
            "left_out": fam.left_out.get(m, ""),
        }
        if m in fam.point:
            (iq_lo, iq_hi), (mn_lo, mn_hi) = fam.interval[m]
            row.update(
                iqm=fam.point[m][0],
                iqm_low=iq_lo,
                iqm_high=iq_hi,
                mean=fam.point[m][1],
                mean_low=mn_lo,
                mean_high=mn_hi,
            )
        if m in fam.poi:
            row.update(poi=fam.poi[m][0], poi_low=fam.poi[m][1], poi_high=fam.poi[m][2])
        out.append(row)
    return out


def _scale_note(fam: Family) -> str:
    if not fam.scale:
        return "no env has runs of two methods: nothing to normalise"
    return "score 0 / 1 = R̄_ave " + "; ".join(
        f"{ENV_LABELS[e]} {lo:.2f} / {hi:.2f}" for e, (lo, hi) in fam.scale.items()
    )


def to_markdown(fams: list[Family]) -> str:
    out = [
        "# Aggregate performance over envs and seeds (rliable)",
        "",
        "Normalised R̄_ave per env: 0 = the lowest, 1 = the highest per-method mean of the "
        "methods not told the labels (the Oracle is scored on the same scale, not part of "
        "it), so it reads run results only; a relative scale: it ranks methods, it does not "
        "say how good any is. IQM: the mean of the middle 50% of all (env x seed) runs' "
        f"scores. Intervals: {100 * LEVEL:.0f}% stratified bootstrap (runs resampled "
        f"within each env, {REPS:,} resamples, percentile). P(DaCoRL > X): the probability "
        "that a random run of DaCoRL beats one of X, averaged over envs. A description of "
        "the runs at the tables' protocol, not a verdict (the claims ledger makes those). "
        "Made with the rliable library (Agarwal et al., 2021).",
        "",
    ]
    for fam in fams:
        out += [
            f"## {fam.title}",
            "",
            f"Protocol `{fam.protocol}`; envs: "
            + (", ".join(ENV_LABELS[e] for e in fam.envs) or "none")
            + "; "
            + _scale_note(fam)
            + ".",
            "",
            "| method | runs (envs x seeds) | IQM [95% CI] | mean [95% CI] | "
            "P(DaCoRL > method) [95% CI] |",
            "|:--|:-:|:-:|:-:|:-:|",
        ]
        for r in _rows(fam):
            if r["left_out"]:
                out.append(f"| {r['label']} | - | {r['left_out']} | | |")
                continue
            p = _ci(r["poi"], r["poi_low"], r["poi_high"]) if "poi" in r else "-"
            out.append(
                f"| {r['label']} | {r['runs']} ({r['envs']} x "
                f"{len(r['seeds'].split(';'))}) | "
                f"{_ci(r['iqm'], r['iqm_low'], r['iqm_high'])} | "
                f"{_ci(r['mean'], r['mean_low'], r['mean_high'])} | {p} |"
            )
        out.append("")
    return "\n".join(out)


CSV_COLUMNS = (
    "family",
    "method",
    "protocol",
    "envs",
    "seeds",
    "runs",
    "iqm",
    "iqm_low",
    "iqm_high",
    "mean",
    "mean_low",
    "mean_high",
    "poi",
    "poi_low",
    "poi_high",
    "left_out",
)


def to_csv(fams: list[Family]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for fam in fams:
        for r in _rows(fam):
            w.writerow(
                [
                    "" if r.get(k) is None else repr(r[k]) if isinstance(r[k], float) else r[k]
                    for k in CSV_COLUMNS
                ]
            )
    return buf.getvalue()


def to_latex(fams: list[Family]) -> str:
    lines = [
        "% Aggregate performance (rliable), generated by `python -m analysis tables`.",
        "% Needs \\usepackage{booktabs}.",
        "\\begin{table}[!t]",
        "\\centering",
        "\\caption{Aggregate normalised $\\bar{\\mathcal{R}}_{ave}$ over envs and seeds: "
        "IQM and mean with 95\\% stratified-bootstrap intervals, and the probability "
        "that DaCoRL improves on each method.}",
        "\\label{table:aggregate}",
        "\\begin{tabular}{llccc}",
        "\\toprule",
        "Envs & Method & IQM & Mean & $P(\\mathrm{DaCoRL} > X)$ \\\\",
    ]
    for fam in fams:
        lines.append("\\midrule")
        for r in _rows(fam):
            env = (
                fam.title.split(" (")[0] + f" ({fam.protocol})" if r["method"] == METHODS[0] else ""
            )
            if r["left_out"]:
                lines.append(
                    f"{env} & {r['label']} & \\multicolumn{{3}}{{c}}{{"
                    f"\\textit{{{r['left_out']}}}}} \\\\"
                )
                continue
            p = _ci(r["poi"], r["poi_low"], r["poi_high"]) if "poi" in r else "$-$"
            lines.append(
                f"{env} & {r['label']} & {_ci(r['iqm'], r['iqm_low'], r['iqm_high'])}"
                f" & {_ci(r['mean'], r['mean_low'], r['mean_high'])} & {p} \\\\"
            )
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}", ""]
    return "\n".join(lines)


def write_aggregate(ctx: Context, out) -> list:
    fams = build(ctx)
    files = {
        "aggregate.md": to_markdown(fams),
        "aggregate.csv": to_csv(fams),
        "aggregate.tex": to_latex(fams),
    }
    for name, text in files.items():
        (out / name).write_text(text)
    return [out / n for n in files]
