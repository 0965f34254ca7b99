"""The paper's statements of Section V-E (ablations, initial performance, generalization,
sample efficiency: Fig. 7, Tables III-V, VII, VIII) and Appendix C (context detection's
worth, forgetting: Table VI), quoted, each with the comparisons it stands on."""

from __future__ import annotations

from analysis.claims.model import DETECTING, ENVS, PAPER_K, TRUE_K, Cmp, Statement
from analysis.claims.statements_cmps import NO_DETECTION, RIVALS, _diff, _r_ave
from analysis.style import BASELINES, NAVIGATION


def _ablations(d: dict[str, float]) -> list[Statement]:
    """Section V-E 1) and 2): head inits (Fig. 7), K_T (Table III) and alpha (Table VII)."""
    return _head_inits() + _contexts(d)


def _head_inits() -> list[Statement]:
    """A1-A3: the head initialisations of Fig. 7."""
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
    return S


def _contexts(d: dict[str, float]) -> list[Statement]:
    """A4-A6: the number of contexts (Table III) and the alpha ranges (Table VII)."""
    S = []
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
    return _transfer() + _sample_efficiency()


def _transfer() -> list[Statement]:
    """A7-A9: initial performance (Table IV) and generalization (Table V)."""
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
    return S


def _sample_efficiency() -> list[Statement]:
    """A10-A13: the samples context detection takes (Table VIII)."""
    S = []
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
