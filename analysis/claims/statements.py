"""The paper's statements about its results, quoted, each with the comparisons it stands on
(:func:`statements`, one function per section of the paper), and the distinct comparisons
they name (:func:`comparisons`)."""

from __future__ import annotations

from dataclasses import replace

from analysis.claims.model import (
    DETECTING,
    ENVS,
    FAMILIES,
    FIRST,
    PAPER_K,
    TRUE_K,
    Cmp,
    Statement,
    margins,
)
from analysis.style import BASELINES, MUJOCO, NAVIGATION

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


def statements(pv: dict) -> list[Statement]:
    """Every claim of Sections V-C to V-E and Appendix C about the results, in the paper's
    order. Explanations (why a method does what it does) are not claims about results."""
    d = margins(pv)
    return _navigation(d) + _mujoco(d) + _ablations(d) + _efficiency() + _appendix()


def _navigation(d: dict[str, float]) -> list[Statement]:
    """Section V-D on the navigation tasks (Fig. 3, 4, Table I)."""
    S = []
    S.append(
        Statement(
            "N1",
            "V-D, Fig. 3",
            "it is clear that DaCoRL is significantly "
            "superior to all baselines in terms of the average test return",
            _r_ave(NAVIGATION, RIVALS),
        )
    )
    S.append(
        Statement(
            "N2",
            "V-D, Fig. 3",
            "Naive shows the worst forgetting",
            _diff("table6", NAVIGATION, [(b, "naive") for b in BASELINES if b != "naive"], sign=-1),
        )
    )
    S.append(
        Statement(
            "N3",
            "V-D",
            "CRLUnsup is slightly better than Naive due to the use of EWC technique",
            _r_ave(NAVIGATION, [("crlunsup_ewc", "naive")]),
        )
    )
    S.append(
        Statement(
            "N4",
            "V-D",
            "CDKD and LLIRL perform clearly better than the above two baselines [Naive, CRLUnsup]",
            _r_ave(NAVIGATION, [(a, b) for a in ("cdkd", "llirl") for b in NO_DETECTION]),
        )
    )
    S.append(
        Statement(
            "N5",
            "V-D, Fig. 4",
            "compared with DaCoRL ..., LLIRL ... has a substantially higher degree of forgetting",
            _diff("table6", NAVIGATION, [("llirl", "dacorl")]),
        )
    )
    S.append(
        Statement(
            "N6",
            "V-D, Fig. 3",
            "it is on a par with [Type III] or even "
            "outperforms [Types I and II] its supervised version [DaCoRL (Oracle)]",
            _diff("table1", NAVIGATION[:2], [("dacorl", "oracle")])
            + _diff("table1", NAVIGATION[2:], [("dacorl", "oracle")], margin=d["navigation"]),
        )
    )
    S.append(
        Statement(
            "N7",
            "V-D, Table I",
            "DaCoRL receives significantly larger or comparable average returns than all baselines",
            _r_ave(NAVIGATION, RIVALS, margin=d["navigation"]),
        )
    )
    S.append(
        Statement(
            "N8",
            "V-D, Table I",
            "it also generally features smaller standard "
            "deviations in performance than the baselines",
            tuple(
                Cmp("spread", e, "dacorl", b, -1, kind="ratio")
                for e in NAVIGATION
                for _, b in RIVALS
            ),
        )
    )
    S.append(
        Statement(
            "N9",
            "V-D",
            "the numbers of instantiated contexts are K_T=5, K_T=6, "
            "and K_T=4 for the three types of navigation tasks",
            tuple(Cmp("contexts", e, "dacorl", kind="kvalue") for e in NAVIGATION),
        )
    )
    return S


def _mujoco(d: dict[str, float]) -> list[Statement]:
    """Section V-D on the MuJoCo tasks (Fig. 5, 6, Table II)."""
    S = []
    S.append(
        Statement(
            "M1",
            "V-D, Fig. 5, Table II",
            "DaCoRL consistently exhibits better "
            "... performance than all baseline methods, even in these complex "
            "dynamic environments",
            _r_ave(MUJOCO, RIVALS),
        )
    )
    S.append(
        Statement(
            "M2",
            "V-D, Fig. 5, Table II",
            "[DaCoRL exhibits] more stable performance than all baseline methods",
            tuple(
                Cmp("spread", e, "dacorl", b, -1, kind="ratio") for e in MUJOCO for _, b in RIVALS
            ),
        )
    )
    S.append(
        Statement(
            "M3",
            "V-D",
            "DaCoRL instantiates totally four contexts (K_T=4) for "
            "each dynamic environment, which is consistent with the given contexts "
            "in DaCoRL (Oracle)",
            tuple(Cmp("contexts", e, "dacorl", kind="kvalue") for e in MUJOCO),
        )
    )
    S.append(
        Statement(
            "M4",
            "V-D, Fig. 5",
            "the learning curves of these two methods are "
            "largely coincident in all tasks ... [DaCoRL] can achieve comparable "
            "performance with the case where the task-to-context assignments are "
            "known in advance",
            _diff("table2", MUJOCO, [("dacorl", "oracle")], margin=d["mujoco"]),
        )
    )
    S.append(
        Statement(
            "M5",
            "V-D, Fig. 6",
            "the forgetting features of DaCoRL and LLIRL in "
            "this domain ... once again confirms the efficiency of DaCoRL in "
            "alleviating forgetting",
            _diff("table6", MUJOCO, [("llirl", "dacorl")]),
        )
    )
    return S


def _ablations(d: dict[str, float]) -> list[Statement]:
    """Section V-E 1) and 2): head inits (Fig. 7), K_T (Table III) and alpha (Table VII)."""
    S = []
    S.append(
        Statement(
            "A1",
            "V-E 1), Fig. 7",
            "the initialization by Nearest Head can enable "
            "DaCoRL to attain a better initial policy and more positive forward "
            "transfer to the new task",
            _diff(
                "fig7", NAVIGATION, [("nearest_head", "random_head"), ("nearest_head", "random")]
            ),
        )
    )
    S.append(
        Statement(
            "A2",
            "V-E 1), Fig. 7",
            "compared with Random initialization, Random "
            "Head exhibits obvious positive forward transfer on Type I and Type II "
            "environments",
            _diff("fig7", NAVIGATION[:2], [("random_head", "random")]),
        )
    )
    S.append(
        Statement(
            "A3",
            "V-E 1), Fig. 7",
            "and negative forward transfer on the Type III environment",
            _diff("fig7", NAVIGATION[2:], [("random_head", "random")], sign=-1),
        )
    )
    S.append(
        Statement(
            "A4",
            "V-E 2), Table III",
            "DaCoRL tends to achieve better performance "
            "with more contexts instantiated. Meanwhile, maintaining fewer contexts "
            "means that tasks with large differences may be clustered into the same "
            "context, leading to more interference",
            _diff("table3", NAVIGATION, [(f"K_T {TRUE_K}", f"K_T {k}") for k in range(1, TRUE_K)]),
        )
    )
    S.append(
        Statement(
            "A5",
            "V-E 2), Table III",
            "the performance gains become relatively "
            "minor when the number of contexts exceeds a certain value",
            _diff("table3", NAVIGATION, [("K_T 5-8", f"K_T {TRUE_K}")], margin=d["table3"])
            + _diff(
                "table3", NAVIGATION, [("K_T 5-8", f"K_T {TRUE_K}")], sign=-1, margin=d["table3"]
            ),
        )
    )
    S.append(
        Statement(
            "A6",
            "V-E 2), App. C-A, Table VII",
            "this hyperparameter is relatively "
            "insensitive, and all alpha values within the corresponding continuous "
            "interval can result in the same context instantiation results",
            tuple(
                Cmp("table7", e, f"K_T {k}", kind="alpha")
                for e in NAVIGATION
                for k in sorted({PAPER_K[e], TRUE_K})
            ),
        )
    )
    return S


def _efficiency() -> list[Statement]:
    """Section V-E 3) to 5): initial performance (Table IV), generalization (Table V) and
    sample efficiency (Table VIII)."""
    S = []
    S.append(
        Statement(
            "A7",
            "V-E 3), Table IV",
            "DaCoRL consistently achieves better initial "
            "startup performance in all experimental dynamic environments",
            _diff("table4", ENVS, RIVALS),
        )
    )
    S.append(
        Statement(
            "A8",
            "V-E 4), Table V",
            "DaCoRL features superior generalization "
            "ability in most unseen tasks compared with all baselines, except on "
            "Type III navigation tasks, ... still significantly better than other "
            "three baselines",
            tuple(
                c
                for c in _diff("table5", ENVS, RIVALS)
                if (c.env, c.b) != ("navigation_type3", "cdkd")
            ),
        )
    )
    S.append(
        Statement(
            "A9",
            "V-E 4), Table V",
            "[on Type III] its generalization performance is slightly inferior to CDKD",
            _diff("table5", NAVIGATION[2:], [("dacorl", "cdkd")], sign=-1),
        )
    )
    S.append(
        Statement(
            "A10",
            "V-E 5), App. C-B, Table VIII",
            "the sample size needed for "
            "context detection is extremely modest and trivial [beside policy "
            "learning]",
            tuple(Cmp("table8", e, m, kind="count", rule="share") for e in ENVS for m in DETECTING),
        )
    )
    S.append(
        Statement(
            "A11",
            "V-E 5) ii), Table VIII",
            "the sample efficiency of these three methods [CDKD, LLIRL, DaCoRL] is consistent",
            tuple(
                Cmp("table8", e, "dacorl", b, kind="count", rule="equal")
                for e in ENVS
                for b in ("cdkd", "llirl")
            ),
        )
    )
    S.append(
        Statement(
            "A12",
            "V-E 5) i)",
            "compared with Naive and CRLUnsup, DaCoRL "
            "sacrifices a certain degree of sample efficiency, but achieves great "
            "performance improvement",
            tuple(
                Cmp("table8", e, "dacorl", b, kind="count", rule="more")
                for e in ENVS
                for b in NO_DETECTION
            )
            + _r_ave(ENVS, [("dacorl", b) for b in NO_DETECTION]),
        )
    )
    S.append(
        Statement(
            "A13",
            "V-E 5) ii)",
            "the performance of DaCoRL is also significantly better than that of CDKD and LLIRL",
            _r_ave(ENVS, [("dacorl", "cdkd"), ("dacorl", "llirl")]),
        )
    )
    return S


def _appendix() -> list[Statement]:
    """Appendix C-B and C-C: context detection's worth and forgetting (Table VI)."""
    S = []
    S.append(
        Statement(
            "C1",
            "App. C-B",
            "the performance of the approaches with context "
            "detection module is significantly better than that of the baselines "
            "without this module",
            _r_ave(ENVS, [(a, b) for a in DETECTING for b in NO_DETECTION]),
        )
    )
    S.append(
        Statement(
            "C2",
            "App. C-C 1), Table VI",
            "[Naive] exhibits the greatest degree "
            "of forgetting of the learned knowledge throughout the entire training "
            "process in all tasks",
            _diff("table6", ENVS, [(b, "naive") for b in BASELINES if b != "naive"], sign=-1),
        )
    )
    S.append(
        Statement(
            "C3",
            "App. C-C 2)",
            "depending in the task, the forgetting metric of CRLUnsup varies greatly",
            (),
        )
    )
    S.append(
        Statement(
            "C4",
            "App. C-C 3)",
            "the forgetting of LLIRL is generally lower than "
            "the above two approaches [Naive, CRLUnsup], but it still remains a high "
            "level in all three types of navigation tasks",
            _diff("table6", ENVS, [("llirl", b) for b in NO_DETECTION], sign=-1)
            + _diff("table6", NAVIGATION, [("llirl", "dacorl"), ("llirl", "cdkd")]),
        )
    )
    S.append(
        Statement(
            "C5",
            "App. C-C 4)",
            "[CDKD and DaCoRL's] performance in reducing "
            "forgetting on all tasks is either best or second best",
            _diff(
                "table6",
                ENVS,
                [(a, b) for a in ("dacorl", "cdkd") for b in ("naive", "crlunsup_ewc", "llirl")],
                sign=-1,
            ),
        )
    )
    return S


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
