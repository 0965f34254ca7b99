"""Sensitivity of DaCoRL to sigma and lambda (``+experiment=sensitivity_type1``).

The runs are DaCoRL on Type I navigation on the selection task sequence (tasks.seed=1; every
paper table uses tasks.seed=0), one key varied at a time from the defaults. The table gives,
per (sigma, lambda), R_bar_ave, forgetting, K_T and ARI over the learning seeds, and applies
the stated rule for lambda: keep the default unless another value's mean R_bar_ave beats it
by more than the larger of the two across-seed stds.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from analysis.departures import only
from analysis.detection import SELECTION_TASKS_SEED
from analysis.select import Context
from analysis.stats import make_cell

ENV = "navigation_type1"
METHOD = "dacorl"
DEFAULT_LAMBDA = 1.0  # the default when this study ran; kd_lambda_rule below now sets it
#: the keys the study varies (its runs' only departures from the defaults)
VARIED = ("context.sigma", "method.kd_lambda")
METRICS = (("R_bar_ave", "R̄_ave"), ("forgetting", "F"), ("num_contexts", "K_T"), ("ari", "ARI"))


def sensitivity_runs(ctx: Context) -> pd.DataFrame:
    r = ctx.runs
    if r.empty:
        return r
    r = r[(r["env"] == ENV) & (r["method"] == METHOD) & (r["tasks_seed"] == SELECTION_TASKS_SEED)]
    if "departures" in r:  # the study varies sigma and lambda; a run that varies more is not its
        r = r[r["departures"].map(lambda d: only(d, VARIED)).astype(bool)]
    p = ctx.pick_protocol(r)
    return r[r["protocol"] == p] if not r.empty else r


def _cell(g: pd.DataFrame, metric: str):
    return make_cell(
        g[metric].tolist(), g["seed"].tolist(), g["partial"].tolist(), g["path"].tolist()
    )


def _pm(c, digits: int = 2) -> str:
    if c.n == 0:
        return "-"
    return f"{c.mean:.{digits}f} ± {c.std:.{digits}f}"


def lambda_rule(rows: list[dict], sigma: float) -> str:
    """The lambda the stated rule keeps at ``sigma``, and why."""
    at = {r["kd_lambda"]: r for r in rows if math.isclose(r["sigma"], sigma)}
    base = next((v for k, v in at.items() if math.isclose(k, DEFAULT_LAMBDA)), None)
    if base is None or len(at) < 2:
        return "not enough runs to apply the lambda rule"
    best = max(at.values(), key=lambda r: r["R_bar_ave"].mean)
    margin = max(best["R_bar_ave"].std, base["R_bar_ave"].std)
    if best is base or best["R_bar_ave"].mean - base["R_bar_ave"].mean <= margin:
        return (
            f"the rule keeps lambda = {DEFAULT_LAMBDA:g}: no other lambda beats it by more "
            f"than the across-seed std ({margin:.2f})"
        )
    return (
        f"the rule would switch to lambda = {best['kd_lambda']:g}: its mean R̄_ave beats "
        f"lambda = {DEFAULT_LAMBDA:g} by {best['R_bar_ave'].mean - base['R_bar_ave'].mean:.2f}"
        f" (> the across-seed std {margin:.2f})"
    )


def write_sensitivity(ctx: Context, out: Path) -> list[Path]:
    r = sensitivity_runs(ctx)
    rows = []
    if not r.empty:
        for (sigma, lam), g in r.groupby(["sigma", "kd_lambda"], sort=True):
            rows.append(
                {
                    "sigma": float(sigma),
                    "kd_lambda": float(lam),
                    "n": len(g),
                    "seeds": sorted(int(s) for s in g["seed"]),
                    **{m: _cell(g, m) for m, _ in METRICS},
                }
            )
    protocol = ctx.pick_protocol(r)
    lines = [
        "# Sensitivity of DaCoRL to sigma and lambda (Type I navigation)",
        "",
        f"DaCoRL on the selection task sequence tasks.seed={SELECTION_TASKS_SEED} (the "
        "tables use tasks.seed=0), one key varied at a time from the defaults (sigma 0.25, "
        f"lambda {DEFAULT_LAMBDA:g}); mean ± std over learning seeds (sample std, ddof 1); "
        "protocol "
        f"`{protocol}`. Runs: `python launch/train.py -m +experiment=sensitivity_type1 "
        "context.sigma=...` (or `method.kd_lambda=...`).",
        "",
        "| sigma | lambda | seeds | " + " | ".join(lab for _, lab in METRICS) + " |",
        "|--:|--:|:-:|" + ":-:|" * len(METRICS),
    ]
    for row in rows:
        lines.append(
            f"| {row['sigma']:g} | {row['kd_lambda']:g} | "
            f"{','.join(map(str, row['seeds']))} | "
            + " | ".join(_pm(row[m]) for m, _ in METRICS)
            + " |"
        )
    if not rows:
        lines.append("| *missing* | | | " + " | ".join("" for _ in METRICS) + " |")
    lines += ["", f"- lambda: {lambda_rule(rows, 0.25)}."] if rows else []
    csv_rows = [
        {
            "sigma": row["sigma"],
            "kd_lambda": row["kd_lambda"],
            "n": row["n"],
            "seeds": ";".join(map(str, row["seeds"])),
            **{f"{m}_{s}": repr(getattr(row[m], s)) for m, _ in METRICS for s in ("mean", "std")},
        }
        for row in rows
    ]
    md, csv = out / "sensitivity.md", out / "sensitivity.csv"
    md.write_text("\n".join(lines) + "\n")
    csv.write_text(pd.DataFrame(csv_rows).to_csv(index=False) if csv_rows else "sigma,kd_lambda\n")
    return [md, csv]


# -- the kd_lambda rule (conf/experiment/select_kd_lambda.yaml) ---------------------------------
LAMBDA_TIE = 0.1  # a smaller difference in mean R_bar_ave goes to the larger lambda


def kd_lambda_rule(runs: pd.DataFrame) -> tuple[str, float | None]:
    """The rule of conf/experiment/select_kd_lambda.yaml on the finished DaCoRL runs of
    ``runs`` (tasks.seed=1, 10 tasks, protocol paper): a Markdown table of R_bar_ave per
    navigation type and lambda, and the chosen lambda (None without runs)."""
    r = runs[
        (runs["method"] == METHOD)
        & (runs["tasks_seed"] == SELECTION_TASKS_SEED)
        & (runs["num_tasks"] == 10)
        & (runs["protocol"] == "paper")
        & ~runs["partial"]
    ]
    if "departures" in r:  # the rule's runs vary lambda only
        r = r[r["departures"].map(lambda d: only(d, ("method.kd_lambda",))).astype(bool)]
    if r.empty:
        return "no selection runs\n", None
    table = r.pivot_table(index="kd_lambda", columns="env", values="R_bar_ave", aggfunc="mean")
    table["mean"] = table.mean(axis=1)
    complete = table.dropna()
    best = complete["mean"].max()
    chosen = float(max(lam for lam, v in complete["mean"].items() if v >= best - LAMBDA_TIE))
    lines = [
        "| kd_lambda | " + " | ".join(table.columns) + " |",
        "|--:|" + "--:|" * len(table.columns),
    ]
    for lam, row in table.iterrows():
        cells = [f"{v:.2f}" if not math.isnan(v) else "-" for v in row]
        mark = " **chosen**" if lam == chosen else ""
        lines.append(f"| {lam:g}{mark} | " + " | ".join(cells) + " |")
    note = (
        f"\nDaCoRL, protocol paper, first 10 tasks of tasks.seed=1, learning seed 0; "
        f"R_bar_ave per type and their mean; the rule takes the largest lambda within "
        f"{LAMBDA_TIE} of the best mean: {chosen:g}.\n"
    )
    return "\n".join(lines) + "\n" + note, chosen
