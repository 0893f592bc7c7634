"""The per-sample online MPC: the tie-break, the start, and the smoothness and cost metrics."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import X0_ERR, online_settings

from camt_mpc.control.mpc import Branch, LPVMPCController, MPCStepRecord
from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.solvers.reference import CvxpyAnalyticCentre, CvxpyClarabelSolver
from camt_mpc.online.tiebreak import AnalyticCentre
from camt_mpc.online.verify import Verifier, gain_from_solution, verify
from camt_mpc.sim.config import load_scenario
from camt_mpc.sim.metrics import compute_metrics, gain_and_cost_metrics, input_metrics
from camt_mpc.sim.results import SimulationResult


def _F(prob: OnlineProblem, z: np.ndarray) -> np.ndarray:
    return prob.scaling.F_to_physical(gain_from_solution(prob, z))[0]


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1.0, 0.3, 0.02])
def test_two_independent_solvers_give_the_same_gain(paper_model, scale):
    """Minimum gamma by the tailored IPM and by CVXPY; the analytic centre by the numba Newton
    method and by CVXPY log_det: the same gain to 1e-3, while the minimum-gamma points differ."""
    prob = OnlineProblem.from_model(paper_model, online_settings())
    xs = scale * prob.scaling.x_to_scaled(X0_ERR)
    Fs = prob.scaling.F_to_scaled(np.array([[-0.1, -16.0, 5.0]]))
    a = InteriorPointSolver(prob).solve(xs, Fs)
    b = CvxpyClarabelSolver(prob).solve(xs, Fs)
    assert a.solved and b.solved
    ca = AnalyticCentre(prob, 0.01, warm_start=False).solve(xs, Fs, a.z)
    cb = CvxpyAnalyticCentre(prob, 0.01).solve(xs, Fs, b.z)
    assert ca.solved and cb.solved
    for c, star in ((ca, a), (cb, b)):
        assert verify(prob, xs, Fs, c.z).ok
        assert star.z[-2] < c.z[-2] <= 1.01 * star.z[-2] * (1 + 1e-9)   # within delta of min
    Fa, Fb = _F(prob, ca.z), _F(prob, cb.z)
    assert np.max(np.abs(Fa - Fb)) <= 1e-3 * np.max(np.abs(Fb))


def test_centre_is_unique_whatever_the_start(paper_model):
    """Newton from the minimum-gamma point and from another interior point end at one centre."""
    prob = OnlineProblem.from_model(paper_model, online_settings())
    xs = 0.5 * prob.scaling.x_to_scaled(X0_ERR)
    Fs = np.zeros((1, 3))
    star = InteriorPointSolver(prob).solve(xs, Fs)
    centre = AnalyticCentre(prob, 0.01, warm_start=True)
    first = centre.solve(xs, Fs, star.z)
    other = prob.scaling.x_to_scaled(0.45 * X0_ERR)       # previous centre from other data
    centre.solve(other, Fs, InteriorPointSolver(prob).solve(other, Fs).z)
    second = centre.solve(xs, Fs, star.z)                  # warm-started from that centre
    assert first.solved and second.solved
    assert np.max(np.abs(first.z - second.z)) <= 1e-7 * np.max(np.abs(first.z))


def test_verifier_agrees_with_verify(paper_problem):
    rng = np.random.default_rng(11)
    fast = Verifier(paper_problem)
    ipm = InteriorPointSolver(paper_problem)
    for _ in range(8):
        xs, Fs = rng.normal(size=3) * 0.5, rng.normal(size=(1, 3)) * 0.3
        sol = ipm.solve(xs, Fs)
        for z in ([sol.z] if sol.solved else []) + [rng.normal(size=paper_problem.n_vars)]:
            slow, quick = verify(paper_problem, xs, Fs, z), fast.check(xs, Fs, z)
            assert slow.ok == quick.ok and slow.worst_block == quick.worst_block
            for name, ev in slow.min_eigs.items():
                assert quick.min_eigs[name] == pytest.approx(ev, rel=1e-9, abs=1e-12)


def test_start_is_not_degenerate(paper_model):
    """k = 0 at the origin keeps F(-1), which is the controller's own moderate gain, and k = 1
    does not saturate on the observer's first move."""
    ctrl = LPVMPCController(paper_model, online_settings(), solver="ipm")
    F_init = ctrl.F.copy()
    assert np.all(np.isfinite(F_init)) and 0 < np.max(np.abs(F_init)) < 100
    u0 = ctrl.step(0, 0.0, np.zeros(3))
    rec = ctrl.records[-1]
    assert rec.branch == Branch.INITIAL and u0[0] == 0.0
    assert np.array_equal(ctrl.F, F_init)
    xhat1 = np.array([-20.0, -4.9, -0.004])        # a typical estimate after the first sample
    u1 = ctrl.step(1, 0.01, xhat1)
    assert abs(u1[0]) < 100.0 and ctrl.records[-1].branch == Branch.SOLVED
    for A in paper_model.A_vertices:                # F(-1) stabilises every Euler vertex
        Ad = np.eye(3) + 0.01 * A
        assert np.max(np.abs(np.linalg.eigvals(Ad + 0.01 * paper_model.B @ F_init[None, :]))) < 1


def _constructed_result() -> SimulationResult:
    """A hand-made run with known total variation, gain changes and gamma increases."""
    from camt_mpc.study.reproduce import paper_box
    cfg = paper_box(load_scenario("scenario2"))  # road switch at 1 s, reference step at 2 s
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=3.0))
    t = np.round(np.arange(0, 3.0 + 1e-9, 0.001), 6)
    u = np.zeros_like(t)
    u[t >= 0.5] = 10.0                         # +10
    u[t >= 2.5] = -5.0                         # -15, in the last second
    data = {k: np.zeros_like(t) for k in ("omega_m", "omega_w", "phi", "omega_m_ref",
                                           "omega_w_ref", "phi_ref", "x1", "x2", "x3",
                                           "T_m", "theta", "est_err_norm")}
    data.update(t=t, u=u)
    data["omega_w"] = data["omega_w_ref"] = np.full_like(t, 18.0)
    data["omega_m"] = data["omega_m_ref"] = np.full_like(t, 249.0)
    data["theta"] = np.where(t >= 1.0, 0.6, 0.4)     # leaves the +-0.58 box for 2 s
    recs = []
    gammas = {1: 10.0, 2: 9.0, 3: 9.5, 100: 5.0, 101: 6.0, 200: 4.0, 201: 4.5}
    Fs = {1: (0.0, 0.0, 0.0), 2: (1.0, 0.0, 0.0), 3: (1.0, 3.0, 0.0), 100: (0.0, 0.0, 0.0),
          101: (0.0, 0.0, 0.5), 200: (0.0, 0.0, 0.0), 201: (0.0, 0.0, 0.0)}
    for k, g in gammas.items():
        recs.append(MPCStepRecord(k=k, t=0.01 * k, branch=Branch.SOLVED, status="optimal",
                                  attempts=1, alpha=0.05, iterations=5, solve_time_ms=0.4,
                                  gamma=1.005 * g, beta=0.5, max_violation=0.0,
                                  coupling_active=False, u_unsat=0.0, u=0.0, F=Fs[k],
                                  gamma_min=g, tie_break="centre", tie_break_iterations=2))
    info = {"u_max": 100.0, "estimator": "lpv-observer (28)", "wall_time_s": 0.0}
    return SimulationResult(config=cfg, controller="proposed", data=data, mpc_records=recs,
                            info=info)


def test_new_metrics_on_a_constructed_trajectory():
    r = _constructed_result()
    im = input_metrics(r)
    assert im["u_total_variation_Nm"] == pytest.approx(25.0)
    assert im["u_total_variation_last_1s_Nm"] == pytest.approx(15.0)
    gm = gain_and_cost_metrics(r)
    # consecutive solved pairs: (1,2) dF 1, (2,3) dF 3, (100,101) dF 0.5, (200,201) dF 0
    assert gm["max_gain_change"] == pytest.approx(3.0)
    # gamma rises at k = 3 (nothing changed), k = 101 (the sample after the road switch at
    # 1 s) and k = 201 (the sample after the reference step at 2 s)
    assert gm["gamma_increase_steps"] == 3
    assert gm["gamma_increase_steps_at_disturbance_change"] == 2
    assert gm["gamma_increase_steps_otherwise"] == 1
    assert gm["tie_break_gamma_excess_max"] == pytest.approx(0.005)
    assert gm["tie_break_failed_steps"] == 0
    m = compute_metrics(r)
    assert "lmi" in m["metric_groups"] and m["theta_outside_box_s"] == pytest.approx(2.0)


def test_gamma_increase_at_a_disturbance_change_is_counted_apart():
    r = _constructed_result()
    recs = list(r.mpc_records)
    # an increase at k = 100, the sample of the road switch at 1 s
    recs.insert(3, replace(recs[3], k=99, gamma_min=4.0, gamma=4.02))
    r.mpc_records = recs
    gm = gain_and_cost_metrics(r)
    assert gm["gamma_increase_steps_at_disturbance_change"] == 3
    assert gm["gamma_increase_steps_otherwise"] == 1


def test_warning_when_theta_leaves_the_box():
    r = _constructed_result()
    w = r.warnings()
    assert len(w) == 1 and "design box" in w[0] and "2 s" in w[0]
    r.data["theta"] = np.full_like(r.data["t"], 0.4)
    assert r.warnings() == []


def test_minimum_before_the_tie_break_is_accurate_enough(paper_problem):
    """gamma* is computed to tol.gamma_star_rel_tol: the gap tolerance is set to it (raised or
    lowered), the reduced-accuracy and suboptimality tolerances only raised, the feasibility
    tolerances and the acceptance test unchanged. Loosened to 1e-5 (the default before issue
    24) the point still verifies, its gamma is within that tolerance of the tight solve, the
    centre built on it gives the same gain to 1e-4 and it costs no more iterations; the
    default (1e-7) is within the solver's own gap (1e-6) of the tight solve."""
    from camt_mpc.online.tiebreak import minimum_tolerances
    from camt_mpc.settings import DEFAULT_TOLERANCES

    default = minimum_tolerances(DEFAULT_TOLERANCES)
    assert default.ipm.gap_tol == DEFAULT_TOLERANCES.gamma_star_rel_tol == 1e-7     # lowered
    assert default.ipm.reduced_tol == DEFAULT_TOLERANCES.ipm.reduced_tol            # not lowered
    assert default.ipm.subopt_tol == DEFAULT_TOLERANCES.ipm.subopt_tol
    loose = minimum_tolerances(replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=1e-5))
    assert loose.ipm.gap_tol == loose.ipm.reduced_tol == 1e-5                       # raised
    assert loose.ipm.feas_tol == default.ipm.feas_tol == DEFAULT_TOLERANCES.ipm.feas_tol
    rng = np.random.default_rng(5)
    tight_ipm, loose_ipm, default_ipm = (InteriorPointSolver(paper_problem, t, warm_start=False)
                                         for t in (DEFAULT_TOLERANCES, loose, default))
    iters = {"tight": 0, "loose": 0}
    for _ in range(6):
        xs = rng.normal(size=3) * 0.5
        Fs = rng.normal(size=(1, 3)) * 0.3
        a, b, d = tight_ipm.solve(xs, Fs), loose_ipm.solve(xs, Fs), default_ipm.solve(xs, Fs)
        assert a.solved and b.solved and d.solved
        assert verify(paper_problem, xs, Fs, b.z).ok and verify(paper_problem, xs, Fs, d.z).ok
        iters["tight"] += a.iterations
        iters["loose"] += b.iterations
        assert abs(b.z[-2] - a.z[-2]) <= 2 * loose.gamma_star_rel_tol * a.z[-2]
        assert abs(d.z[-2] - a.z[-2]) <= 2 * DEFAULT_TOLERANCES.ipm.gap_tol * a.z[-2]
        ca = AnalyticCentre(paper_problem, 0.01, warm_start=False).solve(xs, Fs, a.z)
        cb = AnalyticCentre(paper_problem, 0.01, warm_start=False).solve(xs, Fs, b.z)
        Fa, Fb = _F(paper_problem, ca.z), _F(paper_problem, cb.z)
        assert np.max(np.abs(Fa - Fb)) <= 1e-4 * np.max(np.abs(Fa))
    assert iters["loose"] <= iters["tight"]


def test_dense_and_sparse_newton_routes_agree(paper_model):
    """Every block by the dense route, every block by the sparse one, and the default mix:
    the same centre (rounding only), from the minimum-gamma point and from a start above the
    level (the infeasible-start phase, M = W + W r W)."""
    prob = OnlineProblem.from_model(paper_model, online_settings())
    xs = 0.4 * prob.scaling.x_to_scaled(X0_ERR)
    Fs = prob.scaling.F_to_scaled(np.array([[-0.1, -16.0, 5.0]]))
    star = InteriorPointSolver(prob).solve(xs, Fs)
    far = star.z.copy()
    far[-2] *= 1.02       # above the level (1 + delta) gamma*: Newton starts infeasible
    out = []
    for route in ("default", "dense", "sparse"):
        for hint in (None, far):      # the start: the minimum-gamma point, or the hint
            centre = AnalyticCentre(prob, 0.01, warm_start=hint is not None)
            if route != "default":
                centre._dense[:] = route == "dense"
            sol = centre.solve(xs, Fs, star.z, hint=hint)
            assert sol.solved, route
            out.append(sol.z)
    assert AnalyticCentre(prob, 0.01)._dense.any() and not AnalyticCentre(prob, 0.01)._dense.all()
    for z in out[1:]:
        assert np.max(np.abs(z - out[0])) <= 1e-9 * np.max(np.abs(out[0]))


@pytest.mark.slow
def test_tie_break_on_a_larger_generic_problem():
    """n = 5, m = 2, nw = 2 (blocks up to 19 x 19, smaller blocks on the BLAS path of the
    infeasible-start phase): the routes agree from a start above the level, the controller
    builds and every sample's applied centre verifies."""
    from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
    from camt_mpc.online.problem import OnlineProblemSettings
    rng = np.random.default_rng(1)
    n, m, nw = 5, 2, 2
    A0 = -2.0 * np.eye(n) + 0.1 * rng.normal(size=(n, n))
    model = PolytopicErrorModel.from_affine(A0, 0.2 * rng.normal(size=(1, n, n)),
                                            rng.normal(size=(n, m)), rng.normal(size=(n, nw)),
                                            np.eye(n)[:1], ParameterBox([-1.0], [1.0]))
    st = OnlineProblemSettings(T=0.01, u_max=[50.0, 50.0], w_max=[0.01, 0.01],
                               L_weight=np.eye(n), R_weight=np.eye(m), eps=None,
                               state_scale=[1.0] * n, alpha=0.01)
    prob = OnlineProblem.from_model(model, st)
    xs, Fs = 0.05 * rng.normal(size=n), np.zeros((m, n))
    star = InteriorPointSolver(prob).solve(xs, Fs)
    assert star.solved
    far = star.z.copy()
    far[-2] *= 1.02
    zs = []
    for route in ("dense", "sparse"):
        centre = AnalyticCentre(prob, 0.01)
        centre._dense[:] = route == "dense"
        sol = centre.solve(xs, Fs, star.z, hint=far)       # starts infeasible
        assert sol.solved and verify(prob, xs, Fs, sol.z).ok, (route, sol.detail)
        zs.append(sol.z)
    assert np.max(np.abs(zs[0] - zs[1])) <= 1e-9 * np.max(np.abs(zs[0]))
    ctrl = LPVMPCController(model, st, solver="ipm")
    for k in range(1, 6):
        ctrl.step(k, 0.01 * k, 0.05 * rng.normal(size=n))
    assert all(r.branch == Branch.SOLVED and r.tie_break == "centre" for r in ctrl.records)


def test_centre_failure_is_reported_not_raised(paper_model, monkeypatch):
    """A numerical failure inside the Newton kernel (an indefinite Newton system, a
    floating-point trap) is a NUMERICAL_ERROR answer (no point), so the controller keeps the
    minimum-gamma point and counts the failed tie-break; a programming error (a shape
    mismatch, a TypeError) is never turned into a status: it propagates."""
    import camt_mpc.online.tiebreak as tb
    prob = OnlineProblem.from_model(paper_model, online_settings())
    xs = 0.4 * prob.scaling.x_to_scaled(X0_ERR)
    star = InteriorPointSolver(prob).solve(xs, np.zeros((1, 3)))

    def raising(err):
        def kernel(*args):
            raise err
        return kernel

    for err in (np.linalg.LinAlgError("Matrix is not positive definite"),
                FloatingPointError("overflow"), ValueError("array must not contain NaNs")):
        monkeypatch.setattr(tb, "_centre_kernel", raising(err))
        sol = AnalyticCentre(prob, 0.01).solve(xs, np.zeros((1, 3)), star.z)
        assert sol.status == "numerical_error" and sol.z is None
        assert type(err).__name__ in sol.detail
    for err in (ValueError("operands could not be broadcast together"), TypeError("bug")):
        monkeypatch.setattr(tb, "_centre_kernel", raising(err))
        with pytest.raises(type(err)):
            AnalyticCentre(prob, 0.01).solve(xs, np.zeros((1, 3)), star.z)


def test_newton_stops_on_the_self_concordance_bound(paper_model):
    """The last step is taken without a confirming system when (lam / (1 - lam))^2 <= tol: the
    decrement measured at the returned point is then below tol (here re-measured by a second
    solve from that point, which converges at once)."""
    prob = OnlineProblem.from_model(paper_model, online_settings())
    xs = 0.4 * prob.scaling.x_to_scaled(X0_ERR)
    Fs = np.zeros((1, 3))
    star = InteriorPointSolver(prob).solve(xs, Fs)
    centre = AnalyticCentre(prob, 0.01, warm_start=True)
    first = centre.solve(xs, Fs, star.z)
    assert first.solved and centre.last_stop == "bound"
    assert centre.last_lambda <= centre.newton_tol
    again = centre.solve(xs, Fs, star.z)      # warm from the returned centre
    assert again.solved and again.iterations == 1 and centre.last_stop == "decrement"
    assert centre.last_lambda <= centre.newton_tol
    assert np.max(np.abs(again.z - first.z)) <= 1e-9 * np.max(np.abs(first.z))


def test_compiled_gain_matches_numpy_solve(paper_problem):
    """gain_from_solution (Cholesky, compiled) against numpy's solve on a solved point; a Q that
    is not positive definite goes the numpy way (and a singular one raises)."""
    from camt_mpc.online.verify import _gain_kernel
    prob = paper_problem
    z = InteriorPointSolver(prob).solve(np.full(3, 0.2), np.zeros((1, 3))).z
    Q, Y, _, _, _ = prob.unpack(z)
    out = np.empty((1, 3))
    assert _gain_kernel(z, 3, 1, out)                   # the compiled path is the one taken
    assert np.allclose(out, np.linalg.solve(Q, Y.T).T, rtol=1e-12, atol=0.0)
    assert np.array_equal(gain_from_solution(prob, z), out)
    zi = z.copy()
    zi[0] = -abs(zi[0]) - 1.0       # Q indefinite, still invertible
    Q, Y, _, _, _ = prob.unpack(zi)
    assert np.allclose(gain_from_solution(prob, zi), np.linalg.solve(Q, Y.T).T, rtol=1e-12)
    zs = np.zeros_like(z)
    with pytest.raises(np.linalg.LinAlgError):
        gain_from_solution(prob, zs)
