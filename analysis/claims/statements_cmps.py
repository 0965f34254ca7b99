"""The comparison sets the paper's statements stand on (:mod:`analysis.claims.statements`):
DaCoRL against each rival, and the difference comparisons of one family per env."""

from __future__ import annotations

from analysis.claims.model import Cmp
from analysis.style import BASELINES, NAVIGATION

RIVALS = [("dacorl", b) for b in BASELINES if b != "dacorl"]
NO_DETECTION = ("naive", "crlunsup_ewc")


def _diff(fam, envs, pairs, sign=1, margin=0.0) -> tuple[Cmp, ...]:
    return tuple(Cmp(fam, e, a, b, sign, margin) for e in envs for a, b in pairs)


def _fam_r(envs) -> str:  # R_bar_ave family of an env
    return "table1" if envs[0] in NAVIGATION else "table2"


def _r_ave(envs, pairs, sign=1, margin=0.0) -> tuple[Cmp, ...]:
    out = ()
    for e in envs:
        out += _diff(_fam_r([e]), [e], pairs, sign, margin)
    return out
