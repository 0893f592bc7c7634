"""The design as a JSON-serialisable report (``camt-mpc design``)."""

from __future__ import annotations

from typing import Any

from camt_mpc.design.epsilon import design_epsilon
from camt_mpc.design.results import _jl
from camt_mpc.design.theorem2 import theorem2
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances


def design_report(config: Any, tol: Tolerances = DEFAULT_TOLERANCES,
                  margins: bool = True) -> dict[str, Any]:
    """Theorem 2 plus epsilon for a scenario configuration, as a JSON-serialisable dict.

    ``config`` needs ``config.vehicle`` (:class:`~camt_mpc.model.params.VehicleParams`) and
    ``config.observer.theta_bounds`` ((lo, hi)) and ``config.observer.refine_gain``. Returns
    :meth:`ObserverDesign.to_dict` of
    ``design_epsilon(model, theorem2(model, tol, refine_gain=...), tol=tol)``, with (``margins``)
    the key ``"margin"`` of :func:`camt_mpc.design.margin.margin_report`: the relative margin
    of every certificate block, the strictly feasible centred point (same L, gamma within 1 %)
    and the perturbation radii of k_f, c_f, J_v of both.

    Raises
    ------
    UncertifiedDesignError
        If the design or the epsilon GEVP fails.
    """
    box = ParameterBox(*config.observer.theta_bounds)
    model = PolytopicErrorModel.from_vehicle(config.vehicle, box)
    refine = getattr(config.observer, "refine_gain", None)
    design = design_epsilon(model, theorem2(model, tol, refine_gain=refine), tol=tol)
    out = design.to_dict()
    # F* of (45): the least aggressive gain of the epsilon GEVP; the minimum-gamma stage's F* is
    # degenerate (note 6.1) and is reported separately.
    out["F_star_min_gamma"] = out["F_star"]
    out["F_star"] = _jl(design.epsilon_info.F_star)
    if margins:
        from camt_mpc.design.margin import margin_report
        out["margin"] = margin_report(design, config.vehicle, tol)
    return out
