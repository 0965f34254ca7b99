"""Fixtures shared by the whole suite (helpers without fixtures are in support.py)."""

import pytest
from support import ROOT, TRAIN, smoke_dirs, train  # noqa: F401 - re-exported for old imports


@pytest.fixture
def run_train():
    return train


@pytest.fixture
def one_thread():
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def detection_file(tmp_path_factory):
    """The analysis's detection results (the env defaults, Table VII's intervals), computed
    once for the whole run: about 10 s that every module building tables or figures from a
    fresh cache would otherwise pay again. Under xdist the workers share one directory of this
    run; the first computes under a lock, the others then read its file."""
    import fcntl
    import os

    from analysis.detection import detection_results
    from analysis.style import ENVS

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # this run's, shared by its workers
    d = root / "detection"
    d.mkdir(exist_ok=True)
    with open(root / "detection.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        detection_results(list(ENVS), d)  # a worker after the first finds its file, same key
    (file,) = d.glob("detection-v*.json")
    return file


@pytest.fixture(scope="session")
def warm_cache(detection_file):
    """``warm_cache(dir)``: ``dir`` as a fresh analysis cache holding only the detection
    results (parsed runs, features and the rest are computed there as usual)."""
    import shutil

    def make(d):
        d.mkdir(parents=True, exist_ok=True)
        shutil.copy(detection_file, d / detection_file.name)
        return d

    return make
