"""The rliable library (Agarwal et al., NeurIPS 2021) as :mod:`analysis.aggregate` uses it:
its import (:func:`rliable`), the bootstrap's settings, numpy's global generator seeded per call
(:func:`_seeded`), and fast equivalents of three rliable functions that the bootstrap calls
once per resample (:func:`poi`, :func:`iqm`, :func:`score_distribution`): the same numbers bit
for bit, without a Python or scipy call per resample and threshold (tests check them against
rliable's)."""

from __future__ import annotations

import contextlib
import importlib.util
import sys
import types

import numpy as np

REPS = 2_000  # bootstrap resamples (rliable's default for profiles)
SEED = 0  # numpy's global generator, which rliable draws from, is seeded with it per call
LEVEL = 0.95


def rliable():
    """(rliable.library, rliable.metrics). rliable 1.2 pins arch < 8, whose package
    ``__init__`` imports arch's univariate models, which fail to import with pandas >= 3
    (``pandas.util._decorators.deprecate_kwarg`` changed). rliable uses only
    ``arch.bootstrap``: when the plain import fails that way, ``arch`` is loaded as a bare
    namespace so that ``arch.bootstrap`` imports without the models."""
    try:
        from rliable import library, metrics
    except TypeError:
        for k in [k for k in sys.modules if k.split(".")[0] in ("arch", "rliable")]:
            del sys.modules[k]
        spec = importlib.util.find_spec("arch")
        bare = types.ModuleType("arch")
        bare.__path__ = list(spec.submodule_search_locations)
        bare.__spec__, bare.__file__ = spec, spec.origin
        sys.modules["arch"] = bare
        from rliable import library, metrics
    return library, metrics


@contextlib.contextmanager
def _seeded(seed: int = SEED):
    """rliable's bootstrap draws from numpy's global generator: seed it, then put it back."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def poi(x: np.ndarray, y: np.ndarray) -> float:
    """rliable.metrics.probability_of_improvement (the Mann-Whitney U over runs, per env,
    averaged over envs) without a scipy call per env: the same numbers, fast enough to
    bootstrap (a test checks it against rliable's)."""
    gt = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    eq = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(gt + 0.5 * eq))


def iqm(scores: np.ndarray) -> float:
    """rliable.metrics.aggregate_iqm (scipy's 25% trim_mean over every run and env) as scipy
    computes it, the same partition and the same mean, without scipy's per-call array-API
    wrapper, which was most of the aggregate bootstrap's time."""
    a = np.ravel(np.asarray(scores, dtype=float))
    low = int(0.25 * a.size)
    high = a.size - low
    return float(np.mean(np.partition(a, (low, high - 1))[low:high]))


def score_distribution(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """rliable's score distribution: at each tau, the fraction of all runs' scores above it.
    rliable evaluates it with np.vectorize, one Python call per tau per resample (1.6 million
    calls for the profile figure); this compares every score with every tau at once. Each
    fraction is a count over the same n, so the floats are the same."""
    s = np.ravel(np.asarray(scores))[:, None]
    return (s > np.asarray(taus)[None, :]).mean(axis=0)
