"""The rliable library (Agarwal et al., NeurIPS 2021) as :mod:`analysis.aggregate` uses it:
its import (:func:`rliable`), the bootstrap's settings, numpy's global generator seeded per call
(:func:`_seeded`), and a fast probability of improvement (:func:`poi`)."""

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
