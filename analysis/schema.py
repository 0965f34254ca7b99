"""What a finished run's summary holds: the keys ``dacorl/summary.py`` writes, with their types.

A summary that misses one of them or holds another type (a string for a number, a list for the
whole summary) is not a finished run's: the analysis lists the run as broken, with the reason,
and leaves it out (:class:`analysis.record.BrokenRun`). Method-specific keys
(``Method.summary_extra``) may be added freely. A test checks that these keys are exactly those
``build_summary`` writes.
"""

from __future__ import annotations

STR, INT, NUMBER, OBJECT = "a string", "an integer", "a number", "an object"
INTS, NUMBERS, MATRIX = "a list of integers", "a list of numbers", "a list of lists of numbers"

#: every key of ``dacorl.summary.build_summary`` and its JSON type
SUMMARY_KEYS: dict[str, str] = {
    "env": STR,
    "method": STR,
    "seed": INT,
    "tasks_seed": INT,
    "protocol": STR,
    "algo": STR,
    "head_init": STR,
    "alpha": NUMBER,
    "sigma": NUMBER,
    "assumes": OBJECT,
    "R_bar_ave": NUMBER,
    "R_ave": NUMBERS,
    "eval_iterations": INTS,
    "transfer_matrix": MATRIX,
    "forgetting": NUMBER,
    "initial_performance": NUMBER,
    "generalization": NUMBER,
    "num_contexts": INT,
    "context_assignments": INTS,
    "true_contexts": INTS,
    "ari": NUMBER,
    "episodes": OBJECT,
    "env_steps": INT,
    "iterations": INT,
    "wall_time_s": NUMBER,
    "resumed_parts": INT,
    "git": OBJECT,
    "versions": OBJECT,
}
#: the episode counts of ``episodes`` (dacorl.run_state); the analysis reads every one
EPISODE_KEYS: tuple[str, ...] = (
    "context_detection",
    "policy_learning",
    "evaluation",
    "test_selection",
)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is(kind: str, v) -> bool:
    if kind == STR:
        return isinstance(v, str)
    if kind == INT:
        return _is_int(v)
    if kind == NUMBER:
        return _is_number(v)
    if kind == OBJECT:
        return isinstance(v, dict)
    if kind == INTS:
        return isinstance(v, list) and all(map(_is_int, v))
    if kind == NUMBERS:
        return isinstance(v, list) and all(map(_is_number, v))
    if kind == MATRIX:
        return isinstance(v, list) and all(_is(NUMBERS, row) for row in v)
    raise ValueError(f"unknown kind {kind!r}")


def _json_type(v) -> str:
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "a list",
        dict: "an object",
        type(None): "null",
    }.get(type(v), type(v).__name__)


def summary_problem(summary) -> str | None:
    """Why ``summary`` is not a finished run's summary, or None when it is."""
    if not isinstance(summary, dict):
        return f"the summary is {_json_type(summary)}, not an object"
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        return "the summary lacks " + ", ".join(map(repr, missing[:5])) + more
    for key, kind in SUMMARY_KEYS.items():
        if not _is(kind, summary[key]):
            return f"summary key {key!r} is {_json_type(summary[key])}, not {kind}"
    ep = summary["episodes"]
    for key in EPISODE_KEYS:
        if not _is_number(ep.get(key)):
            return f"summary key 'episodes' lacks the number {key!r}"
    if not summary["true_contexts"]:
        return "summary key 'true_contexts' is empty (a run has at least one task)"
    return None
