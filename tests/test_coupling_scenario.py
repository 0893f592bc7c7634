"""The shipped scenario where (50) binds (issue 20, item 5)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.verify import verify
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.sim.loader import shipped_path


def _slack50(setup, xs, Fs):
    prob = OnlineProblem.from_model(setup.model, setup.online_settings())
    r = InteriorPointSolver(prob, warm_start=False).solve(xs, Fs)
    if not r.solved:
        return None       # infeasible at the nominal alpha (the controller retries alpha/2)
    v = verify(prob, xs, Fs, r.z)
    return min(v.min_eigs[n] / v.scales[n] for n in v.min_eigs if n.startswith("(50)"))


@pytest.mark.slow
def test_coupling_binds_in_coupling_active_and_not_in_scenario2():
    path = shipped_path("scenario2").with_name("coupling_active.toml")
    cfg = load_scenario(path)
    assert cfg.controller.eps == -3.0
    short = replace(cfg, simulation=replace(cfg.simulation, t_end_s=2.3))
    setup = build(short)
    ctrl = setup.make_controller("proposed")
    simulate(setup, ctrl)
    logged = ctrl.problem_log[::10]
    sl = [x for x in (_slack50(setup, xs, Fs) for xs, Fs in logged) if x is not None]
    assert sum(x < 1e-6 for x in sl) > len(sl) / 2                  # binds at most samples
    base = build(replace(load_scenario("scenario2"), simulation=short.simulation))
    sb = [x for x in (_slack50(base, xs, Fs) for xs, Fs in logged) if x is not None]
    assert sb and all(x > 1e-6 for x in sb)                         # eps = -0.26: never
