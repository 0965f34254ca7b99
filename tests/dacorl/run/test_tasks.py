import numpy as np

from dacorl.envs.navigation import NavigationFamily
from dacorl.tasks import build_task_sequence

KW = dict(
    num_tasks=50,
    cluster_sizes=[12, 12, 12, 14],
    num_unseen=50,
    cluster_std=0.05,
    min_center_distance=0.2,
)


def test_sequence_is_a_pure_function_of_env_and_seed():
    fam = NavigationFamily(3)
    a = build_task_sequence(fam, seed=3, **KW)
    b = build_task_sequence(fam, seed=3, **KW)
    c = build_task_sequence(fam, seed=4, **KW)
    d = build_task_sequence(NavigationFamily(2), seed=3, **KW)
    for x, y in [(a.params, b.params), (a.unseen_params, b.unseen_params), (a.perm, b.perm)]:
        assert np.array_equal(x, y)
    assert not np.allclose(a.params, c.params)
    assert a.params.shape != d.params.shape or not np.allclose(a.params, d.params)


def test_clusters_sizes_order_and_unseen():
    fam = NavigationFamily(1)
    s = build_task_sequence(fam, seed=0, **KW)
    assert s.params.shape == (50, 2) and s.unseen_params.shape == (50, 2)
    assert sorted(np.bincount(s.labels).tolist()) == [12, 12, 12, 14]
    assert not (np.diff(s.labels) == 0).all()  # shuffled, not in blocks
    assert set(s.unseen_labels.tolist()) <= {0, 1, 2, 3}
    # tasks sit near their own centre: nearest centre recovers the label
    for p, lab in [(s.params, s.labels), (s.unseen_params, s.unseen_labels)]:
        d = np.linalg.norm(p[:, None] - s.centres[None], axis=2)
        assert (d.argmin(axis=1) == lab).mean() > 0.95
    assert ((s.params >= -0.5) & (s.params <= 0.5)).all()
    assert sorted(s.perm.tolist()) == list(range(fam.obs_dim))


def test_short_runs_use_a_prefix_of_the_full_sequence():
    fam = NavigationFamily(2)
    full = build_task_sequence(fam, seed=1, **KW)
    short = build_task_sequence(fam, seed=1, **{**KW, "num_tasks": 6})
    assert np.array_equal(short.params, full.params[:6])
    assert np.array_equal(short.perm, full.perm)


def test_no_task_has_puddles_on_the_start():
    for t in (2, 3):
        fam = NavigationFamily(t)
        s = build_task_sequence(fam, seed=0, **KW)
        assert all(fam.is_valid(p) for p in np.concatenate([s.params, s.unseen_params]))
