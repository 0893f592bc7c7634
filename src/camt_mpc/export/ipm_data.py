"""Data of the C port of the tailored interior-point method and of the tie-break's Newton method.

The C (``camt_ipm.c``) follows the iterates of :class:`camt_mpc.online.solvers.ipm.
InteriorPointSolver` (homogeneous self-dual NT method, the same warm-start policy) and of
:class:`camt_mpc.online.tiebreak.AnalyticCentre` (infeasible-start Newton, the same starts); it
reads the records those objects build (:func:`~camt_mpc.online.solvers.ipm.structure.
sparse_structure`, the cold-start data, the data slots, the dense-route flags) as const arrays,
one set per rung of the alpha ladder, padded to the largest rung. The kernel settings are those
of the controller's minimum-gamma solve (:func:`camt_mpc.online.tiebreak.minimum_tolerances`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.tiebreak import (
    BLEND,
    BLEND_INFEASIBLE,
    INFEASIBLE_DAMPING,
    MAX_NEWTON,
    WARM_DECREMENT_RATIO,
    WARM_INFEASIBLE,
    WARM_MIN_STEP,
    WARM_NEWTON,
    AnalyticCentre,
    minimum_tolerances,
)
from camt_mpc.settings import Tolerances

__all__ = ["ipm_export"]


def _pad(a, n: int, fill=0) -> list:
    a = list(np.asarray(a).reshape(-1))
    return a + [fill] * (n - len(a))


def _structure_arrays(prefix: str, items: list[dict], keys: list[tuple[str, str]]) -> list:
    """Arrays ``(ctype, name, shape, values)`` of one record kind, one row per rung."""
    out = []
    for key, ctype in keys:
        n = max(len(np.asarray(it[key]).reshape(-1)) for it in items)
        n = max(n, 1)
        fill = items[0][key].reshape(-1)[-1] if key in ("kptr", "eptr", "fo") else 0
        rows = []
        for it in items:
            vals = np.asarray(it[key]).reshape(-1)
            f = vals[-1] if key in ("kptr", "eptr", "fo") else fill
            rows.append(_pad(vals, n, f))
        out.append((ctype, f"{prefix}_{key}", (len(items), n), rows))
    return out


def ipm_export(probs: list[OnlineProblem], tol: Tolerances, tie_break: float | None):
    """``(defines, arrays)`` of the interior-point method and the tie-break for ``probs``.

    Parameters
    ----------
    probs : list of OnlineProblem
        The rungs of the alpha ladder.
    tol : Tolerances
        The controller's tolerances (the minimum-gamma solve uses
        :func:`~camt_mpc.online.tiebreak.minimum_tolerances` of them, as the Python controller).
    tie_break : float or None
        delta of the tie-break (None: off; the centre data are still written).
    """
    tol_min = tol if tie_break is None else minimum_tolerances(tol)
    tol_min = replace(tol_min, ipm=replace(tol_min.ipm, strengthen_certificates=False))
    ipm_items, ctr_items = [], []
    for prob in probs:
        slv = InteriorPointSolver(prob, tol_min)
        st = slv._st
        ipm_items.append({
            "kptr": st.kptr, "kvar": st.kvar, "fo": st.fo, "eptr": st.eptr, "er": st.er,
            "ec": st.ec, "ev": st.ev, "c": st.c, "L0": st.L0, "Z0c": st.Z0c, "x0c": st.x0c,
            "S0c": st.S0c, "H0": slv._H0_base, "rows": slv._slots.rows,
            "cols": slv._slots.cols})
        ac = AnalyticCentre(prob, tie_break or 0.01, tol=tol)
        ctr_items.append({
            "kptr": ac._kptr, "kvar": ac._kvar, "eptr": ac._eptr, "er": ac._er, "ec": ac._ec,
            "ev": ac._ev, "dense": ac._dense.astype(int)})
    st = InteriorPointSolver(probs[0], tol_min)._st
    ac = AnalyticCentre(probs[0], tie_break or 0.01, tol=tol)
    ipm = tol_min.ipm
    defines = {
        "CAMT_IPM_NB": int(st.nb), "CAMT_IPM_T2N": int(st.T2n), "CAMT_IPM_N1": int(st.n1),
        "CAMT_IPM_NU": int(st.nu), "CAMT_IPM_NFT": int(st.nft), "CAMT_IPM_KMAX": int(st.kmax),
        "CAMT_IPM_NSLOT": int(len(ipm_items[0]["rows"])),
        "CAMT_IPM_FEASTOL": float(ipm.feas_tol), "CAMT_IPM_DFEASTOL": float(ipm.dfeas_tol),
        "CAMT_IPM_ABSTOL": float(ipm.gap_tol_abs), "CAMT_IPM_RELTOL": float(ipm.gap_tol),
        "CAMT_IPM_REDTOL": float(ipm.reduced_tol), "CAMT_IPM_SUBTOL": float(ipm.subopt_tol),
        "CAMT_IPM_VTOL": float(ipm.verify_safety * tol_min.verify_rel_tol),
        "CAMT_IPM_MAX_ITERATIONS": int(ipm.max_iter),
        "CAMT_IPM_WARM_MAX_ITERATIONS": int(min(ipm.max_iter, ipm.warm_max_iter)),
        "CAMT_IPM_STEP": float(ipm.step), "CAMT_IPM_EXPON": int(ipm.expon),
        "CAMT_IPM_RDFEASTOL": float(ipm.relaxed_dfeas_tol),
        "CAMT_IPM_RGAPTOL": float(ipm.relaxed_gap_tol),
        "CAMT_IPM_CENTRED_KAPPA": int(bool(ipm.warm_centred_kappa)),
        "CAMT_IPM_PLAIN_RADIUS": float(ipm.plain_radius),
        "CAMT_IPM_WARM": 1, "CAMT_IPM_WARM_ADAPTIVE": int(bool(ipm.warm_adaptive)),
        "CAMT_IPM_WARM_WEIGHT": float(ipm.warm_weight),
        "CAMT_IPM_WARM_LIGHT": float(ipm.warm_weight_light),
        "CAMT_IPM_WARM_JUMP": float(ipm.warm_weight_jump),
        "CAMT_IPM_WARM_JUMP_REL": float(ipm.warm_jump_rel),
        "CAMT_IPM_WARM_LIGHT_MAX_ITER": int(ipm.warm_light_max_iter),
        "CAMT_IPM_WARM_HISTORY": int(ipm.warm_history),
        "CAMT_IPM_WARM_HISTORY_RATIO": float(ipm.warm_history_ratio),
        "CAMT_IPM_WARM_HISTORY_MAX_ITER": int(ipm.warm_history_max_iter),
        "CAMT_CT_NB": int(len(ac._bsz)), "CAMT_CT_T2N": int(ac._o2[-1]),
        "CAMT_CT_KMAX": int(max(1, np.max(np.diff(ac._kptr)))),
        "CAMT_CT_LEVEL": int(ac._level_index),
        "CAMT_CT_TOL": float(tol.newton_tol), "CAMT_CT_MAX_NEWTON": int(MAX_NEWTON),
        "CAMT_CT_WARM_NEWTON": int(WARM_NEWTON), "CAMT_CT_BLEND": float(BLEND),
        "CAMT_CT_DAMPING": float(INFEASIBLE_DAMPING),
        "CAMT_CT_WARM_MIN_STEP": float(WARM_MIN_STEP),
        "CAMT_CT_WARM_INFEASIBLE": int(WARM_INFEASIBLE),
        "CAMT_CT_WARM_DECREMENT_RATIO": float(WARM_DECREMENT_RATIO),
        "CAMT_CT_BLEND_INFEASIBLE": int(BLEND_INFEASIBLE),
    }
    arrays = [
        ("int", "camt_ipm_bsz", (int(st.nb),), st.bsz), ("int", "camt_ipm_o1", (int(st.nb) + 1,),
                                                         st.o1),
        ("int", "camt_ipm_o2", (int(st.nb) + 1,), st.o2),
        ("int", "camt_ct_bsz", (len(ac._bsz),), ac._bsz),
        ("int", "camt_ct_o2", (len(ac._bsz) + 1,), ac._o2),
    ]
    arrays += _structure_arrays("camt_ipm", ipm_items, [
        ("kptr", "int"), ("kvar", "int"), ("fo", "int"), ("eptr", "int"), ("er", "int"),
        ("ec", "int"), ("ev", "double"), ("c", "double"), ("L0", "double"), ("Z0c", "double"),
        ("x0c", "double"), ("S0c", "double"), ("H0", "double"), ("rows", "int"),
        ("cols", "int")])
    arrays += _structure_arrays("camt_ct", ctr_items, [
        ("kptr", "int"), ("kvar", "int"), ("eptr", "int"), ("er", "int"), ("ec", "int"),
        ("ev", "double"), ("dense", "int")])
    return defines, arrays
