import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TRAIN = ROOT / "launch" / "train.py"


def train(*overrides: str, check: bool = True, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run launch/train.py in a subprocess (as a user would) and return the completed process."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.run([sys.executable, str(TRAIN), *overrides], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"train.py {' '.join(overrides)} failed:\n{proc.stderr[-3000:]}")
    return proc


@pytest.fixture
def run_train():
    return train
