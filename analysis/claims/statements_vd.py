"""The paper's statements of Section V-D (the navigation and MuJoCo comparisons: Figs. 3-6,
Tables I and II), quoted, each with the comparisons it stands on."""

from __future__ import annotations

from analysis.claims.model import Cmp, Statement
from analysis.claims.statements_cmps import NO_DETECTION, RIVALS, _diff, _r_ave
from analysis.style import BASELINES, MUJOCO, NAVIGATION


def _navigation(d: dict[str, float]) -> list[Statement]:
    """Section V-D on the navigation tasks (Fig. 3, 4, Table I)."""
    return _navigation_curves() + _navigation_table1(d)


def _navigation_curves() -> list[Statement]:
    """N1-N5: the learning curves and forgetting of Figs. 3 and 4."""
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
    return S


def _navigation_table1(d: dict[str, float]) -> list[Statement]:
    """N6-N9: against the Oracle, Table I's returns and spreads, and the K_T found."""
    S = []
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
