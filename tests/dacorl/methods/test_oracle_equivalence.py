"""The Oracle is DaCoRL told the labels, and nothing else: where DaCoRL's detector recovers the
generating partition, the two runs are the same run, bit for bit (the campaign's Type I
seed 1 shows it at the paper's protocol: docs/campaign.md)."""

from __future__ import annotations

from golden_runs import compose

from dacorl.runner import run


def _run(tmp_path, method: str, tasks: int) -> dict:
    cfg = compose(("env=navigation_type1", f"method={method}", f"tasks.num_tasks={tasks}"))
    return run(cfg, tmp_path / f"{method}-{tasks}")


def test_dacorl_with_the_true_partition_is_the_oracle_bit_for_bit(tmp_path):
    # the first three tasks of the smoke sequence come from three clusters, and the detector
    # opens a context for each (assignments [0, 1, 2], labels [0, 1, 3])
    d, o = _run(tmp_path, "dacorl", 3), _run(tmp_path, "oracle", 3)
    assert d["context_assignments"] == o["context_assignments"] == [0, 1, 2]
    assert d["true_contexts"] == [0, 1, 3]  # the Oracle numbers labels by first appearance
    assert d["R_ave"] == o["R_ave"] and d["transfer_matrix"] == o["transfer_matrix"]
    assert d["forgetting"] == o["forgetting"]


def test_where_the_partitions_differ_so_do_the_runs(tmp_path):
    # six tasks: the detector splits a cluster the Oracle keeps whole (golden summaries)
    d, o = _run(tmp_path, "dacorl", 6), _run(tmp_path, "oracle", 6)
    assert d["context_assignments"] != o["context_assignments"]
    assert d["R_ave"] != o["R_ave"]
