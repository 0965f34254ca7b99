"""The saved layout of the comparison recording: means and bands on top, the per-seed curves
and the table below, the last test episodes at the bottom."""

from __future__ import annotations

from analysis.compare.runs import METRICS, Run, _slug


def compare_blueprint(groups: dict[str, list[Run]], behaviour: list[str]):
    import rerun.blueprint as rrb

    from dacorl.tracking.rerun_style import series

    def mean_view(m: str) -> rrb.TimeSeriesView:
        return series(
            f"{METRICS[m]}: mean and 95% CI per method",
            f"/mean/{m}",
            [f"/mean/{m}/**", f"/band/{m}/**"],
        )

    seeds = rrb.Tabs(
        *[
            series(
                f"{METRICS[m]} per seed",
                "/runs",
                [f"/runs/{_slug(lab)}/seed{r.seed}/{m}" for lab, rs in groups.items() for r in rs],
            )
            for m in METRICS
        ]
    )
    rows = [
        rrb.Horizontal(mean_view("R_ave"), mean_view("R_bar_ave")),
        rrb.Horizontal(mean_view("forgetting"), mean_view("K")),
        rrb.Horizontal(
            seeds,
            rrb.TextDocumentView(name="Final metrics", origin="/table"),
            column_shares=[1, 1.3],
        ),
    ]
    if behaviour:
        rows.append(
            rrb.Horizontal(
                *[
                    rrb.Spatial2DView(
                        name=f"{lab}: last test episodes",
                        origin=f"/behaviour/{s}",
                        visual_bounds=rrb.VisualBounds2D(
                            x_range=(-0.65, 0.65), y_range=(-0.65, 0.65)
                        ),
                    )
                    for lab, s in behaviour
                ]
            )
        )
    return rrb.Blueprint(
        rrb.Vertical(*rows, row_shares=[1, 1, 1.2, 1][: len(rows)]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="iteration", play_state="following", state="collapsed"),
    )
