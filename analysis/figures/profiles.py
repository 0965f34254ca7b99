"""The aggregate figures of :mod:`analysis.aggregate`: the performance profiles and the
aggregate intervals (IQM, mean, P(DaCoRL > X)), one row of panels per family of envs."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from analysis.figures.common import NO_RUNS, _caption, _no_data, _save, _seeds
from analysis.select import Context
from analysis.style import ENV_LABELS, METHOD_COLORS, METHOD_LABELS, METHOD_LINES, METHODS


def aggregate_figures(ctx: Context, out: Path, captions: dict | None = None) -> list[Path]:
    """The performance profile and the aggregate intervals (IQM, mean, P(DaCoRL > X)) of
    :mod:`analysis.aggregate`, one row of panels per family of envs."""
    from analysis import aggregate as agg

    fams = agg.build(ctx)
    paths = []
    profile_paths, notes = _profiles_figure(fams, agg, out, captions)
    paths += profile_paths
    paths += _intervals_figure(fams, notes, out, captions)
    return paths


def _profiles_figure(
    fams: list, agg, out: Path, captions: dict | None
) -> tuple[list[Path], list[str]]:
    """The performance profiles, and the note on each family's runs (both captions quote it)."""
    fig, axes = plt.subplots(1, len(fams), figsize=(4.6 * len(fams), 3.3), squeeze=False)
    notes = []
    for ax, fam in zip(axes[0], fams, strict=True):
        ax.set_title(f"{fam.title}, protocol {fam.protocol}")
        prof, cis = agg.profiles(fam)
        for m in METHODS:
            if m not in prof:
                continue
            ls, marker = METHOD_LINES[m]
            ax.plot(
                agg.TAUS,
                prof[m],
                color=METHOD_COLORS[m],
                ls=ls,
                marker=marker,
                ms=3,
                markevery=(METHODS.index(m), 8),
                lw=1.3,
                label=f"{METHOD_LABELS[m]} (n={fam.n_runs[m]})",
            )
            ax.fill_between(
                agg.TAUS, cis[m][0], cis[m][1], color=METHOD_COLORS[m], alpha=0.12, lw=0
            )
        if not prof:
            _no_data(ax)
        else:
            ax.legend(frameon=False, fontsize=7)
        ax.set_xlabel(r"normalised score $\tau$")
        ax.set_ylabel(r"fraction of runs with score $> \tau$")
        ax.set_ylim(-0.02, 1.02)
        notes.append(_fam_note(fam, agg))
    fig.tight_layout()
    _caption(
        fig,
        captions,
        "performance_profile",
        "Performance profiles (rliable score distributions): the fraction of (env x seed) "
        "runs whose normalised R̄_ave exceeds tau; 0 / 1 = the lowest / highest per-method "
        "mean of the methods not told the labels, per env; band: 95% stratified bootstrap. "
        + " ".join(notes),
    )
    return _save(fig, out, "performance_profile"), notes


def _intervals_figure(fams: list, notes: list[str], out: Path, captions: dict | None) -> list[Path]:
    cols = (("IQM", 0), ("Mean", 1), ("P(DaCoRL > X)", None))
    fig, axes = plt.subplots(len(fams), 3, figsize=(11.0, 2.4 * len(fams)), squeeze=False)
    for row, fam in zip(axes, fams, strict=True):
        for ax, (title, idx) in zip(row, cols, strict=True):
            ax.set_title(f"{title}: {fam.title.split(' (')[0]}, protocol {fam.protocol}")
            shown = [m for m in METHODS if (m in fam.point if idx is not None else m in fam.poi)]
            for y, m in enumerate(shown):
                if idx is None:
                    p, lo, hi = fam.poi[m]
                else:
                    p, (lo, hi) = fam.point[m][idx], fam.interval[m][idx]
                ax.plot(
                    [lo, hi], [y, y], color=METHOD_COLORS[m], lw=5, alpha=0.6, solid_capstyle="butt"
                )
                ax.plot([p], [y], marker="|", color="black", ms=12, mew=1.5)
                if hi - lo < 1e-9:  # no spread (one run per env): the estimate alone
                    ax.plot([p], [y], marker=METHOD_LINES[m][1], color=METHOD_COLORS[m], ms=5)
            ax.set_yticks(
                range(len(shown)), [f"{METHOD_LABELS[m]} (n={fam.n_runs[m]})" for m in shown]
            )
            ax.invert_yaxis()
            if idx is None:
                ax.axvline(0.5, color="0.4", lw=0.8, ls="--")
                ax.set_xlim(-0.02, 1.02)
            if not shown:
                _no_data(ax, NO_RUNS if not fam.scores else "no DaCoRL runs")
                ax.set_yticks([])
    fig.tight_layout()
    _caption(
        fig,
        captions,
        "aggregate_intervals",
        "Aggregate normalised R̄_ave over (env x seed) runs: IQM and mean (bar: 95% "
        "stratified-bootstrap interval, tick: estimate; a marker alone where the runs "
        "give no spread) and the probability that a run of DaCoRL beats one of each other "
        "method (0.5: no difference). " + " ".join(notes),
    )
    return _save(fig, out, "aggregate_intervals")


def _fam_note(fam, agg) -> str:
    if not fam.scores:
        return f"{fam.title}: no runs to aggregate."
    n = ", ".join(
        f"{METHOD_LABELS[m]} n={fam.n_runs[m]} ({_seeds(fam.seeds[m])})"
        for m in METHODS
        if m in fam.scores
    )
    left = ", ".join(
        f"{METHOD_LABELS[m]} ({fam.left_out[m]})" for m in METHODS if m in fam.left_out
    )
    return (
        f"{fam.title} (protocol {fam.protocol}; envs "
        + ", ".join(ENV_LABELS[e] for e in fam.envs)
        + f"): {n}"
        + (f"; not aggregated: {left}" if left else "")
        + "."
    )
