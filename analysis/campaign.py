"""The campaign's per-run status table (docs/campaign.md, "Status"):
``python -m analysis campaign [DIR] [--protocol paper]``.

One row per (env, method, and head init where it is not the default: Fig. 7's runs) of the
finished runs under DIR (a tree of run directories): the learning seeds, and by seed
R_bar_ave, forgetting, K_T, ARI and the minutes a run takes, measured as the median period
time (from the timestamps of ``train.log``) times the number of periods, so that a run paused
for tests or resumed after a stop is not charged for the pause.
Everything is read as data (JSON, log lines, MCAP records); nothing from a run directory is
executed.

Runs not finished yet (a ``run_identity.json``, no ``summary.json``) follow in a second table:
the periods done, the median period so far and, from it, the time left.

``--merge DOC`` adds the finished runs to the per-run table in DOC (docs/campaign.md) instead
of printing it: the seeds it lacks, each row's seeds in order; a run the table holds already
must agree with it, or nothing is written.

``--flat`` lists instead, per finished run, the *flat periods*: those whose last 100 training
iterations all return about the same very low value (mean below -90, std below 1 on
navigation's 100-step episodes), where the policy is stuck and no longer explores, like the
Type II tasks whose puddle blocks the straight path to the goal (docs/campaign.md).
"""

from __future__ import annotations

import argparse
import re
import statistics
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from analysis.load import finished_summaries, train_records
from analysis.style import DEFAULT_HEAD_INIT, ENVS, METHOD_LABELS, METHODS
from dacorl.files import write_atomic

#: a period's end in train.log: "[2026-12-16 18:24:44,001][dacorl][INFO] - period 1/50: ..."
_PERIOD_LINE = re.compile(r"\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d),\d+\].* period (\d+)/(\d+):")


#: a run at another head init than the default is a row of its own (Fig. 7's runs are DaCoRL's
#: too): its method key is ``dacorl@random``, printed "DaCoRL, head init random"
_AT, _HEAD_INIT_LABEL = "@", ", head init "


@dataclass(frozen=True)
class RunStatus:
    env: str
    method: str  # the method, or method@head_init where the head init is not the default
    seed: int
    R_bar_ave: float
    forgetting: float
    num_contexts: int
    ari: float
    minutes: float | None  # median period x periods; None without a train.log


def run_minutes(log: Path) -> float | None:
    """Median time between consecutive period ends in ``log``, times the number of periods."""
    if not log.is_file():
        return None
    ends, periods, _ = _period_ends(log)
    gaps = [(b - a).total_seconds() for a, b in zip(ends, ends[1:], strict=False)]
    if not gaps:
        return None
    return statistics.median(gaps) * periods / 60


def _period_ends(log: Path) -> tuple[list[datetime], int, int]:
    """The timestamps of the period ends in ``log``, the run's number of periods and the last
    period it finished (a resumed run may log a period twice)."""
    ends, periods, done = [], 0, 0
    for line in log.read_text(errors="replace").splitlines():
        m = _PERIOD_LINE.search(line)
        if m:
            ends.append(datetime.fromisoformat(m.group(1)))
            done, periods = max(done, int(m.group(2))), int(m.group(3))
    return ends, periods, done


@dataclass(frozen=True)
class Unfinished:
    path: str  # relative to the tree
    periods_done: int
    periods: int
    median_period_s: float | None

    @property
    def hours_left(self) -> float | None:
        if self.median_period_s is None:
            return None
        return self.median_period_s * (self.periods - self.periods_done) / 3600


def unfinished_runs(root: Path, protocol: str | None = "paper") -> list[Unfinished]:
    """Run directories under ``root`` that started (:func:`analysis.status.started_runs`) and
    have no ``summary.json`` yet, with how far their ``train.log`` got."""
    from analysis.status import started_runs

    out = []
    for d, cfg in started_runs(root):
        if (d / "summary.json").exists():
            continue
        if protocol and (cfg.get("protocol") or {}).get("name") != protocol:
            continue
        log = d / "train.log"
        ends, periods, done = _period_ends(log) if log.is_file() else ([], 0, 0)
        gaps = [(b - a).total_seconds() for a, b in zip(ends, ends[1:], strict=False)]
        num_tasks = (cfg.get("tasks") or {}).get("num_tasks")
        out.append(
            Unfinished(
                str(d.relative_to(root)),
                done,
                periods or int(num_tasks or 0),
                statistics.median(gaps) if gaps else None,
            )
        )
    return out


def unfinished_markdown(rows: list[Unfinished]) -> str:
    if not rows:
        return ""
    out = [
        "",
        "Not finished (periods from train.log; time left = median period so far x periods left):",
        "",
        "| run | periods done | median period (s) | time left (h) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        med = "–" if r.median_period_s is None else f"{r.median_period_s:.0f}"
        left = "–" if r.hours_left is None else f"{r.hours_left:.1f}"
        out.append(f"| {r.path} | {r.periods_done}/{r.periods} | {med} | {left} |")
    return "\n".join(out) + "\n"


def campaign_runs(root: Path, protocol: str | None = "paper") -> list[RunStatus]:
    rows = []
    for d, s in finished_summaries(root, protocol):
        rows.append(
            RunStatus(
                s["env"],
                _method_key(s["method"], s.get("head_init") or DEFAULT_HEAD_INIT),
                int(s["seed"]),
                float(s["R_bar_ave"]),
                float(s["forgetting"]),
                int(s["num_contexts"]),
                float(s.get("ari", float("nan"))),
                run_minutes(d / "train.log"),
            )
        )
    return rows


#: a row's printed method label -> the method's name (read back by --merge)
_LABEL_METHOD = {label: m for m, label in METHOD_LABELS.items()}


def _method_key(method: str, head_init: str) -> str:
    return method if head_init == DEFAULT_HEAD_INIT else f"{method}{_AT}{head_init}"


def _label(method_key: str) -> str:
    method, _, head_init = method_key.partition(_AT)
    label = METHOD_LABELS.get(method, method)
    return f"{label}{_HEAD_INIT_LABEL}{head_init}" if head_init else label


def _key(label: str) -> str:
    name, _, head_init = label.partition(_HEAD_INIT_LABEL)
    return _method_key(_LABEL_METHOD.get(name, name), head_init or DEFAULT_HEAD_INIT)


def _order(key: tuple[str, str]) -> tuple[int, int, str, str]:
    env, method_key = key
    method = method_key.partition(_AT)[0]  # a head-init row follows its method's
    e = ENVS.index(env) if env in ENVS else len(ENVS)
    m = METHODS.index(method) if method in METHODS else len(METHODS)
    return e, m, env, method_key


#: the per-run table's header (docs/campaign.md's "Status" holds one, which ``--merge`` extends)
HEADER = (
    "| env | method | seeds | R_bar_ave by seed | forgetting by seed | K_T by seed | ARI by "
    "seed | min per run (median period x periods) |"
)

#: (env, method) -> seed -> the row's five values as printed (R_bar_ave, F, K_T, ARI, min)
Cells = dict[tuple[str, str], dict[int, list[str]]]


def _values(r: RunStatus) -> list[str]:
    minutes = "–" if r.minutes is None else f"{r.minutes:.0f}"
    return [
        f"{r.R_bar_ave:.2f}",
        f"{r.forgetting:.2f}",
        str(r.num_contexts),
        f"{r.ari:.2f}",
        minutes,
    ]


def _cells(rows: list[RunStatus]) -> Cells:
    cells: Cells = {}
    for r in rows:
        cells.setdefault((r.env, r.method), {})[r.seed] = _values(r)
    return cells


def _table(cells: Cells) -> list[str]:
    out = [HEADER, "|---|---|---|---|---|---|---|---|"]
    for env, method in sorted(cells, key=_order):
        by = cells[(env, method)]
        seeds = sorted(by)
        cols = [", ".join(by[s][k] for s in seeds) for k in range(5)]
        row = [env, _label(method), ",".join(map(str, seeds)), *cols]
        out.append(f"| {' | '.join(row)} |")
    return out


def campaign_markdown(rows: list[RunStatus]) -> str:
    timed = [r.minutes for r in rows if r.minutes is not None]
    out = _table(_cells(rows))
    out.append("")
    out.append(
        f"{len(rows)} runs; {sum(timed) / 60:.1f} CPU-hours (median period x periods, "
        f"{len(timed)} runs with a train.log)"
    )
    return "\n".join(out) + "\n"


def _parse_table(lines: list[str]) -> Cells:
    cells: Cells = {}
    for line in lines:
        c = [x.strip() for x in line.strip().strip("|").split("|")]
        seeds = c[2].split(",") if len(c) == 8 else []
        cols = [v.split(", ") for v in c[3:]]
        if not seeds or any(len(v) != len(seeds) for v in cols):
            raise ValueError(f"a row of the per-run table does not parse: {line}")
        by = cells.setdefault((c[0], _key(c[1])), {})
        for j, s in enumerate(seeds):
            by[int(s)] = [v[j] for v in cols]
    return cells


def merge_status(doc: str, rows: list[RunStatus]) -> tuple[str, list[str]]:
    """``doc`` with the runs of ``rows`` added to its per-run table (the one under
    :data:`HEADER`), each row's seeds in order, rows in the fixed order; and the runs added
    (``env method seedN``). A run the table holds already must agree with it on R_bar_ave,
    forgetting, K_T and ARI as printed (else ValueError: the table and the runs disagree)."""
    lines = doc.split("\n")
    try:
        start = lines.index(HEADER)
    except ValueError:
        raise ValueError(
            "no per-run table (its header line, as `analysis campaign` prints it)"
        ) from None
    end = start + 2
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    cells = _parse_table(lines[start + 2 : end])
    added = []
    for key, by in _cells(rows).items():
        have = cells.setdefault(key, {})
        for seed, vals in sorted(by.items()):
            if seed not in have:
                have[seed] = vals
                added.append(f"{key[0]} {key[1]} seed{seed}")
            elif have[seed][:4] != vals[:4]:
                raise ValueError(
                    f"{key[0]} {key[1]} seed {seed}: the table has {', '.join(have[seed][:4])}, "
                    f"the run {', '.join(vals[:4])}"
                )
    return "\n".join([*lines[:start], *_table(cells), *lines[end:]]), added


def flat_periods(run_dir: Path, below: float = -90.0, spread: float = 1.0) -> list[int]:
    """Periods (from 0) whose last 100 training returns have mean < ``below`` and std <
    ``spread``: the policy returns the same bad episode over and over."""
    import numpy as np

    by: dict[int, list[float]] = {}
    for r in train_records(run_dir):
        by.setdefault(int(r["period"]), []).append(float(r["train_return"]))
    return [
        p for p, v in sorted(by.items()) if np.mean(v[-100:]) < below and np.std(v[-100:]) < spread
    ]


def flat_markdown(root: Path, protocol: str | None = "paper") -> str:
    out = ["| run | flat periods | their true contexts |", "|---|---|---|"]
    for d, s in finished_summaries(root, protocol):
        flat = flat_periods(d)
        labels = s.get("true_contexts") or []
        ctx = ", ".join(str(labels[p]) for p in flat if p < len(labels))
        out.append(f"| {d.relative_to(root)} | {', '.join(map(str, flat))} | {ctx} |")
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis campaign", description=__doc__)
    ap.add_argument("runs", nargs="?", default="../campaign/out", help="tree of run directories")
    ap.add_argument("--protocol", default="paper", help="only runs of this protocol (paper)")
    ap.add_argument("--flat", action="store_true", help="list each run's flat periods instead")
    ap.add_argument(
        "--merge",
        metavar="DOC",
        help="add the finished runs to DOC's per-run table instead (docs/campaign.md)",
    )
    args = ap.parse_args(argv)
    root = Path(args.runs)
    if not root.is_dir():
        ap.error(f"runs: {root} is not a directory")
    if args.merge:
        doc = Path(args.merge)
        try:
            text, added = merge_status(doc.read_text(), campaign_runs(root, args.protocol))
        except (OSError, ValueError) as e:
            ap.error(f"--merge {doc}: {e}")
        if added:
            write_atomic(doc, text)
        print(f"{doc}: {len(added)} run(s) added" + "".join(f"\n  {a}" for a in added))
    elif args.flat:
        print(flat_markdown(root, args.protocol), end="")
    else:
        print(campaign_markdown(campaign_runs(root, args.protocol)), end="")
        print(unfinished_markdown(unfinished_runs(root, args.protocol)), end="")
    return 0
