"""Continual-learning methods as compositions of pieces (``dacorl.registry`` lists them).

``make_method`` (in :mod:`dacorl.methods.build`) is imported lazily: the config checks import
``dacorl.methods.schemas`` and must not load torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dacorl.methods.base import Method
    from dacorl.methods.build import make_method


def __getattr__(name: str):
    if name == "make_method":
        from dacorl.methods.build import make_method

        return make_method
    if name == "Method":
        from dacorl.methods.base import Method

        return Method
    raise AttributeError(f"module 'dacorl.methods' has no attribute {name!r}")


__all__ = ["Method", "make_method"]
