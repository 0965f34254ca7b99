"""The K_T that DaCoRL's runs form, from context detection alone (claims N9 and M3).

DaCoRL's contexts depend on nothing a run learns: each task's feature comes from uniform-random
exploration on the run's own random stream (learning seed, task), and the CRP detector sees
only those features. So a run of learning seed s at any protocol forms exactly the K_T that the
detector forms on those features, and the blind selection of sigma and alpha
(``python -m analysis sigmas``) records it for seeds 0-4 on the tables' sequence
(``sigma_selection.json``, ``check["0"]``). The ledger decides the K_T claims from that record,
for all five seeds, where the paper-protocol runs would give a few seeds, or none (MuJoCo); a
test checks that every published DaCoRL run formed the record's K_T for its seed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from analysis.results_read import PUBLISHED

TABLES_TASKS_SEED = "0"


def detected_contexts(defaults: dict, record: Path | None = None) -> dict[str, dict[int, int]]:
    """``{env: {learning seed: K_T}}`` on the tables' sequence, for each env whose record was
    made at the detector setting a run of it gets by default (``defaults``: env -> composed
    ``context`` config, as ``Context.defaults``); an env whose default has changed since
    (another sigma, alpha or feature option) is left out, so its claim falls back on runs."""
    path = Path(record) if record is not None else PUBLISHED / "sigma_selection.json"
    if not path.exists():
        return {}
    out = {}
    for rec in json.loads(path.read_text()):
        env = rec.get("env")
        ctx = (defaults.get(env) or {}).get("context")
        check = rec.get("check", {}).get(TABLES_TASKS_SEED)
        if not ctx or not check or ctx.get("features", "mean") != "mean":
            continue
        same = all(
            math.isclose(float(ctx[k]), float(rec[k]), rel_tol=1e-5) for k in ("sigma", "alpha")
        )
        if same:
            out[env] = {int(s): int(k) for s, k in zip(rec["seeds"], check["K_T"], strict=True)}
    return out
