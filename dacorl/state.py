"""Run state as plain data: what a checkpoint holds, loadable with ``weights_only=True``.

A checkpoint must never hold a pickled object: loading one would run whatever code its
writer chose, and it would tie every interrupted run to today's class layout. So each
stateful piece says what it is made of in plain values (numbers, strings, lists, dicts,
tuples, tensors) with ``state_dict()``, and a freshly built piece (from the run's config)
takes them back with ``load_state_dict()``. :func:`to_plain` and :func:`from_plain` carry the
few non-tensor containers the pieces use (numpy arrays, deques, generator states) through a
tagged dict.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

STATE_FORMAT = "dacorl-run-state"
STATE_VERSION = 2  # 1: pickled live objects (refused: not safe to load)
_TAG = "__plain__"


def to_plain(x):
    """``x`` as plain data: tensors, numbers, strings, None, and lists/tuples/dicts of them."""
    if x is None or isinstance(x, bool | int | float | str | torch.Tensor):
        return x
    if isinstance(x, np.ndarray):
        return {_TAG: "ndarray", "data": torch.from_numpy(np.array(x, copy=True))}
    if isinstance(x, np.generic):
        return {_TAG: "npscalar", "dtype": x.dtype.str, "value": x.item()}
    if isinstance(x, deque):
        return {_TAG: "deque", "maxlen": x.maxlen, "items": [to_plain(v) for v in x]}
    if isinstance(x, np.random.Generator):
        return {_TAG: "generator", "state": x.bit_generator.state}
    if isinstance(x, list):
        return [to_plain(v) for v in x]
    if isinstance(x, tuple):
        return tuple(to_plain(v) for v in x)
    if isinstance(x, dict):
        return {k: to_plain(v) for k, v in x.items()}
    raise TypeError(f"not plain state: {type(x).__name__} (give its class a state_dict)")


def from_plain(x):
    """Inverse of :func:`to_plain`."""
    if isinstance(x, dict):
        tag = x.get(_TAG)
        if tag == "ndarray":
            return x["data"].numpy().copy()
        if tag == "npscalar":
            return np.dtype(x["dtype"]).type(x["value"])
        if tag == "deque":
            return deque((from_plain(v) for v in x["items"]), maxlen=x["maxlen"])
        if tag == "generator":
            return generator_from(x["state"])
        return {k: from_plain(v) for k, v in x.items()}
    if isinstance(x, list):
        return [from_plain(v) for v in x]
    if isinstance(x, tuple):
        return tuple(from_plain(v) for v in x)
    return x


def generator_from(state: dict) -> np.random.Generator:
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"unknown bit generator {state.get('bit_generator')!r}")
    g = np.random.Generator(np.random.PCG64())
    g.bit_generator.state = state
    return g


def set_generator(g: np.random.Generator, plain: dict) -> None:
    """Restore a generator in place: pieces that share it keep sharing it."""
    g.bit_generator.state = plain["state"]


def plain_vars(obj, skip: tuple[str, ...] = ()) -> dict:
    """The attributes of a leaf object whose attributes are all plain (context models)."""
    return {k: to_plain(v) for k, v in vars(obj).items() if k not in skip}


def load_vars(obj, state: dict) -> None:
    for k, v in state.items():
        setattr(obj, k, from_plain(v))
