"""Narrow excepts and the controller's one last-resort catch (issue 19, item 8).

The solvers turn only numerical failures (an indefinite matrix, a floating-point trap,
non-finite data) into a ``numerical_error`` status; a programming error propagates. The
controller keeps one catch, in :meth:`LPVMPCController.step`: the sample is recorded as
``internal_error`` (F(k-1) kept), counted apart from the fallbacks, warned about, and re-raised
in strict mode (``CAMT_MPC_STRICT``, which tests/conftest.py turns on).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import X0_ERR, online_settings

from camt_mpc.control.mpc import Branch, LPVMPCController
from camt_mpc.errors import STRICT_ENV, is_numerical_error, strict_mode
from camt_mpc.online.solvers.clarabel import ClarabelDirectSolver
from camt_mpc.online.solvers.ipm import InteriorPointSolver


def test_the_suite_runs_in_strict_mode():
    assert strict_mode()


@pytest.mark.parametrize("err, numerical", [
    (np.linalg.LinAlgError("Matrix is not positive definite"), True),
    (ZeroDivisionError("division by zero"), True),
    (FloatingPointError("overflow encountered"), True),
    (ValueError("array must not contain infs or NaNs"), True),
    (ValueError("operands could not be broadcast together with shapes (3,) (4,)"), False),
    (TypeError("unsupported operand"), False),
    (AttributeError("no attribute 'z'"), False),
    (KeyError("x"), False),
])
def test_numerical_errors_are_told_from_bugs(err, numerical):
    assert is_numerical_error(err) is numerical


def _raising(err):
    def fn(*args, **kwargs):
        raise err
    return fn


def test_ipm_reports_numerical_failures_and_raises_bugs(paper_problem, monkeypatch):
    import camt_mpc.online.solvers.ipm.solver as ipm_solver

    xs, Fs = 0.3 * paper_problem.scaling.x_to_scaled(X0_ERR), np.zeros((1, 3))
    solver = InteriorPointSolver(paper_problem)
    monkeypatch.setattr(ipm_solver, "ipm_kernel",
                        _raising(np.linalg.LinAlgError("Matrix is not positive definite")))
    sol = solver.solve(xs, Fs)
    assert sol.status == "numerical_error" and sol.z is None and "LinAlgError" in sol.detail
    monkeypatch.setattr(ipm_solver, "ipm_kernel", _raising(TypeError("a bug")))
    with pytest.raises(TypeError, match="a bug"):
        solver.solve(xs, Fs)


def test_clarabel_reports_its_own_errors_and_raises_bugs(paper_problem, monkeypatch):
    xs, Fs = 0.3 * paper_problem.scaling.x_to_scaled(X0_ERR), np.zeros((1, 3))
    solver = ClarabelDirectSolver(paper_problem)
    assert solver.solve(xs, Fs).status in ("optimal", "optimal_inaccurate")
    # Clarabel's Rust core raises a plain Exception (e.g. "Data formatting error")
    monkeypatch.setattr(solver, "_b_fast", _raising(Exception("Data formatting error")))
    sol = solver.solve(xs, Fs)
    assert sol.status == "numerical_error" and "Data formatting error" in sol.detail
    monkeypatch.setattr(solver, "_b_fast", _raising(AttributeError("a bug")))
    with pytest.raises(AttributeError, match="a bug"):
        solver.solve(xs, Fs)


def _broken_controller(paper_model, monkeypatch):
    import camt_mpc.control.mpc as mpc

    ctrl = LPVMPCController(paper_model, online_settings(), solver="ipm")
    monkeypatch.setattr(mpc, "gain_from_solution", _raising(TypeError("a bug in the gain")))
    return ctrl


def test_internal_error_is_raised_in_strict_mode(paper_model, monkeypatch):
    ctrl = _broken_controller(paper_model, monkeypatch)
    with pytest.raises(TypeError, match="a bug in the gain"):
        ctrl.step(1, 0.01, X0_ERR)


def test_internal_error_outside_strict_mode_is_recorded_counted_and_warned(paper_model,
                                                                          monkeypatch):
    """Strict mode off: the sample applies u from F(k-1), keeps F, records internal_error
    (not a fallback, not a numerical status); a run counts it and warns once at its end."""
    monkeypatch.delenv(STRICT_ENV)
    ctrl = _broken_controller(paper_model, monkeypatch)
    F_before = ctrl.F.copy()
    u = ctrl.step(1, 0.01, X0_ERR)
    rec = ctrl.records[-1]
    assert rec.branch == Branch.INTERNAL_ERROR and rec.status.startswith("internal_error: ")
    assert "TypeError: a bug in the gain" in rec.status
    assert np.array_equal(ctrl.F, F_before)
    assert u == pytest.approx(np.clip(F_before @ X0_ERR, -100.0, 100.0))

    from camt_mpc.sim.closed_loop import build, simulate
    from camt_mpc.sim.config import load_scenario

    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.05))
    with pytest.warns(RuntimeWarning, match="internal_error"):
        res = simulate(build(cfg), ctrl)
    m = res.metrics()
    assert m["mpc_internal_error_steps"] == 4       # k = 1..4 (k = 0 has no information)
    assert m["mpc_fallback_steps"] == 0 and m["mpc_solved_steps"] == 0
    warned = [w for w in res.warnings() if "unexpected exception" in w]
    assert len(warned) == 1 and "4 sample(s)" in warned[0]
