"""Where CRL-Unsup's shift detector fires: ``python -m analysis shifts [DIR] [--protocol P]``.

Each consolidation (``summary.json``: ``consolidated_batches``) has an *onset*, the batch after
the consolidated one (docs/crlunsup.md, "Before the drop began"). An onset that is the first
batch of a period falls on a task change: between two generating clusters or within one (the
labels are read for this report only, never by the method); any other onset is mid-period, a
drop of REINFORCE's or PPO's own return with no task change. Counted beside the sequence's real
between-cluster switches: the detector's recall and its false alarms, per run.

``--replay T`` (a tree of run directories) replays the detector at threshold T, offline, on
each run's logged batch mean returns (``/train`` ``train_return``, the value the method pushes)
instead of reading its recorded consolidations: what another threshold would have detected on
the same return stream. On a CRL-Unsup run at its own threshold the replay gives back exactly
its recorded consolidations (a test checks it); on a Naive run it is what CRL-Unsup with
lambda_ewc = 0 (training exactly Naive's) would detect.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

from analysis.load import finished_summaries, train_records
from analysis.results_read import is_results_dir, load_summaries


@dataclass(frozen=True)
class Shifts:
    path: str
    env: str
    protocol: str
    seed: int
    tasks_seed: int
    consolidations: int
    between: int  # onset at the first batch of a task from another cluster
    within: int  # onset at the first batch of a task from the same cluster
    mid_period: int  # onset anywhere else
    real_between: int  # task changes of the sequence that change the cluster
    R_bar_ave: float


def classify(path: str, summary: dict) -> Shifts | None:
    """The shift detections of one finished CRL-Unsup run, or None for another method."""
    batches = summary.get("consolidated_batches")
    labels = summary.get("true_contexts")
    if batches is None or not labels:
        return None
    per_task = int(summary["iterations"]) // len(labels)
    between = within = mid = 0
    for b in batches:
        # batches count updates from 1, so the onset (batch b + 1) is global iteration b
        period, at = divmod(int(b), per_task)
        if at != 0 or period == 0 or period >= len(labels):
            mid += 1
        elif labels[period] != labels[period - 1]:
            between += 1
        else:
            within += 1
    real = sum(a != b for a, b in zip(labels[1:], labels[:-1], strict=True))
    return Shifts(
        path,
        summary["env"],
        summary.get("protocol", "?"),
        int(summary["seed"]),
        int(summary["tasks_seed"]),
        len(batches),
        between,
        within,
        mid,
        real,
        float(summary["R_bar_ave"]),
    )


def replay(
    returns, threshold: float, long_window: int = 50, short_window: int = 6, cooldown: int = 50
) -> list[int]:
    """The consolidated batches (counted from 1, as ``summary.json`` records them) of the
    detector run at ``threshold`` on the batch mean returns of updates 1, 2, ..."""
    from dacorl.methods.crlunsup import RewardShiftDetector

    d = RewardShiftDetector(long_window, short_window, threshold, cooldown)
    out = []
    for update, r in enumerate(returns, start=1):
        if d.push(float(r)):
            out.append(update - d.onset - 1)
    return out


def train_returns(run_dir: Path) -> list[float]:
    """A run's batch mean training return at every update, in order (resumed parts joined)."""
    return [r["train_return"] for r in train_records(run_dir)]


def replayed_table(root: Path, threshold: float, protocol: str | None = None) -> list[Shifts]:
    """Per finished run under ``root`` (any method), its detections replayed at ``threshold``."""
    rows = []
    for d, s in finished_summaries(root, protocol):
        crl = s.get("crlunsup") or {}
        kw = {k: int(crl[k]) for k in ("long_window", "short_window", "cooldown") if k in crl}
        batches = replay(train_returns(d), threshold, **kw)
        r = classify(os.path.relpath(d, root), {**s, "consolidated_batches": batches})
        if r is not None:
            rows.append(r)
    return _sorted(rows)


def _summaries(root: Path) -> dict[str, dict]:
    """path -> summary of every finished run under ``root`` (a results directory or a tree of
    runs; summaries are JSON, nothing is executed)."""
    if is_results_dir(root):
        return load_summaries(root)
    return {os.path.relpath(d, root): s for d, s in finished_summaries(root)}


def shifts_table(root: Path, protocol: str | None = None) -> list[Shifts]:
    rows = [classify(p, s) for p, s in _summaries(root).items()]
    return _sorted(
        [r for r in rows if r is not None and (protocol is None or r.protocol == protocol)]
    )


def _sorted(rows: list[Shifts]) -> list[Shifts]:
    return sorted(rows, key=lambda r: (r.protocol, r.env, r.tasks_seed, r.seed, r.path))


def shifts_markdown(rows: list[Shifts], replayed: bool = False) -> str:
    head = (
        "| env | protocol | tasks.seed | seed | "
        + ("run | detections (replayed) " if replayed else "consolidations ")
        + "| onset at a between-cluster "
        "switch | within-cluster switch | mid-period | real between-cluster switches | "
        "R_bar_ave |\n|---|---|---|---|---|---|---|---|---|---|"
        + ("---|" if replayed else "")
        + "\n"
    )
    return head + "".join(
        f"| {r.env} | {r.protocol} | {r.tasks_seed} | {r.seed} | "
        + (f"{r.path} | " if replayed else "")
        + f"{r.consolidations} | "
        f"{r.between} | {r.within} | {r.mid_period} | {r.real_between} | {r.R_bar_ave:.2f} |\n"
        for r in rows
    )


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis shifts", description=__doc__)
    ap.add_argument("runs", nargs="?", default="analysis/results", help="results dir or run tree")
    ap.add_argument("--protocol", default=None, help="only runs of this protocol")
    ap.add_argument(
        "--replay",
        type=float,
        default=None,
        metavar="T",
        help="replay the detector at threshold T on each run's logged returns (a run tree)",
    )
    args = ap.parse_args(argv)
    root = Path(args.runs)
    if not root.is_dir():
        ap.error(f"runs: {root} is not a directory")
    if args.replay is not None and is_results_dir(root):
        ap.error("--replay: needs a tree of run directories (their metrics.mcap), not results")
    if args.replay is None:
        rows = shifts_table(root, args.protocol)
    else:
        rows = replayed_table(root, args.replay, args.protocol)
    print(shifts_markdown(rows, replayed=args.replay is not None), end="")
    if not rows:
        print(f"(no finished CRL-Unsup run under {root})")
    return 0
