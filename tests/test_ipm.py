"""Tailored interior-point solver (issue 4) against the CVXPY + Clarabel reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel, error_matrices
from camt_mpc.model.params import VehicleParams
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings
from camt_mpc.online.solvers import Solution
from camt_mpc.online.solvers.clarabel import ClarabelDirectSolver, svec_upper
from camt_mpc.online.solvers.ipm import InteriorPointSolver, warmup
from camt_mpc.online.solvers.reference import CvxpyClarabelSolver
from camt_mpc.online.verify import verify
from camt_mpc.settings import DEFAULT_TOLERANCES

X0 = np.array([-49.37, -5.0, -0.00812])
GAMMA_RTOL = 1e-5

#: Recorded scenario-2 closed-loop problems (scaled xs, Fs_prev) around the reference step:
#: steady state (300, 699), the genuinely infeasible steps right after the step (700-703), the
#: near-infeasible step 704 (the reference returns optimal_inaccurate, gamma ~ 1850 with a huge
#: dual) and the recovery (705, 706). Hand-picked from
#: camt_mpc.study.replay.record_closed_loop_problems (too slow to re-record in a test); the
#: problem is scenario 1/2's (``_scenario_prob``).
RECORDED = [
    (300, [-0.0011385259622788825, -0.0008212992169590984,
           0.028931558171420263],
     [-0.41500300854026817, -1.7448483014714626,
      -0.025478674368994134]),
    (699, [-0.0012368817881120246, -0.0008725226888088555,
           0.030947245621227252],
     [-0.41498226719025666, -1.7443551688353336,
      -0.02546628956144143]),
    (700, [-1.9407817748709348, -1.4008700215227208,
           -0.023247985824090617],
     [-0.415005353494421, -1.7448831207331592,
      -0.025479950083062843]),
    (701, [-0.7124588106531775, -1.3976875525557797,
           2.3105470198424154],
     [-0.06240190967204566, -0.44703524115534,
      0.00015686807864436386]),
    (702, [-0.29548495738965813, -1.386539926860408,
           7.568776893188425],
     [-0.05828526503025726, -0.5103241783191993,
      0.0009277214699797909]),
    (703, [-0.17077350242087966, -1.3669931952149965,
           13.721636013999907],
     [-0.059508717105394834, -0.5366592727841543,
      0.0003520073986340759]),
    (704, [-0.3425737630337005, -1.3396374081829208,
           19.64712995599163],
     [-0.05915704720330965, -0.5656496698746578,
      5.810897101599681e-05]),
    (705, [-0.6987811966067631, -1.3062430836830408,
           24.43560409060967],
     [-0.033699423276863844, -0.7139448131233671,
      -7.772982169237339e-05]),
    (706, [-0.9777108769912094, -1.268721199251702,
           27.88346091227623],
     [-0.035893702848820014, -0.7275196303089173,
      7.1769417726286214e-06]),
]


def _settings(**kw) -> OnlineProblemSettings:
    base = dict(T=0.01, u_max=[100.0], w_max=[10.0],
                L_weight=np.diag([1 / 50**2, 1 / 5**2, 1 / 0.01**2]),
                R_weight=np.array([[1 / 100.0**2]]), alpha=0.05, eps=-0.26, q_min=0.01)
    base.update(kw)
    return OnlineProblemSettings(**base)


@pytest.fixture(scope="module")
def model() -> PolytopicErrorModel:
    return PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))


@pytest.fixture(scope="module")
def prob(model) -> OnlineProblem:
    return OnlineProblem.from_model(model, _settings())


@pytest.fixture(scope="module")
def ipm(prob) -> InteriorPointSolver:
    s = InteriorPointSolver(prob)
    s.warmup()
    return s


def _check_against_reference(prob, solver, xs, Fs, ref=None):
    ref = ref if ref is not None else CvxpyClarabelSolver(prob)
    rr = ref.solve(xs, Fs)
    r = solver.solve(xs, Fs)
    assert isinstance(r, Solution)
    if rr.status == "infeasible":
        assert r.status == "infeasible"
        return r, rr
    assert rr.status in ("optimal", "optimal_inaccurate")
    assert r.status == "optimal", (r.status, solver.__class__.__name__)
    assert verify(prob, xs, Fs, r.z).ok
    assert abs(r.z[-2] - rr.z[-2]) <= GAMMA_RTOL * abs(rr.z[-2])
    return r, rr


def test_nominal_instance(prob, ipm):
    xs = prob.scaling.x_to_scaled(X0)
    ipm.reset()
    r, rr = _check_against_reference(prob, ipm, xs, np.zeros((1, 3)))
    assert prob.scaling.gamma_to_physical(r.z[-2]) == pytest.approx(79857, rel=1e-4)
    # a cold solve of the nominal instance converges well inside the iteration limit
    # (timings are benchmarks/bench_ipm_kernels.py's, not a test's)
    assert 0 < r.iterations < ipm.tol.ipm.max_iter


def test_random_feasible_instances_cold_and_warm(prob):
    rng = np.random.default_rng(3)
    ref = CvxpyClarabelSolver(prob)
    cold = InteriorPointSolver(prob, warm_start=False)
    warm = InteriorPointSolver(prob)
    n_opt = 0
    for _ in range(12):
        xs = rng.uniform(-1.0, 1.0, size=3) * np.array([1.0, 1.0, 1.0])
        Fs = rng.normal(scale=0.3, size=(1, 3))
        for solver in (cold, warm):
            r, rr = _check_against_reference(prob, solver, xs, Fs, ref)
            n_opt += r.status == "optimal"
    assert n_opt >= 12


@pytest.mark.slow
def test_closed_loop_like_sequence(prob):
    from camt_mpc.study.bench import synthetic_problems
    problems = synthetic_problems(prob, 25, seed=1)
    ref = CvxpyClarabelSolver(prob)
    solver = InteriorPointSolver(prob)
    for xs, Fs in problems:
        _check_against_reference(prob, solver, xs, Fs, ref)
    assert solver.n_cold_retries <= 3


@pytest.mark.parametrize("case", ["large_state", "huge_state", "q_min_too_large", "bad_F_prev"])
def test_infeasible_instances(model, prob, case):
    xs = prob.scaling.x_to_scaled(X0)
    Fs = np.zeros((1, 3))
    p = prob
    if case == "large_state":
        xs = 3.0 * xs          # more than the input bound can steer
    elif case == "huge_state":
        xs = 1e3 * xs
    elif case == "q_min_too_large":
        p = OnlineProblem.from_model(model, _settings(q_min=100.0))
    else:
        Fs = np.array([[5.0, 5.0, 5.0]])
    assert CvxpyClarabelSolver(p).solve(xs, Fs).status == "infeasible"
    solver = InteriorPointSolver(p)
    r = solver.solve(xs, Fs)
    assert r.status == "infeasible" and r.z is None
    # the solver's word checked: its Farkas certificate, from the dense LMI form
    assert _farkas_radius(p, xs, Fs, r.certificate.W) >= solver.tol.ipm.plain_radius


@pytest.mark.parametrize("case", ["origin_no_floor", "tiny_state_no_floor", "huge_state",
                                  "tiny_disturbance", "tiny_disturbance_no_floor"])
def test_hard_instances_never_return_unverified_points(model, case):
    kw, xs = {}, np.asarray(X0) / np.array([50.0, 5.0, 0.01])
    if case == "origin_no_floor":
        kw, xs = {"q_min": 0.0}, np.zeros(3)
    elif case == "tiny_state_no_floor":
        kw, xs = {"q_min": 0.0}, 1e-6 * xs
    elif case == "huge_state":
        xs = 1e6 * xs
    elif case == "tiny_disturbance":
        kw = {"w_max": [1e-6]}
    else:
        kw, xs = {"w_max": [1e-6], "q_min": 0.0}, 1e-3 * xs
    p = OnlineProblem.from_model(model, _settings(**kw))
    solver = InteriorPointSolver(p)
    for _ in range(2):            # cold, then warm-started from the first answer
        r = solver.solve(xs, np.zeros((1, 3)))
        if r.status == "optimal":
            assert verify(p, xs, np.zeros((1, 3)), r.z).ok
        else:
            assert r.z is None
            assert r.status in ("infeasible", "infeasible_within_radius", "max_iter", "time_limit",
                                "numerical_error")


class FakeClock:
    """A clock for :attr:`InteriorPointSolver.clock`: starts at ``start`` (s) and advances by
    ``step`` (s) at every reading, whatever the machine's speed."""

    def __init__(self, start: float, step: float = 0.0) -> None:
        self.now, self.step = float(start), float(step)

    def __call__(self) -> float:
        t = self.now
        self.now += self.step
        return t


def test_time_budget(prob, ipm):
    """The budget's two checks, decided by an injected clock (no wall-clock outcome):
    the kernel's deadline (a start reading of 1 s: the deadline 1 s + 1 us is behind the
    monotonic clock before the first iteration), the end check "answered late" (a clock far
    ahead of perf_counter, so the kernel never stops, reading 1 s more at the end than at the
    start), and a generous budget on a clock that does not move."""
    xs = prob.scaling.x_to_scaled(X0)
    stopped = InteriorPointSolver(prob, time_budget_s=1e-6)
    stopped.clock = FakeClock(1.0)
    r = stopped.solve(xs, np.zeros((1, 3)))
    assert r.status == "time_limit" and r.z is None and r.iterations == 0
    late = InteriorPointSolver(prob, time_budget_s=0.5)
    late.clock = FakeClock(1e12, step=1.0)
    r = late.solve(xs, np.zeros((1, 3)))
    assert r.status == "time_limit" and r.z is None and r.detail == "answered late"
    assert r.iterations > 0                        # it did converge, too late
    generous = InteriorPointSolver(prob, time_budget_s=5.0)
    generous.clock = FakeClock(1e12)
    assert generous.solve(xs, np.zeros((1, 3))).status == "optimal"
    with pytest.raises(ValueError):
        InteriorPointSolver(prob, time_budget_s=0.0)


def test_generic_p4_m2_instance():
    """Two scheduling parameters (p = 4 vertices) and two inputs."""
    A0, A_th, B, E, C = error_matrices(VehicleParams())
    A_th2 = np.zeros((3, 3))
    A_th2[0, 0] = -1.0 / VehicleParams().J_mg
    B2 = np.hstack([B, np.array([[0.0], [1.0 / VehicleParams().J_v], [0.0]])])
    box = ParameterBox([-0.58, 0.0], [0.58, 0.05])
    model = PolytopicErrorModel.from_affine(A0, np.stack([A_th, A_th2]), B2, E, C, box)
    st = _settings(u_max=[100.0, 200.0], R_weight=np.diag([1 / 100.0**2, 1 / 200.0**2]))
    p = OnlineProblem.from_model(model, st)
    assert p.p == 4 and p.m == 2
    ref = CvxpyClarabelSolver(p)
    solver = InteriorPointSolver(p)
    rng = np.random.default_rng(5)
    xs0 = p.scaling.x_to_scaled(X0)
    for scale in (1.0, 0.5, 0.1):
        xs = scale * xs0 + 0.05 * rng.normal(size=3)
        Fs = 0.1 * rng.normal(size=(2, 3))
        _check_against_reference(p, solver, xs, Fs, ref)


def test_clarabel_direct_agrees_with_reference(prob):
    assert np.allclose(svec_upper(np.array([[1.0, 2.0], [2.0, 3.0]])),
                       [1.0, 2.0 * np.sqrt(2.0), 3.0])
    solver = ClarabelDirectSolver(prob)
    ref = CvxpyClarabelSolver(prob)
    xs0 = prob.scaling.x_to_scaled(X0)
    for xs, Fs in [(xs0, np.zeros((1, 3))), (0.3 * xs0, np.array([[-0.4, -1.7, 0.0]])),
                   (3.0 * xs0, np.zeros((1, 3)))]:
        rr = ref.solve(xs, Fs)
        r = solver.solve(xs, Fs)
        if rr.status == "infeasible":
            assert r.status == "infeasible"
            continue
        assert r.status in ("optimal", "optimal_inaccurate")
        assert abs(r.z[-2] - rr.z[-2]) <= GAMMA_RTOL * abs(rr.z[-2])
    assert solver.rebuilds == 1      # b is updated in place after the first build


def test_bench_structure(prob):
    from camt_mpc.study.bench import format_bench_table, run_bench
    xs0 = prob.scaling.x_to_scaled(X0)
    problems = [(xs0, np.zeros((1, 3))), (0.5 * xs0, np.array([[-0.4, -1.7, 0.0]]))]
    res = run_bench(prob, problems, paths=["reference", "ipm"])
    assert set(res["paths"]) == {"reference", "ipm"}
    for r in res["paths"].values():
        assert set(["median_ms", "p90_ms", "p99_ms", "max_ms", "failures", "max_violation",
                    "max_gamma_rel_err"]) <= set(r)
    assert res["paths"]["ipm"]["failures"] == 0
    # the speed-up is the ratio of the two medians (its size is a benchmark's, not a test's)
    ref_med, ipm_med = res["paths"]["reference"]["median_ms"], res["paths"]["ipm"]["median_ms"]
    assert res["n_problems"] == 2 and ref_med > 0 and ipm_med > 0
    assert res["speedup_median"] == pytest.approx(ref_med / ipm_med)
    assert "ipm" in format_bench_table(res)


def test_warmup_function_and_dataclass_replace(prob):
    """warmup() compiles the kernel and leaves no warm-start state behind (the next solve
    is cold: no warm start counted); a replaced problem solves."""
    assert np.isfinite(warmup(prob))
    s = InteriorPointSolver(prob)
    s.warmup()          # its own solves (cold, then warm) are counted by the solver
    assert s._prev is None
    warm_before = sum(s.n_warm_starts.values())
    s.solve(0.5 * prob.scaling.x_to_scaled(X0), np.zeros((1, 3)))
    assert sum(s.n_warm_starts.values()) == warm_before and s.last_info["warm"] == 0.0
    p2 = dataclasses.replace(prob)
    assert InteriorPointSolver(p2).solve(np.zeros(3), np.zeros((1, 3))).status == "optimal"


@pytest.fixture(scope="module")
def scenario_prob() -> OnlineProblem:
    from camt_mpc.sim.closed_loop import build
    from camt_mpc.sim.config import load_scenario
    from camt_mpc.study.reproduce import paper_box
    setup = build(paper_box(load_scenario("scenario1")))    # recorded with the paper's box
    return OnlineProblem.from_model(setup.model, setup.online_settings())


def test_recorded_post_step_sequence(scenario_prob):
    """Warm-started replay of the recorded post-step problems: infeasible where the reference
    is infeasible, otherwise a verified optimal point; on the near-infeasible step 704 a
    verified point at full or relaxed accuracy (the reference's own status there is
    optimal_inaccurate) whose gamma is the reference's to 1e-4, and cold a plain optimum."""
    prob = scenario_prob
    ref = CvxpyClarabelSolver(prob)
    solver = InteriorPointSolver(prob)
    statuses = {}
    for k, xs, Fs in RECORDED:
        xs, Fs = np.asarray(xs), np.asarray(Fs)[None, :]
        rr = ref.solve(xs, Fs)
        r = solver.solve(xs, Fs)
        statuses[k] = r.status
        if rr.status == "infeasible":
            assert r.status == "infeasible" and r.z is None, k
            continue
        if k == 704:    # near-infeasible: the warm start ends at the relaxed acceptance
            assert r.status in ("optimal", "optimal_inaccurate"), (k, r.status)
        else:
            assert r.status == "optimal", (k, r.status)
        assert verify(prob, xs, Fs, r.z).ok, k
        rtol = GAMMA_RTOL if rr.status == "optimal" else 1e-4
        assert abs(r.z[-2] - rr.z[-2]) <= rtol * abs(rr.z[-2]), (k, r.z[-2], rr.z[-2])
    assert [k for k, st in statuses.items() if st == "infeasible"] == [700, 701, 702, 703]
    # the near-infeasible problem also cold, and with a budget too small for it
    k, xs, Fs = RECORDED[6]
    assert k == 704
    xs, Fs = np.asarray(xs), np.asarray(Fs)[None, :]
    cold = InteriorPointSolver(prob, warm_start=False)
    r = cold.solve(xs, Fs)
    assert r.status == "optimal" and verify(prob, xs, Fs, r.z).ok
    assert cold.last_info["reduced"] in (0.0, 1.0)
    # with a budget smaller than its solve (an injected clock that reads 1 ms per call)
    tight = InteriorPointSolver(prob, warm_start=False, time_budget_s=2e-4)
    tight.clock = FakeClock(1e12, step=1e-3)
    r = tight.solve(xs, Fs)
    assert r.status == "time_limit" and r.z is None


def _farkas_radius(prob, xs, Fs, W) -> float:
    """The radius 1 / ||g|| within which the Farkas certificate W excludes every point, checked
    from the dense LMI form (not the solver's checker): every W_b >= 0, sum_b <F0_b, W_b> = -1,
    g_i = sum_b <F_b[i], W_b>."""
    F0, Fi = prob.lmi_form(xs, Fs)
    h, g, at = 0.0, np.zeros(prob.n_vars), 0
    for F0b, Fib in zip(F0, Fi, strict=True):
        s = F0b.shape[0]
        Wb = W[at:at + s * s].reshape(s, s)
        at += s * s
        assert np.allclose(Wb, Wb.T, atol=1e-12)
        assert np.linalg.eigvalsh(Wb)[0] >= -1e-12 * max(1.0, np.abs(Wb).max())
        h += float(np.sum(F0b * Wb))
        g += np.einsum("ijk,jk->i", Fib, Wb)
    assert at == W.size
    assert h == pytest.approx(-1.0, rel=1e-9)
    return 1.0 / np.linalg.norm(g)


def test_infeasibility_certificate(scenario_prob):
    """The Farkas certificate behind "infeasible" on a recorded post-step problem, checked
    from the dense LMI form (not the solver's checker): every W_b >= 0, sum_b <F0_b, W_b> = -1
    and g_i = sum_b <F_b[i], W_b> so small that no point with ||z|| < 1/||g|| is feasible;
    the reported radius is that bound less a rounding allowance."""
    prob = scenario_prob
    k, xs, Fs = RECORDED[2]
    assert k == 700
    xs, Fs = np.asarray(xs), np.asarray(Fs)[None, :]
    solver = InteriorPointSolver(prob, warm_start=False)
    r = solver.solve(xs, Fs)
    assert r.status == "infeasible"
    radius = _farkas_radius(prob, xs, Fs, r.certificate.W)
    assert radius >= solver.tol.ipm.plain_radius
    # the reported radius is this bound less the rounding allowance (a few per cent here)
    assert 0.5 * radius <= r.radius <= radius


def test_warm_start_policy(prob):
    """warm_weight_for: the light blend after a quick solve on nearly the same data, the jump
    blend after a data jump, the standard blend after a slow solve or with adaptive_warm off;
    the counters follow, and every answer is the reference's."""
    tol = dataclasses.replace(DEFAULT_TOLERANCES, ipm=dataclasses.replace(
        DEFAULT_TOLERANCES.ipm, warm_light_max_iter=8))   # a warm solve takes 7 here
    ipm = InteriorPointSolver(prob, tol)
    xs = 0.3 * prob.scaling.x_to_scaled(X0)
    Fs = np.array([[-0.4, -1.7, 0.0]])
    ref = CvxpyClarabelSolver(prob)
    _check_against_reference(prob, ipm, xs, Fs, ref)                      # cold: slow
    H0 = ipm._h0(1.001 * xs, Fs)
    assert ipm.warm_weight_for(H0) == (ipm.warm_weight, "standard")
    _check_against_reference(prob, ipm, 1.0005 * xs, Fs, ref)             # standard: quick
    assert ipm.n_warm_starts == {"standard": 1, "light": 0, "jump": 0}
    assert ipm.warm_weight_for(H0) == (ipm.tol.ipm.warm_weight_light, "light")
    assert ipm.warm_weight_for(ipm._h0(3.0 * xs, Fs))[1] == "jump"
    r, _ = _check_against_reference(prob, ipm, 1.001 * xs, Fs, ref)
    assert ipm.n_warm_starts["light"] == 1 and ipm.last_info["warm_weight"] > 0.999999
    assert r.iterations <= ipm.tol.ipm.warm_light_max_iter
    ipm._prev = (*ipm._prev[:4], ipm.tol.ipm.warm_light_max_iter + 1)     # as after a slow solve
    assert ipm.warm_weight_for(H0) == (ipm.warm_weight, "standard")
    _check_against_reference(prob, ipm, 3.0 * xs, Fs, ref)
    assert ipm.n_warm_starts["jump"] == 1
    fixed = InteriorPointSolver(prob, adaptive_warm=False)
    fixed.solve(xs, Fs)
    assert fixed.warm_weight_for(H0) == (fixed.warm_weight, "standard")


def test_warm_iteration_limit_then_cold(prob):
    """A warm start that has not converged within warm_max_iter is given up and the solve
    repeated cold (counted); the answer is still the verified optimum."""
    tol = dataclasses.replace(DEFAULT_TOLERANCES, ipm=dataclasses.replace(
        DEFAULT_TOLERANCES.ipm, warm_max_iter=1))
    ipm = InteriorPointSolver(prob, tol)
    xs = 0.3 * prob.scaling.x_to_scaled(X0)
    Fs = np.array([[-0.4, -1.7, 0.0]])
    ipm.solve(xs, Fs)
    r, _ = _check_against_reference(prob, ipm, 0.5 * xs, Fs)
    assert ipm.n_cold_retries == 1 and r.iterations > 2


@pytest.mark.parametrize("field, value", [("warm_weight_light", 1.0), ("warm_weight_jump", -0.1),
                                          ("warm_jump_rel", 0.0), ("warm_light_max_iter", -1),
                                          ("warm_light_max_iter", True), ("warm_max_iter", 0),
                                          ("warm_max_iter", 2.5), ("warm_max_iter", True)])
def test_warm_settings_are_checked(field, value):
    from camt_mpc.settings import IPMSettings
    with pytest.raises(ValueError, match=field):
        IPMSettings(**{field: value})


def test_light_warm_starts_in_the_closed_loop():
    """Scenario 1 with the tailored solver: most samples start light and take few iterations
    (median 4 with gamma* to the default relative gap 1e-7, 2 with 1e-5: ``python
    benchmarks/bench_warm_start.py --no-fixed --gamma-star-rel-tol 1e-5``); no warm start is
    repeated cold."""
    from camt_mpc.sim.closed_loop import build, simulate
    from camt_mpc.sim.config import load_scenario
    setup = build(load_scenario("scenario1"))
    ctrl = setup.make_controller("proposed", "ipm")
    simulate(setup, ctrl)
    solver = ctrl._attempts[0].solver
    its = [r.iterations for r in ctrl.records if r.branch == "solved"]
    assert solver.n_warm_starts["light"] > 0.6 * len(its)
    assert np.median(its) <= 4 and solver.n_cold_retries == 0
