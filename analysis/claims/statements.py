"""The paper's statements about its results, quoted, each with the comparisons it stands on
(:func:`statements`, one function per section of the paper), and the distinct comparisons
they name (:func:`comparisons`)."""

from __future__ import annotations

from dataclasses import replace

from analysis.claims.model import FAMILIES, FIRST, Cmp, Statement, margins
from analysis.claims.statements_vd import _mujoco, _navigation
from analysis.claims.statements_ve import _ablations, _appendix, _efficiency


def statements(pv: dict) -> list[Statement]:
    """Every claim of Sections V-C to V-E and Appendix C about the results, in the paper's
    order. Explanations (why a method does what it does) are not claims about results."""
    d = margins(pv)
    return _navigation(d) + _mujoco(d) + _ablations(d) + _efficiency() + _appendix()


def _canon(c: Cmp) -> Cmp:
    """One comparison, however a statement phrases it: "F(b) > F(a)" is "F(a) < F(b)"."""
    if c.kind == "diff" and c.margin == 0 and c.family not in ("fig7", "table3"):
        # order the pair (DaCoRL first, Naive last), flipping the claimed sign with it
        order = list(FIRST)
        if c.a in order and c.b in order and order.index(c.a) > order.index(c.b):
            return replace(c, a=c.b, b=c.a, sign=-c.sign)
    return c


def comparisons(sts: list[Statement]) -> tuple[list[Cmp], dict[Cmp, list[str]]]:
    """The distinct comparisons of ``sts`` (in first-use order) and the statements citing each.
    A pair claimed both ways (a > b and b > a) stays two comparisons: the paper said both."""
    cited: dict[Cmp, list[str]] = {}
    for s in sts:
        for c in s.cmps:
            cited.setdefault(_canon(c), [])
            if s.sid not in cited[_canon(c)]:
                cited[_canon(c)].append(s.sid)
    fams = list(FAMILIES)
    first = {c: i for i, c in enumerate(cited)}
    return sorted(cited, key=lambda c: (fams.index(c.family), first[c])), cited
