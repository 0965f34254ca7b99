"""The tables of contexts: Table III (R_bar_ave per K_T) and Table VII (the alpha range of each
K_T, from context detection alone)."""

from __future__ import annotations

from analysis.select import Context
from analysis.style import ENV_LABELS, K_VALUES, NAVIGATION
from analysis.table_model import EMPTY, NA, Table, _cells, _paper

#: Table III's last row: every run that ended with more contexts than the paper's rows
BEYOND = "≥9"


def _k_row(k) -> object:
    if k != k:
        return None
    return int(k) if int(k) <= K_VALUES[-1] else BEYOND


def table3(ctx: Context, pv: dict) -> Table:
    runs, protocol = ctx.contexts_runs(NAVIGATION)
    rows = [(k, str(k)) for k in K_VALUES] + [(BEYOND, BEYOND)]
    cols = [(e, ENV_LABELS[e]) for e in NAVIGATION]
    if not runs.empty:
        runs = runs.assign(K=[_k_row(k) for k in runs["num_contexts"]])
    cells = (
        _cells(runs, rows, cols, "K", "env", "R_bar_ave")
        if not runs.empty
        else {(r, c): None for r, _ in rows for c, _ in cols}
    )
    from analysis.detection import choose_alpha

    for (k, e), c in list(cells.items()):
        if c is not None:
            continue
        if k == BEYOND:  # no sweep aims above the paper's rows
            cells[(k, e)] = EMPTY
            continue
        alpha = choose_alpha(ctx.intervals.get(e, {}), k) if e in ctx.intervals else None
        if e in ctx.intervals and alpha is None:
            cells[(k, e)] = NA  # no alpha of the grid gives this K_T on any seed
        else:
            if alpha is not None:
                ctx.need_alpha(e, alpha, protocol)
    t = Table(
        3,
        "Numerical results of $\\bar{\\mathcal{R}}_{ave}$ of DaCoRL with different "
        "numbers of instantiated contexts in the robot Navigation tasks",
        "table:performance_Instantiated_Contexts",
        "$K_T$",
        rows,
        cols,
        cells,
        _paper(pv["table3"], rows, cols),
        protocol,
        "max",
        no_bold=(),
        rule_before=(),
        metric="R_bar_ave",
    )
    t.notes.append(
        "Rows are the K_T each run ended with (its summary's num_contexts), so runs "
        "of one alpha may fall in different rows: exploration noise differs by "
        "learning seed. Runs of different alphas that formed the same context "
        "assignment on the same seed are one experiment and count once (the lowest "
        f"alpha's run). Row {BEYOND}: the runs that ended with 9 or more contexts, "
        "beyond the paper's rows (no sweep aims at them). The sweep's alpha per K_T "
        "(`python -m analysis alphas`): among the alphas giving it on the most "
        "learning seeds, the one nearest the log-middle of its range on seed 0 "
        "(Table VII). '-': no alpha (0, or 1e-120 to 10 on Table VII's log grid) "
        "gives that K_T on any of seeds 0-4."
    )
    return t


def table7(ctx: Context, pv: dict) -> Table:
    from analysis.detection import LINEAR, LOG_ALPHA_MAX, LOG_ALPHA_MIN, PER_DECADE

    rows = [(k, str(k)) for k in K_VALUES]
    cols = [(e, ENV_LABELS[e]) for e in NAVIGATION]
    cells, linear = {}, {}
    for k, _ in rows:
        for e, _ in cols:
            if e not in ctx.intervals:
                cells[(k, e)] = linear[(k, e)] = None
                continue
            iv = ctx.intervals[e].get("0", {}).get(str(k))
            cells[(k, e)] = iv if iv is not None else NA
            lin = ctx.intervals.get(LINEAR, {}).get(e, {}).get("0", {}).get(str(k))
            linear[(k, e)] = lin if lin is not None else NA
    t = Table(
        7,
        "Numerical range of the concentration parameter $\\alpha$ related to "
        "different numbers of instantiated contexts in the navigation tasks",
        "table:concentration_parameter",
        "$K_T$",
        rows,
        cols,
        cells,
        _paper(pv["table7"], rows, cols),
        None,
        None,
        kind="interval",
        no_bold=(),
        rule_before=(),
    )
    t.linear = linear
    sig = ", ".join(
        f"{ENV_LABELS[e]} {ctx.defaults[e]['context']['sigma']:.3g}"
        for e in NAVIGATION
        if e in ctx.defaults
    )
    t.notes += [
        "Context detection alone (no training) over each env's default task sequence, "
        "features explored as a run with learning seed 0 explores them (the CSV has seeds "
        f"0-4). alpha on a log grid: 0, then {PER_DECADE} points per decade from "
        f"1e{LOG_ALPHA_MIN} to {10**LOG_ALPHA_MAX:g} (adjacent points a factor "
        f"{10 ** (1 / PER_DECADE):.3f} apart); 'on the paper's grid': the same on the "
        "paper's grid, 0.001 steps in [0, 1]. A range is [lowest, highest] grid point giving "
        "the K_T, found by bisection assuming K_T non-decreasing in alpha (checked against "
        "every grid point in the tests).",
        f"Our sigma ({sig}; chosen blind, docs/hyperparameters.md) is not the paper's, "
        "which is unknown: the scale of alpha differs with it (the detector weighs "
        "log alpha against -|x - mu|^2 / 2 sigma^2), so our ranges sit decades below the "
        "paper's, and on the paper's grid most K_T get no alpha at all. What carries over is "
        "the paper's insensitivity claim: each K_T is given by a continuous range of alpha, "
        "whose width is measured here in decades.",
        "*decades*: log10(highest / lowest); 0.00: a single grid point (narrower than a grid "
        "step); ∞: the range reaches alpha = 0 (K_T = 1 for every alpha below its highest). "
        "'-': no alpha of the grid gives that K_T.",
    ]
    return t
