"""Fixtures of the real-cluster tests (``make test-scale``): the clusters' handles and the
uninterrupted reference runs that interrupted cluster jobs must reproduce."""

from __future__ import annotations

import pytest
from cluster_common import (
    MEDIUM,
    MEDIUM_ITERATIONS,
    finish,
    ray_address,
    slurm_partition,
    start_train,
    summary,
)


@pytest.fixture(scope="session")
def partition() -> str:
    part = slurm_partition()
    if part is None:
        pytest.skip("no test SLURM cluster (make test-scale brings one up)")
    return part


@pytest.fixture(scope="session")
def ray_cluster() -> str:
    address = ray_address()
    if address is None:
        pytest.skip("no test Ray cluster (make test-scale brings one up)")
    return address


@pytest.fixture(scope="session")
def medium_reference(tmp_path_factory) -> dict:
    """The MEDIUM run, uninterrupted, as a plain local run (not a sweep): its summary; its
    ``wall_time_s`` also tells how fast this machine runs (seconds per iteration)."""
    base = tmp_path_factory.mktemp("reference")
    run_dir = base / "medium"
    proc = start_train(*MEDIUM, "seed=0", f"hydra.run.dir={run_dir}", log=base / "medium.out")
    finish(proc, timeout=600)
    result = summary(run_dir)
    assert result["iterations"] == MEDIUM_ITERATIONS and result["resumed_parts"] == 0
    return result
