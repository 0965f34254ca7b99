"""The blind choice between ``context.features`` options on the locomotion envs
(docs/hyperparameters.md, "Feature scaling on locomotion"): ``python -m analysis features``.

Per env and option: sigma and alpha by the rule of :func:`analysis.select.choose_sigma_alpha`
on the selection sequence; between options, the agreement of the learning seeds' partitions
(:func:`agreement`). Detection alone: each task explored as a DaCoRL run explores it (the
``detection`` stream, one task at a time), no training. K_T and ARI are reported, never used.
"""

from __future__ import annotations

import copy
import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.select import ALPHA_GRID, CHECK_TASKS_SEEDS, LEARNING_SEEDS, SIGMA_GRID
from dacorl.context.standardize import FEATURE_OPTIONS, merge_moments, moments_scale

LOCOMOTION = ("hopper", "halfcheetah", "ant")
#: an option must beat the paper's agreement by more than this to be chosen
MARGIN = 0.05


@dataclass(frozen=True)
class Explored:
    """One task sequence as one learning seed's detector sees it: the Eq. 6 features and each
    task's observation moments (n, mean, centred sum of squares)."""

    features: np.ndarray  # (T, d)
    n: np.ndarray  # (T,)
    mean: np.ndarray  # (T, d)
    m2: np.ndarray  # (T, d)
    labels: np.ndarray  # (T,) generating clusters: the check only

    def scales(self) -> np.ndarray:
        """(T, d): the standardized detector's scale after observing tasks 1..t."""
        acc, out = None, []
        for t in range(len(self.n)):
            acc = merge_moments(acc, (float(self.n[t]), self.mean[t], self.m2[t]))
            out.append(moments_scale(*acc))
        return np.array(out)


def explore_sequence(env_defaults: dict, seed: int, cache: Path | None = None) -> Explored:
    """Replay the runner's exploration of every task (analysis.study.DetectionStudy's calls),
    keeping the moments too; cached as plain arrays."""
    from analysis.detection import code_key

    f = None
    if cache is not None:
        d = env_defaults
        f = Path(cache) / (
            f"explored-{d['env']['name']}-t{d['tasks']['seed']}-s{seed}-"
            f"m{d['context']['feature_episodes']}-{code_key()}.npz"
        )
        try:
            with np.load(f, allow_pickle=False) as z:
                return Explored(*(z[k] for k in ("features", "n", "mean", "m2", "labels")))
        except (OSError, ValueError, KeyError):
            pass
    from dacorl.build import build_setup
    from dacorl.context import explore
    from dacorl.context.replay import detection_rng
    from dacorl.context.standardize import task_moments

    setup = build_setup(env_defaults)
    fam, seq = setup.family, setup.tasks
    rng = detection_rng(seed)
    m = int(env_defaults["context"]["feature_episodes"])
    feats, moms = [], []
    for i in range(seq.num_tasks):
        e = explore(fam, seq.params[i : i + 1], seq.perm, m, rng)
        feats.append(e.features[0])
        moms.append(task_moments(e, 0))
    out = Explored(
        np.array(feats),
        np.array([x[0] for x in moms]),
        np.array([x[1] for x in moms]),
        np.array([x[2] for x in moms]),
        np.asarray(seq.labels),
    )
    if f is not None:
        f.parent.mkdir(parents=True, exist_ok=True)
        np.savez(f, features=out.features, n=out.n, mean=out.mean, m2=out.m2, labels=out.labels)
    return out


def detect(ex: Explored, option: str, sigma: float, alpha: float) -> tuple[np.ndarray, int]:
    """(assignments, K_T) of the run's own detector class (``make_detector``) over ``ex``."""
    from dacorl.context.standardize import make_detector

    det = make_detector(option, alpha, sigma)
    z = []
    for t, x in enumerate(ex.features):
        if option == "standardized":
            det.observe_moments(float(ex.n[t]), ex.mean[t], ex.m2[t])
        z.append(det.assign(x))
    return np.array(z), det.num_contexts


def agreement(partitions: Sequence[np.ndarray]) -> float:
    """Mean over pairs of ARI between partitions of the same tasks; a pair of identical
    trivial partitions (one context, or all singletons) counts 0. Reads no label."""
    from dacorl.metrics import adjusted_rand_index

    def trivial(z: np.ndarray) -> bool:
        return len(np.unique(z)) in (1, len(z))

    vals = [
        0.0
        if trivial(a) and trivial(b) and np.array_equal(a, b)
        else adjusted_rand_index(list(map(int, a)), list(map(int, b)))
        for a, b in itertools.combinations(partitions, 2)
    ]
    return float(np.mean(vals))


def check(seqs: Sequence[Explored], option: str, sigma: float, alpha: float) -> dict:
    """K_T and ARI per learning seed, and the agreement, at one setting (reporting)."""
    from dacorl.metrics import adjusted_rand_index

    out = [detect(ex, option, sigma, alpha) for ex in seqs]
    zs, ks = [z for z, _ in out], [k for _, k in out]
    aris = [
        float(adjusted_rand_index(list(map(int, ex.labels)), list(map(int, z))))
        for ex, z in zip(seqs, zs, strict=True)
    ]
    return {
        "K_T": ks,
        "ari": aris,
        "K_T_mean": float(np.mean(ks)),
        "ari_mean": float(np.mean(aris)),
        "agreement": agreement(zs),
    }


def choose_option(rows: Sequence[dict], selection: str) -> str:
    """The rule between options: the highest agreement on the selection sequence, the
    paper's ``mean`` unless another beats it by more than :data:`MARGIN`."""
    a = {r["option"]: r["check"][selection]["agreement"] for r in rows}
    best = max(a, key=lambda o: (a[o], o == FEATURE_OPTIONS[0]))
    return best if a[best] > a[FEATURE_OPTIONS[0]] + MARGIN else FEATURE_OPTIONS[0]


def env_study(
    env_defaults: dict,
    options: Sequence[str] = FEATURE_OPTIONS,
    tasks_seeds: Sequence[int] = CHECK_TASKS_SEEDS,
    seeds: Sequence[int] = LEARNING_SEEDS,
    cache: Path | None = None,
    sigmas: Sequence[float] = SIGMA_GRID,
    alphas: Sequence[float] = ALPHA_GRID,
) -> dict:
    """Every option of one env: its (sigma, alpha) by the rule on ``tasks_seeds[0]`` (no
    label read), then the check on every sequence; and the rule's choice between options."""
    from analysis.select import choose_sigma_alpha

    t0 = time.perf_counter()
    seqs = {}
    for ts in tasks_seeds:
        d = copy.deepcopy(env_defaults)
        d["tasks"]["seed"] = ts
        seqs[ts] = [explore_sequence(d, s, cache) for s in seeds]
    t1 = time.perf_counter()
    rows = []
    for opt in options:
        sel = seqs[tasks_seeds[0]]
        scales = [ex.scales() for ex in sel] if opt == "standardized" else None
        ch = choose_sigma_alpha([ex.features for ex in sel], sigmas, alphas, scales)
        rows.append(
            {
                "option": opt,
                "sigma": ch.sigma,
                "alpha": ch.alpha,
                "score": ch.score,
                "fitted_sigma": ch.fitted_sigma,
                "on_edge": ch.on_edge,
                "alpha_range": list(ch.alpha_range),
                "check": {str(ts): check(seqs[ts], opt, ch.sigma, ch.alpha) for ts in tasks_seeds},
            }
        )
    return {
        "env": env_defaults["env"]["name"],
        "dim": int(seqs[tasks_seeds[0]][0].features.shape[1]),
        "selection_tasks_seed": tasks_seeds[0],
        "seeds": list(seeds),
        "options": rows,
        "choice": choose_option(rows, str(tasks_seeds[0])),
        "seconds": {"explore": round(t1 - t0, 1), "rule": round(time.perf_counter() - t1, 1)},
    }


def study_markdown(studies: Sequence[dict]) -> str:
    """The per-env table of docs/hyperparameters.md ("Feature scaling on locomotion")."""
    if not studies:
        return ""
    ts = list(studies[0]["options"][0]["check"])
    head = " | ".join(f"K_T / ARI / A (tasks.seed {t})" for t in ts)
    lines = [
        f'Per option sigma and alpha by the rule of "sigma and alpha" on tasks.seed='
        f"{studies[0]['selection_tasks_seed']} (features only); A: the agreement of the "
        "learning seeds' partitions (mean pairwise ARI, no label read), on which the "
        "option is chosen; K_T and ARI (against the generating labels): means over "
        f"learning seeds {', '.join(map(str, studies[0]['seeds']))}, reported, never "
        "used. Detection alone, no training. Written by `python -m analysis features`.",
        "",
        f"| env | dim | option | sigma | alpha | {head} | chosen |",
        "|:--|--:|:--|--:|--:|" + "--:|" * len(ts) + ":-:|",
    ]
    for st in studies:
        for r in st["options"]:
            cells = " | ".join(
                f"{r['check'][t]['K_T_mean']:.1f} / {r['check'][t]['ari_mean']:.2f}"
                f" / {r['check'][t]['agreement']:.2f}"
                for t in ts
            )
            edge = f" (edge: {', '.join(r['on_edge'])})" if r["on_edge"] else ""
            mark = "**yes**" if st["choice"] == r["option"] else ""
            lines.append(
                f"| {st['env']} | {st['dim']} | `{r['option']}` | {r['sigma']:.3g} | "
                f"{r['alpha']:.3g}{edge} | {cells} | {mark} |"
            )
    lines += ["", "K_T per learning seed:", ""]
    for st in studies:
        for r in st["options"]:
            per = "; ".join(
                f"tasks.seed {t}: {', '.join(map(str, r['check'][t]['K_T']))}" for t in ts
            )
            lines.append(f"- {st['env']} `{r['option']}`: {per}")
    secs = ", ".join(
        f"{st['env']} {st['seconds']['explore']:.0f} s exploring + "
        f"{st['seconds']['rule']:.0f} s rule"
        for st in studies
    )
    return "\n".join(lines) + f"\n\n({secs})\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m analysis features [--envs ...] [--out DIR] [--cache DIR]``."""
    import argparse
    import json

    from analysis.detection import compose_env_defaults
    from analysis.results import PUBLISHED

    ap = argparse.ArgumentParser(prog="python -m analysis features", description=__doc__)
    ap.add_argument("--envs", nargs="+", default=list(LOCOMOTION), choices=LOCOMOTION)
    ap.add_argument(
        "--tasks-seeds",
        nargs="+",
        type=int,
        default=list(CHECK_TASKS_SEEDS),
        help="the first is the selection sequence (default 1 0 2)",
    )
    ap.add_argument(
        "--out",
        default=str(PUBLISHED),
        help="where feature_options.{md,json} go (default analysis/results)",
    )
    ap.add_argument("--cache", default=None, help="explorations cache (default <out>/.cache)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache = Path(args.cache or out / ".cache")
    studies = []
    for env, d in compose_env_defaults(args.envs).items():
        studies.append(env_study(d, tasks_seeds=args.tasks_seeds, cache=cache))
        print(f"{env}: chosen {studies[-1]['choice']} ({studies[-1]['seconds']})", flush=True)
    (out / "feature_options.json").write_text(json.dumps(studies, indent=1) + "\n")
    md = "# Choosing context.features blind (locomotion)\n\n" + study_markdown(studies)
    (out / "feature_options.md").write_text(md)
    print(md)
    return 0
