"""Online MPC problem, verification and the controller's fallback policy (issue 3, item 1)."""

from __future__ import annotations

import itertools
import types

import numpy as np
import pytest
from conftest import X0_ERR, online_settings

from camt_mpc.control.mpc import LPVMPCController
from camt_mpc.online.problem import OnlineProblem, lmi_blocks
from camt_mpc.online.solvers import Solution, SolverStatus
from camt_mpc.online.solvers.reference import CvxpyClarabelSolver
from camt_mpc.online.verify import gain_from_solution, verify


def test_reference_matches_note_at_x0(paper_model):
    """Note 6.4: ub = 200, alpha = 0.05, eps = -0.26, no floor -> gamma ~ 39056."""
    prob = OnlineProblem.from_model(paper_model, online_settings(ub=200.0, q_min=0.0))
    xs = prob.scaling.x_to_scaled(X0_ERR)
    raw = CvxpyClarabelSolver(prob).solve(xs, np.zeros((1, 3)))
    assert raw.solved
    check = verify(prob, xs, np.zeros((1, 3)), raw.z)
    assert check.ok, check.reason
    gamma = prob.scaling.gamma_to_physical(prob.unpack(raw.z)[3])
    assert gamma == pytest.approx(39056, rel=2e-3)
    F = prob.scaling.F_to_physical(gain_from_solution(prob, raw.z))[0]
    assert F == pytest.approx([-0.236, -20.85, 24.9], rel=2e-2)
    # the closed loop A_j + B F of the online gain is stable at both vertices
    for A in paper_model.A_vertices:
        assert np.max(np.linalg.eigvals(A + paper_model.B @ F[None, :]).real) < 0


def test_lmi_form_reproduces_blocks(paper_problem):
    rng = np.random.default_rng(3)
    xs, Fs = rng.normal(size=3), rng.normal(size=(1, 3))
    F0, Fi = paper_problem.lmi_form(xs, Fs)
    z = rng.normal(size=paper_problem.n_vars)
    for b, G in enumerate(lmi_blocks(paper_problem, xs, Fs, z)):
        assert np.allclose(F0[b] + np.tensordot(z, Fi[b], axes=1), G)
        assert np.allclose(G, G.T)
    assert paper_problem.block_sizes() == [G.shape[0] for G in F0]


def test_verify_rejects_tampered_solution(paper_problem):
    xs = paper_problem.scaling.x_to_scaled(X0_ERR)
    raw = CvxpyClarabelSolver(paper_problem).solve(xs, np.zeros((1, 3)))
    assert verify(paper_problem, xs, np.zeros((1, 3)), raw.z).ok
    bad = raw.z.copy()
    bad[-2] *= 0.5  # halve gamma: (16) must fail
    rep = verify(paper_problem, xs, np.zeros((1, 3)), bad)
    assert not rep.ok and rep.worst_block.startswith("(16)")
    nan = raw.z.copy()
    nan[0] = np.nan
    assert not verify(paper_problem, xs, np.zeros((1, 3)), nan).ok


class _TamperingSolver:
    """Returns 'optimal' with a corrupted point (gamma halved) on the first `bad` calls."""

    name = "tamper"

    def __init__(self, inner, bad: int, counter: list[int]) -> None:
        self.inner, self.bad, self.counter = inner, bad, counter

    def solve(self, xs, Fs_prev) -> Solution:
        raw = self.inner.solve(xs, Fs_prev)
        self.counter[0] += 1
        if self.counter[0] <= self.bad and raw.z is not None:
            z = raw.z.copy()
            z[-2] *= 0.5
            return Solution(SolverStatus.OPTIMAL, z, raw.iterations, raw.solve_time_s)
        return raw

    def reset(self) -> None:
        self.inner.reset()

    def warmup(self) -> float:
        return 0.0


def _controller(paper_model, bad: int) -> LPVMPCController:
    ctrl = LPVMPCController(paper_model, online_settings(), solver="ipm",
                            alpha_retries=2, gain_hold=False)
    counter = [0]  # shared by all attempts: the first `bad` solves are corrupted
    for att in ctrl._attempts:
        att.solver = _TamperingSolver(att.solver, bad, counter)
    return ctrl


def test_controller_retries_then_accepts(paper_model):
    ctrl = _controller(paper_model, bad=1)
    u = ctrl.step(0, 0.0, X0_ERR)
    rec = ctrl.records[-1]
    assert rec.branch == "solved" and rec.attempts == 2
    assert rec.alpha == pytest.approx(0.025)
    assert np.all(np.abs(u) <= 100.0)


def test_controller_falls_back_and_keeps_previous_gain(paper_model):
    ctrl = _controller(paper_model, bad=10**6)
    F_before = ctrl.F.copy()
    u = ctrl.step(0, 0.0, X0_ERR)
    rec = ctrl.records[-1]
    assert rec.branch == "fallback" and rec.attempts == 3
    assert rec.status.startswith("unverified")
    assert np.array_equal(ctrl.F, F_before)
    assert np.array_equal(u, np.clip(F_before @ X0_ERR, -100.0, 100.0))   # u(0) = F(-1) x(0)


def test_controller_saturates_and_guards_nan(paper_model):
    ctrl = LPVMPCController(paper_model, online_settings(), solver="ipm", gain_hold=False)
    ctrl.F = np.array([[-100.0, 0.0, 0.0]])
    u = ctrl.step(0, 0.0, X0_ERR)  # F xhat = +4937 N m
    assert u[0] == pytest.approx(100.0)
    assert ctrl.records[-1].u_unsat > 100.0
    u = ctrl.step(1, 0.01, np.array([np.nan, 0.0, 0.0]))
    assert u[0] == 0.0 and ctrl.records[-1].branch == "nan_guard"


def test_gain_hold_inside_terminal_ellipsoid(paper_model):
    ctrl = LPVMPCController(paper_model, online_settings(), solver="ipm", gain_hold=True)
    ctrl.step(0, 0.0, X0_ERR)
    assert ctrl.records[-1].branch == "solved"
    ctrl.step(1, 0.01, 0.5 * X0_ERR)  # inside Q(0): (17) guaranteed x(1|0) in X_f
    assert ctrl.records[-1].branch == "held"


@pytest.mark.parametrize("solver", ["reference", "ipm"])
def test_time_budget_keeps_previous_gain_and_is_counted(paper_model, solver, monkeypatch):
    from dataclasses import replace

    from camt_mpc.sim.closed_loop import build, simulate
    from camt_mpc.sim.config import load_scenario

    # a fake clock far ahead of time.perf_counter that advances 1 s per reading: every solve
    # takes "1 s" against a 5 ms budget whatever the machine's speed (the IPM's in-kernel
    # deadline, compared with perf_counter, is never reached; its end check decides)
    readings = itertools.count()

    def clock() -> float:
        return 1e9 + next(readings)

    if solver == "ipm":
        from camt_mpc.online.solvers.ipm import InteriorPointSolver

        monkeypatch.setattr(InteriorPointSolver, "clock", staticmethod(clock))
    else:
        from camt_mpc.online.solvers import reference

        monkeypatch.setattr(reference, "time", types.SimpleNamespace(perf_counter=clock))
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.05),
                  controller=replace(cfg.controller, time_budget_ms=5.0, solver=solver))
    res = simulate(build(cfg), "proposed")
    m = res.metrics()
    assert m["mpc_steps"] == 5
    # k = 0 has no information (xhat = 0): F(0) = F(-1) without a solve; every later sample
    # runs out of its budget, keeps F(k-1) without retry, and is counted
    assert res.mpc_records[0].branch == "initial"
    assert m["mpc_time_limit_steps"] == 4 and m["mpc_fallback_steps"] == 4
    assert all(r.attempts == 1 for r in res.mpc_records[1:])
    # F(-1) itself could not be computed within the budget, so it is 0 and u stays 0
    assert np.all(res.data["u"] == 0.0)


def test_complex_data_is_an_error_on_every_path(paper_problem, paper_model):
    """A complex state, gain or point is a ValueError naming it, never cast to its real part:
    verification (both forms), the tie-break, both CVXPY/Clarabel solvers and the controller."""
    from camt_mpc.online.solvers import make_solver
    from camt_mpc.online.tiebreak import AnalyticCentre
    from camt_mpc.online.verify import Verifier

    xs, Fs = np.array([0.1, 0.2, 0.3]), np.zeros((1, 3))
    xc = xs + 1e-3j
    z = np.ones(paper_problem.n_vars)
    with pytest.raises(ValueError, match="xs"):
        verify(paper_problem, xc, Fs, z)
    with pytest.raises(ValueError, match="z must be real"):
        Verifier(paper_problem).check(xs, Fs, z + 0j)
    with pytest.raises(ValueError, match="Fs_prev"):
        AnalyticCentre(paper_problem).solve(xs, Fs + 1j, z)
    for name in ("clarabel", "reference"):
        with pytest.raises(ValueError, match="xs"):
            make_solver(name, paper_problem).solve(xc, Fs)
    ctrl = LPVMPCController(paper_model, online_settings(), solver="ipm", F_init=np.zeros(3))
    with pytest.raises(ValueError, match="xhat"):
        ctrl.step(1, 0.01, np.array([1.0, 2.0, 3.0]) * (1 + 1j))


def test_vertex_images_memo_follows_the_data(paper_problem):
    """The kept images of the last data are returned only for the same data (values and
    shapes); they are read-only, and DataSlots places them where lmi_form puts them."""
    from camt_mpc.online.solvers.ipm.structure import DataSlots, sparse_structure
    prob = paper_problem
    rng = np.random.default_rng(3)
    data = [(rng.normal(size=3), rng.normal(size=(1, 3))) for _ in range(3)]
    F0b, Fi = prob.lmi_form(np.zeros(3), np.zeros((1, 3)))
    ints, _ev, H0b = sparse_structure(F0b, Fi)
    slots = DataSlots(prob, ints[2])
    for xs, Fs in [*data, data[0], data[0]]:
        V = prob.vertex_images(xs, Fs)
        assert np.array_equal(V, prob.Ab @ xs + (prob.Bb @ (Fs @ xs))[None, :])
        assert not V.flags.writeable
        F0, _ = prob.lmi_form(xs, Fs)
        H0 = np.concatenate([(0.5 * (f + f.T)).ravel() for f in F0])
        assert np.allclose(slots.fill(H0b, xs, Fs), H0, rtol=0, atol=1e-15)
    xs, Fs = data[1]
    prob.vertex_images(xs, Fs)
    with pytest.raises(ValueError):
        prob.vertex_images(xs, Fs.reshape(3, 1))     # same bytes, other shape: not the memo
