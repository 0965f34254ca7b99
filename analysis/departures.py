"""A run's departures from its experiment's settings: the command-line overrides (Hydra's
``.hydra/overrides.yaml``, written by ``launch/train.py`` into every run directory) that change
what it computes without placing it in a table cell.

The tables place a run by its env, method, protocol, head init, seeds and (DaCoRL) alpha, read
from its config. Any other override (``context.sigma=0.1``, ``algo.lr=0.01``,
``protocol.iterations_per_task=500``) makes it a variant of that cell's experiment, so no main
table, Table III or Fig. 7 takes it; studies that vary a key on purpose (the sensitivity
study: sigma and lambda) accept their own keys (:func:`only`).

The runner keeps a copy of ``overrides.yaml`` in the MCAP's ``config`` metadata, so a run
directory reduced to its record still says. A run made through :func:`dacorl.runner.run`
directly, without ``launch/train.py``, records there instead what its config changes from the
config its group choices compose to (:mod:`dacorl.overrides`, at the run's own commit); only
where that cannot be known (a ``name`` that is no option file) is none recorded, and its config
taken as its experiment's.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import yaml

OVERRIDES = Path(".hydra") / "overrides.yaml"
#: override keys that place a run in its table cell (the tables read them from its config)
CELL_KEYS = frozenset(
    {"env", "method", "protocol", "head_init", "seed", "tasks.seed", "tasks.num_tasks"}
)
#: override keys, and key prefixes, that change nothing a run computes
NOT_RESULTS = frozenset({"resume", "progress", "experiment"})
NOT_RESULTS_PREFIXES = ("tracking.", "hydra.", "hydra/")
#: methods whose alpha places them in a cell (Table III's alpha sweeps; the main tables take
#: the env's default alpha from the runs' alpha column)
ALPHA_IN_CELL = frozenset({"dacorl"})
#: separates the departures of a run in its ``departures`` column
SEP = " "


def read_overrides(run_dir: Path, meta: dict | None = None) -> list[str] | None:
    """The run's command-line overrides: ``.hydra/overrides.yaml``, else the copy the runner
    keeps in the MCAP's ``config`` metadata (``overrides_yaml``; ``meta``: the MCAP's metadata),
    else None. Parsed as plain YAML (``yaml.safe_load``: nothing in a run directory executes
    code)."""
    f = Path(run_dir) / OVERRIDES
    try:
        text = (
            f.read_text()
            if f.is_file()
            else ((meta or {}).get("config") or {}).get("overrides_yaml")
        )
        data = yaml.safe_load(text) if isinstance(text, str) else None
    except (OSError, ValueError, yaml.YAMLError):
        return None
    if not isinstance(data, list):
        return None
    return [str(x) for x in data]


def override_key(override: str) -> str:
    """``context.sigma`` of ``context.sigma=0.1``, ``experiment`` of ``+experiment=x``,
    ``algo.lr`` of ``~algo.lr``."""
    return override.split("=", 1)[0].lstrip("+~").strip()


def departures(overrides: Iterable[str] | None, method: str | None) -> str:
    """The overrides that take a run away from its cell's experiment, sorted, space-separated
    (``""``: none)."""
    out = []
    for o in overrides or ():
        key = override_key(o)
        if key in CELL_KEYS or key in NOT_RESULTS or key.startswith(NOT_RESULTS_PREFIXES):
            continue
        if key == "context.alpha" and method in ALPHA_IN_CELL:
            continue
        out.append(o.lstrip("+").strip().replace(SEP, ""))
    return SEP.join(sorted(out))


def keys(text: str | None) -> set[str]:
    """The override keys of a ``departures`` column's value."""
    if not isinstance(text, str):
        return set()
    return {override_key(o) for o in text.split(SEP) if o}


def only(text: str | None, allowed: Iterable[str]) -> bool:
    """Whether a run departs from its experiment in ``allowed`` keys at most."""
    return keys(text) <= set(allowed)
