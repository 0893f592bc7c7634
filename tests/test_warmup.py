"""Honest warmup (issue 20, item 8): the reported time includes the kernel's first call."""

from __future__ import annotations

from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.solvers.ipm import warmup as ipm_warmup


def _paper_problem():
    from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
    from camt_mpc.model.params import VehicleParams
    from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings
    from camt_mpc.paper import bryson_weights

    L, R = bryson_weights(100.0)
    st = OnlineProblemSettings(T=0.01, u_max=[100.0], w_max=[10.0], L_weight=L, R_weight=R)
    model = PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))
    return OnlineProblem.from_model(model, st)


def test_first_warmup_reports_the_constructors_first_kernel_call():
    s = InteriorPointSolver(_paper_problem())
    assert s.first_call_ms > 0
    first = s.warmup()
    rep = s.warmup_report
    assert rep["kernel_first_call_ms"] == s.first_call_ms
    assert first == rep["kernel_first_call_ms"] + rep["warmup_solves_ms"]
    assert rep["cold_status"] == "optimal"
    s.warmup()
    assert s.warmup_report["kernel_first_call_ms"] == 0.0      # paid once
    assert ipm_warmup(_paper_problem()) > 0


def test_the_run_records_every_kernels_warmup():
    from camt_mpc.sim.closed_loop import build, simulate
    from camt_mpc.sim.config import scenario_from_dict

    cfg = scenario_from_dict({"scenario": {"base": "scenario1"}, "simulation": {"t_end_s": 0.1}})
    r = simulate(build(cfg), "proposed")
    w = r.info["warmup_ms"]
    assert set(w) == {"solver", "tie_break", "verifier"} and all(v > 0 for v in w.values())
    assert r.info["engine_warmup_ms"] >= 0.0
