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


def test_first_warmup_reports_the_constructors_first_kernel_call(monkeypatch):
    """The constructor's kernel call (the solve of xs = 0 in _base_check) is what the first
    warmup reports: a fake clock of the solver module that moves 5 s only inside that call
    and stands still otherwise gives exactly 5000 ms for it and 0 ms for warmup's own solves
    (no reading of the machine's speed decides the outcome)."""
    import types

    import camt_mpc.online.solvers.ipm.solver as mod

    now = [100.0]
    monkeypatch.setattr(mod, "time", types.SimpleNamespace(perf_counter=lambda: now[0],
                                                           thread_time=lambda: now[0]))
    base_check = InteriorPointSolver._base_check

    def slow_first_call(self):
        out = base_check(self)
        now[0] += 5.0
        return out

    monkeypatch.setattr(InteriorPointSolver, "_base_check", slow_first_call)
    s = InteriorPointSolver(_paper_problem())
    assert s.first_call_ms == 5000.0
    first = s.warmup()
    rep = s.warmup_report
    assert rep == {"kernel_first_call_ms": 5000.0, "warmup_solves_ms": 0.0,
                   "cold_status": "optimal"} and first == 5000.0
    assert s.warmup() == 0.0 and s.warmup_report["kernel_first_call_ms"] == 0.0   # paid once
    assert ipm_warmup(_paper_problem()) == 5000.0     # the function is a solver's first warmup


def test_the_run_records_every_kernels_warmup():
    from camt_mpc.sim.closed_loop import build, simulate
    from camt_mpc.sim.config import scenario_from_dict

    cfg = scenario_from_dict({"scenario": {"base": "scenario1"}, "simulation": {"t_end_s": 0.1}})
    r = simulate(build(cfg), "proposed")
    w = r.info["warmup_ms"]
    assert set(w) == {"solver", "tie_break", "verifier"} and all(v > 0 for v in w.values())
    assert r.info["engine_warmup_ms"] >= 0.0
