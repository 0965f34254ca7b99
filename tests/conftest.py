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
