"""The three baselines of SPEC 4: CRL-Unsup + EWC, CDKD and LLIRL."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from support import smoke_dirs

from dacorl.methods.cdkd import SequentialKMeans
from dacorl.tracking import read_mcap

ROOT = Path(__file__).resolve().parents[3]


# ---- CDKD ------------------------------------------------------------------------------------
def test_sequential_kmeans_on_a_hand_made_stream():
    km = SequentialKMeans(2)
    stream = [[0.0, 0.0], [10.0, 0.0], [1.0, 0.0], [9.0, 2.0], [2.0, 0.0], [4.0, 0.0]]
    z = [km.assign(np.array(x)) for x in stream]
    # seeds 0, 1; then nearest: (1,0)->0, (9,2)->1, (2,0)->0, (4,0)->0 (centre 1 at (9.5,1))
    assert z == [0, 1, 0, 1, 0, 0]
    # centre 0: running mean of (0,0), (1,0), (2,0), (4,0) = (1.75, 0); centre 1: of its two
    np.testing.assert_allclose(km.centroids, [[1.75, 0.0], [9.5, 1.0]])
    np.testing.assert_allclose(km.counts, [4, 2])
    assert km.num_contexts == 2 and km.infer(np.array([8.0, 0.0])) == 1


# ---- smoke runs through the runner ----------------------------------------------------------
SMOKES = {
    "cdkd": ["method=cdkd"],
}


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """All smoke runs at once (they are independent): {name: run directory}."""
    return smoke_dirs(tmp_path_factory.mktemp("smoke"), SMOKES)


SUMMARY_KEYS = {
    "R_bar_ave",
    "R_ave",
    "transfer_matrix",
    "forgetting",
    "initial_performance",
    "generalization",
    "num_contexts",
    "context_assignments",
    "ari",
    "episodes",
    "assumes",
}


def _load(out: Path):
    summary = json.loads((out / "summary.json").read_text())
    topics, _ = read_mcap(out / "metrics.mcap")
    assert SUMMARY_KEYS <= summary.keys()
    assert np.isfinite(summary["R_bar_ave"])
    assert topics["/summary"][0]["R_bar_ave"] == summary["R_bar_ave"]
    return summary, topics


def _dacorl_contexts(run_dir: Path) -> int:
    """K_T of DaCoRL's detector replayed on the run's own sequence, seed and settings."""
    import yaml

    from dacorl.context.replay import detect, run_features
    from dacorl.envs import make_family
    from dacorl.tasks import sequence_from_config

    cfg = OmegaConf.create(yaml.safe_load((run_dir / ".hydra" / "config.yaml").read_text()))
    fam = make_family(cfg.env)
    seq = sequence_from_config(fam, cfg.tasks)
    feats = run_features(fam, seq.params, seq.perm, cfg.context.feature_episodes, cfg.seed)
    return detect(feats, cfg.context.alpha, cfg.context.sigma).num_contexts


def test_smoke_cdkd(smoke_runs):
    s, topics = _load(smoke_runs["cdkd"])
    assert s["assumes"] == {"task_labels": False, "num_contexts": True}
    # K = the contexts DaCoRL's detector forms on this sequence, seed and settings
    k = _dacorl_contexts(smoke_runs["cdkd"])
    assert s["cdkd"] == {**s["cdkd"], "K": k, "K_source": "auto"} and s["num_contexts"] == k
    first = min(k, len(s["context_assignments"]))
    assert s["context_assignments"][:first] == list(range(first))  # the first K seed centres
    assert all(0 <= z < k for z in s["context_assignments"])
    assert any("loss_distill" in r for r in topics["/train"])
