"""The per-env table of docs/hyperparameters.md ("sigma and alpha") from the rows of
:func:`analysis.select.blind_selection` (``python -m analysis sigmas``)."""

from __future__ import annotations


def blind_selection_markdown(rows: list[dict]) -> str:
    """The per-env table of docs/hyperparameters.md ("sigma and alpha")."""
    if not rows:
        return ""
    ts = [str(t) for t in rows[0]["check"]]
    head = " | ".join(f"K_T / ARI (tasks.seed {t})" for t in ts)
    lines = [
        f"Chosen on tasks.seed={rows[0]['selection_tasks_seed']}, features only: the "
        "detector setting whose partition is most probable under its own CRP mixture "
        "(docs/hyperparameters.md). Learning seeds "
        f"{', '.join(map(str, rows[0]['seeds']))}; K_T and ARI are means over them at the "
        "chosen (sigma, alpha), reported, never used. *s*: the mixture's fitted scale; "
        "*alpha range*: the alphas tied at the maximum. Written by "
        "`python -m analysis sigmas`.",
        "",
        f"| env | dim | sigma | s | alpha | alpha range | {head} |",
        "|:--|--:|--:|--:|--:|:--|" + "--:|" * len(ts),
    ]
    for r in rows:
        cells = " | ".join(
            f"{r['check'][t]['K_T_mean']:.1f} / {r['check'][t]['ari_mean']:.2f}" for t in ts
        )
        edge = f" (edge: {', '.join(r['on_edge'])})" if r["on_edge"] else ""
        lo, hi = r["alpha_range"]
        lines.append(
            f"| {r['env']} | {r['dim']} | {r['sigma']:.3g} | {r['fitted_sigma']:.3g} "
            f"| {r['alpha']:.3g}{edge} | {lo:.2g} - {hi:.2g} | {cells} |"
        )
    lines += ["", "K_T per learning seed:", ""]
    for r in rows:
        per = "; ".join(f"tasks.seed {t}: {', '.join(map(str, r['check'][t]['K_T']))}" for t in ts)
        lines.append(f"- {r['env']}: {per}")
    return "\n".join(lines) + "\n"
