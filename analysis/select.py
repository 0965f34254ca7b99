"""The blind choice of ``context.sigma`` and ``context.alpha`` (docs/hyperparameters.md):
the detector setting whose partition of the selection sequence's features is most probable
under the detector's own CRP mixture, and its check on other task sequences
(``python -m analysis sigmas``).

The rule itself (the grids, the partition score, :func:`choose_sigma_alpha`) is
:mod:`analysis.select_rule`; which runs feed which table or figure, and the sweep commands that
fill missing cells, are :mod:`analysis.inputs` (:class:`Context`, :func:`rerun_command`); the
CRP detector vectorised over alphas is :mod:`analysis.detector`. All stay importable from here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from analysis.detector import _detect, detector_assignments
from analysis.inputs import _ORDER, Context, _env_order, _fmt, _order, rerun_command
from analysis.select_rule import (
    _LOG_A,
    ALPHA_GRID,
    CHECK_TASKS_SEEDS,
    LEARNING_SEEDS,
    SELECTION_TASKS_SEED,
    SIGMA_GRID,
    BlindChoice,
    _crp_max,
    choose_sigma_alpha,
    crp_log_prior,
    gaussian_log_marginal,
    partition_score,
    profile_log_marginal,
)
from analysis.sigma_report import blind_selection_markdown

__all__ = [
    "ALPHA_GRID",
    "CHECK_TASKS_SEEDS",
    "LEARNING_SEEDS",
    "SELECTION_TASKS_SEED",
    "SIGMA_GRID",
    "BlindChoice",
    "Context",
    "blind_selection",
    "blind_selection_markdown",
    "choose_sigma_alpha",
    "crp_log_prior",
    "detection_check",
    "detector_assignments",
    "gaussian_log_marginal",
    "partition_score",
    "profile_log_marginal",
    "rerun_command",
    "select_and_check",
]
#: private helpers importable from here as before the split
_REEXPORTED = (_ORDER, _detect, _env_order, _fmt, _order, _LOG_A, _crp_max)


class _Labelled(Protocol):
    features: np.ndarray
    labels: np.ndarray


def detection_check(
    sequences: Sequence[_Labelled], sigma: float, alpha: float
) -> tuple[list[int], list[float]]:
    """K_T and ARI against the generating labels per sequence, by ``CRPContextDetector``
    itself (reporting only: never an input of the choice)."""
    from dacorl.context import CRPContextDetector
    from dacorl.metrics import adjusted_rand_index

    ks, aris = [], []
    for sq in sequences:
        det = CRPContextDetector(alpha=alpha, sigma=sigma)
        z = [det.assign(x) for x in sq.features]
        ks.append(det.num_contexts)
        aris.append(float(adjusted_rand_index(list(map(int, sq.labels)), z)))
    return ks, aris


def select_and_check(
    selection: Sequence[_Labelled],
    checks: dict[int, Sequence[_Labelled]],
    sigmas: Sequence[float] = SIGMA_GRID,
    alphas: Sequence[float] = ALPHA_GRID,
) -> dict:
    """Choose (sigma, alpha) on the features of ``selection`` (its labels are not read), then
    report K_T and ARI at the choice on every sequence of ``checks`` (tasks seed -> one
    sequence per learning seed)."""
    ch = choose_sigma_alpha([s.features for s in selection], sigmas, alphas)
    out = {
        "sigma": ch.sigma,
        "alpha": ch.alpha,
        "score": ch.score,
        "on_edge": ch.on_edge,
        "alpha_range": list(ch.alpha_range),
        "fitted_sigma": ch.fitted_sigma,
        "dim": int(np.asarray(selection[0].features).shape[1]),
        "check": {},
    }
    for ts, seqs in checks.items():
        ks, aris = detection_check(seqs, ch.sigma, ch.alpha)
        out["check"][str(ts)] = {
            "K_T": ks,
            "ari": aris,
            "K_T_mean": float(np.mean(ks)),
            "ari_mean": float(np.mean(aris)),
        }
    # the profile: the best alpha per sigma (how sharp the choice is)
    j = ch.scores.argmax(axis=1)
    out["profile"] = [
        {
            "sigma": s,
            "alpha": ch.alphas[jj],
            "score": float(ch.scores[i, jj]),
            "K_T_mean": float(ch.num_contexts[i, jj].mean()),
        }
        for i, (s, jj) in enumerate(zip(ch.sigmas, j, strict=True))
    ]
    return out


def _studies(
    env_defaults: dict, tasks_seed: int, seeds: Sequence[int], cache_dir: Path | None
) -> list[_Labelled]:
    """The detector's features of ``tasks_seed`` per learning seed (DetectionStudy), cached
    under ``cache_dir`` by the detection code and conf digest."""
    import copy

    from analysis.detection import DetectionStudy, code_key

    d = copy.deepcopy(env_defaults)
    d["tasks"]["seed"] = tasks_seed
    out: list[_Labelled] = []
    for s in seeds:
        f = None
        if cache_dir is not None:
            f = Path(cache_dir) / f"features-{d['env']['name']}-t{tasks_seed}-s{s}-{code_key()}.npz"
        cached = _cached_features(f) if f is not None else None
        if cached is not None:
            out.append(cached)
            continue
        st = DetectionStudy(d, s)
        out.append(_Features(st.features, st.labels))
        if f is not None:
            f.parent.mkdir(parents=True, exist_ok=True)
            np.savez(f, features=st.features, labels=st.labels)
    return out


@dataclass(frozen=True)
class _Features:
    features: np.ndarray
    labels: np.ndarray


def _cached_features(f: Path) -> _Features | None:
    """Features cached by :func:`_studies` (plain arrays: nothing is unpickled), or None."""
    try:
        with np.load(f, allow_pickle=False) as z:
            return _Features(z["features"], z["labels"])
    except (OSError, ValueError, KeyError, AttributeError):  # absent, damaged or foreign
        return None


def blind_selection(
    env_defaults: dict[str, dict],
    tasks_seeds: Sequence[int] = CHECK_TASKS_SEEDS,
    seeds: Sequence[int] = LEARNING_SEEDS,
    cache_dir: Path | None = None,
    sigmas: Sequence[float] = SIGMA_GRID,
    alphas: Sequence[float] = ALPHA_GRID,
) -> list[dict]:
    """The rule per env on the selection sequence ``tasks_seeds[0]``, checked on all of them."""
    import time

    rows = []
    for env, d in env_defaults.items():
        t0 = time.perf_counter()
        seqs = {ts: _studies(d, ts, seeds, cache_dir) for ts in tasks_seeds}
        t1 = time.perf_counter()
        row = select_and_check(seqs[tasks_seeds[0]], seqs, sigmas, alphas)
        row.update(
            env=env,
            selection_tasks_seed=tasks_seeds[0],
            seeds=list(seeds),
            current={"sigma": float(d["context"]["sigma"]), "alpha": float(d["context"]["alpha"])},
            seconds={"features": round(t1 - t0, 1), "rule": round(time.perf_counter() - t1, 1)},
        )
        rows.append(row)
    return rows
