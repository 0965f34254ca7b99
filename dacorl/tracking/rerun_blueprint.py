"""The layout ``run.rrd`` opens with: the run's questions answered on one screen.

It opens at the end of the recording and follows a live run (``play_state="following"``);
every time series spans the whole run; each plot has one quantity scale. Rows, top to bottom:

1. test return (R_ave, R-bar_ave so far), forgetting so far, training return, K_t over the
   ARI so far;
2. the RL loss (and the total), the distillation and EWC losses, the gradient norm (a tab
   beside it: other training signals), the latest test's return per task;
3. heatmaps of tasks x tests (one period per unit of width): the test return, the head used
   (coloured by context), and the transfer matrix R_i(j) (a column per finished period);
4. the context map and a legend of the contexts, the posterior at the period start, the
   period's task with its test episodes (navigation) or a test episode as video (MuJoCo), and
   tabs: Summary, Events, Log, Config.
"""

from __future__ import annotations

import uuid

import rerun.blueprint as rrb

from dacorl.tracking.rerun_style import series

LEGEND_ROWS = 12  # contexts the legend view frames (more: zoom out)


def _image_view(
    name: str, origin: str, rows: int | None, cols: int | None, contents: str = "$origin/**"
) -> rrb.Spatial2DView:
    """The origin's own transform is not applied in its view: images that carry one (their
    place and scale) are shown from their parent."""
    bounds = rrb.VisualBounds2D(x_range=(0, cols), y_range=(0, rows)) if rows and cols else None
    return rrb.Spatial2DView(name=name, origin=origin, contents=contents, visual_bounds=bounds)


def run_blueprint(
    map_title: str, *, num_tasks: int | None = None, behaviour: bool = False, video: bool = False
) -> rrb.Blueprint:
    """``num_tasks`` frames the heatmaps (else they fit what is there);
    ``behaviour``: a view of the test episodes (navigation: paths, goal and puddles);
    ``video``: a view of a test episode per period (MuJoCo: ``behaviour/video``)."""
    curves, training, heatmaps = _curves(), _training(), _heatmaps(num_tasks)
    bottom = _bottom(map_title, behaviour=behaviour, video=video)
    return rrb.Blueprint(
        rrb.Vertical(
            curves,
            training,
            heatmaps,
            rrb.Horizontal(*bottom, column_shares=[1.6, 1, 1, 1][: len(bottom)]),
            row_shares=[1, 1, 1.2, 1.5],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="iteration", play_state="following", state="collapsed"),
    )


def _curves() -> rrb.Horizontal:
    """Row 1: test return, forgetting so far, training return, K_t over the ARI so far."""
    return rrb.Horizontal(
        series(
            "Test return: R_ave, R-bar_ave so far",
            "/metrics",
            ["/metrics/R_ave", "/metrics/R_bar_ave"],
        ),
        series("Forgetting so far", "/metrics/forgetting", legend=False),
        series("Training return", "/train/return", legend=False),
        rrb.Vertical(
            series("K_t: contexts so far", "/context/K", legend=False),
            series(
                "ARI so far (assigned vs true contexts)",
                "/context/ari",
                legend=False,
                y_range=(-0.05, 1.05),
            ),
        ),
    )


def _training() -> rrb.Horizontal:
    """Row 2: the losses, the gradient norm (other training signals in a tab beside it), the
    latest test's return per task."""
    return rrb.Horizontal(
        series("RL loss", "/train/loss", ["/train/loss/rl", "/train/loss/total"]),
        series(
            "Distillation and EWC losses",
            "/train/loss",
            ["/train/loss/**", "- /train/loss/rl", "- /train/loss/total"],
        ),
        rrb.Tabs(
            series("Gradient norm (before clipping)", "/train/grad_norm", legend=False),
            series(
                "Other training signals",
                "/train",
                ["/train/**", "- /train/return", "- /train/loss/**", "- /train/grad_norm"],
            ),
        ),
        rrb.BarChartView(
            name="Latest test: return per task",
            origin="/test/returns",
            plot_legend=rrb.PlotLegend(visible=False),
        ),
    )


def _heatmaps(num_tasks: int | None) -> rrb.Horizontal:
    """Row 3: tasks x tests test return and head used, and the transfer matrix R_i(j)."""
    # a period is one unit wide in the tasks x tests images: they are as wide as R_i(j)
    return rrb.Horizontal(
        _image_view(
            "Test return: tasks (rows) x tests (columns)",
            "/test/heatmap",
            num_tasks,
            num_tasks,
            "/test/heatmap/returns",
        ),
        _image_view(
            "Head used: tasks x tests (colour: context)",
            "/test/heatmap",
            num_tasks,
            num_tasks,
            "/test/heatmap/heads",
        ),
        _image_view("Transfer R_i(j): task i x period j", "/test/transfer", num_tasks, num_tasks),
    )


def _bottom(map_title: str, *, behaviour: bool, video: bool) -> list:
    """Row 4: the context map and legend, the posterior, the behaviour view (navigation or
    MuJoCo, if any) and the Summary, Events, Log, Config tabs."""
    bottom: list = [
        rrb.Horizontal(
            rrb.Spatial2DView(name=map_title, origin="/context/map"),
            rrb.Spatial2DView(
                name="Legend",
                origin="/context/legend",
                visual_bounds=rrb.VisualBounds2D(x_range=(-3.2, 3.2), y_range=(-0.8, LEGEND_ROWS)),
            ),
            column_shares=[2.2, 1],
        ),
        rrb.Spatial2DView(
            name="Context posterior at the period start", origin="/context/posterior"
        ),
    ]
    if behaviour:
        bottom.append(
            rrb.Spatial2DView(
                name="Behaviour: the period's task and its test episodes",
                origin="/behaviour",
                visual_bounds=rrb.VisualBounds2D(x_range=(-0.65, 0.65), y_range=(-0.65, 0.65)),
            )
        )
    elif video:
        bottom.append(
            rrb.Spatial2DView(
                name="Behaviour: a test episode (timeline episode_time plays them)",
                origin="/behaviour",
                visual_bounds=rrb.VisualBounds2D(x_range=(-0.55, 0.55), y_range=(-0.5, 0.42)),
            )
        )
    bottom.append(
        rrb.Tabs(
            rrb.TextDocumentView(name="Summary", origin="/run/summary"),
            rrb.TextLogView(name="Events", origin="/events"),
            rrb.TextLogView(name="Log", origin="/logs"),
            rrb.TextDocumentView(name="Config", origin="/run/config"),
            active_tab="Summary",
        )
    )
    return bottom


_KINDS = {1: "Tabs", 2: "Horizontal", 3: "Vertical", 4: "Grid"}


def read_blueprint(path) -> dict:
    """The default layout saved in an ``.rrd``, as plain data (for tests and tools):
    ``views`` (id -> name, class, origin, contents and the view's properties, e.g.
    ``TimeAxis:view_range``), ``containers`` (id -> kind, contents, active_tab), ``root``,
    ``panels`` (time_panel etc. -> their fields), and ``order``: the view names depth first."""
    ents = _entities(path)
    views, containers = _views_and_containers(ents)
    root = _root(ents)
    panels = {p.strip("/"): f for p, f in ents.items() if p.endswith("_panel")}
    order = _order(root, views, containers)
    return {
        "views": views,
        "containers": containers,
        "root": root,
        "panels": panels,
        "order": order,
    }


def _entities(path) -> dict[str, dict]:
    """Entity path -> the last value of each of its component fields, from the blueprint."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    found = reader.blueprints()
    if not found:
        raise ValueError(f"{path}: no blueprint")
    ents: dict[str, dict] = {}
    for chunk in reader.stream(store=found[0]):
        rb = chunk.to_record_batch()
        e = ents.setdefault(chunk.entity_path, {})
        for name in rb.schema.names:
            vals = [v for v in rb.column(name).to_pylist() if v is not None]
            if vals and ":" in name:
                v = vals[-1]
                e[name] = v[0] if isinstance(v, list) and len(v) == 1 else v
    return ents


def _views_and_containers(ents: dict[str, dict]) -> tuple[dict, dict]:
    """The views (id -> name, class, origin, contents, properties) and the containers."""
    views, containers = {}, {}
    for path_, fields in ents.items():
        parts = path_.strip("/").split("/")
        if parts[0] == "view" and len(parts) == 2:
            v = views.setdefault(parts[1], {})
            v.update(
                name=fields.get("ViewBlueprint:display_name"),
                cls=fields.get("ViewBlueprint:class_identifier"),
                origin=fields.get("ViewBlueprint:space_origin"),
            )
        elif parts[0] == "view":
            v = views.setdefault(parts[1], {})
            if "ViewContents:query" in fields:
                q = fields["ViewContents:query"]
                v["contents"] = q if isinstance(q, list) else [q]
            v.update({k: x for k, x in fields.items() if not k.startswith("ViewContents")})
        elif parts[0] == "container":
            c = fields.get("ContainerBlueprint:contents") or []
            containers[parts[1]] = {
                "kind": _KINDS.get(fields.get("ContainerBlueprint:container_kind")),
                "contents": c if isinstance(c, list) else [c],
                "active_tab": fields.get("ContainerBlueprint:active_tab"),
            }
    return views, containers


def _root(ents: dict[str, dict]) -> str:
    """The id of the viewport's root container."""
    root = ents.get("/viewport", {}).get("ViewportBlueprint:root_container") or ""
    if isinstance(root, list) and len(root) == 16:  # a UUID's bytes
        root = str(uuid.UUID(bytes=bytes(root)))
    root = str(root).split("/")[-1]
    return root


def _order(root: str, views: dict, containers: dict) -> list[str]:
    """The view names, depth first from the root container."""
    order: list[str] = []

    def walk(ref: str) -> None:
        kind, _, ident = ref.rpartition("/")
        if kind == "view" and ident in views:
            order.append(views[ident]["name"])
        for child in containers.get(ident, {}).get("contents", []):
            walk(child)

    walk(f"container/{root}")
    return order
