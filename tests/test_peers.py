"""Peer controllers (LQR, speed PI, linear MPC, NMPC + EKF) behind the controller interface."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import osqp
import pytest

from camt_mpc.control.mpc import Branch
from camt_mpc.control.peers import (
    ExtendedKalmanFilter,
    LinearMPC,
    NonlinearMPC,
    ObserverLQR,
    SpeedPI,
    default_decay_rate,
)
from camt_mpc.control.peers.linear_mpc import osqp_status
from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import steady_state
from camt_mpc.model.plant import rhs_with_conditions
from camt_mpc.online.solvers import SolverStatus
from camt_mpc.sim.closed_loop import CONTROLLER_KINDS, build, simulate
from camt_mpc.sim.config import load_scenario

L_W, R_W = np.diag([4e-4, 4e-2, 1e4]), np.array([[1e-4]])


def _short(name: str, t_end: float):
    cfg = load_scenario(name)
    return build(replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end)))


@pytest.fixture(scope="module")
def s1():
    return _short("scenario1", 1.5)


def _peer(setup, cls, **kw):
    """A peer built from the scenario as make_controller does, with overrides."""
    cfg, c, st = setup.config, setup.config.controller, setup.online_settings()
    sigma = default_decay_rate(cfg.vehicle, c.u_max, c.state_scale[1])
    if cls is LinearMPC:
        return LinearMPC(setup.model, setup.observer, cfg.reference, st.L_weight, st.R_weight,
                         c.T, c.u_max, c.state_scale, sigma, **kw)
    return NonlinearMPC(cfg.vehicle, cfg.road.nominal, setup.model, cfg.reference, st.L_weight,
                        st.R_weight, c.T, c.u_max, c.state_scale, sigma,
                        np.array(cfg.initial.estimate), **kw)


def _settling(res) -> float:
    return res.metrics()["settling_time_wheel_speed_s"]


# ----------------------------------------------------------------------------- LQR
def test_lqr_gain_stabilises_the_euler_model(paper_model):
    lqr = ObserverLQR(paper_model, L_W, R_W, 0.01, 100.0)
    for A in paper_model.A_vertices:
        Ad = np.eye(3) + 0.01 * A
        rho = np.max(np.abs(np.linalg.eigvals(Ad + 0.01 * paper_model.B @ lqr.K)))
        assert rho < 1.0
    assert abs(lqr.control(0, 0.0, np.array([0.0, 0.0, 1.0]), np.zeros(3))[0]) == 100.0
    assert lqr.control(0, 0.0, np.array([np.nan, 0.0, 0.0]), np.zeros(3))[0] == 0.0
    assert lqr.nan_guard_count == 1


def test_plain_lqr_slow_pole_is_the_twist_weight_price_of_acceleration(paper_model):
    """The diagnosis of the module docstring: sqrt(q_v / L33) k_f / J_v is the rigid-body pole
    of the plain LQR; the prescribed decay rate puts every pole inside exp(-sigma T)."""
    from camt_mpc.study.reproduce import paper_box
    setup = build(paper_box(load_scenario("scenario1")))     # the paper's box, centre theta = 0
    v = setup.config.vehicle
    Ad = np.eye(3) + 0.01 * setup.model.A(0.0)
    plain = ObserverLQR(setup.model, L_W, R_W, 0.01, 100.0)
    slow = np.min(-np.log(np.abs(np.linalg.eigvals(Ad + 0.01 * setup.model.B @ plain.K))) / 0.01)
    q_v = L_W[0, 0] * v.i**2 + L_W[1, 1]
    assert slow == pytest.approx(math.sqrt(q_v / L_W[2, 2]) * v.k_f / v.J_v, rel=0.02)
    sigma = default_decay_rate(v, 100.0, 5.0)
    assert sigma == pytest.approx(2.92, abs=0.01)
    fixed = ObserverLQR(setup.model, L_W, R_W, 0.01, 100.0, decay_rate=sigma)
    for th in (-0.58, 0.0, 0.58, 0.81):
        Ad_th = np.eye(3) + 0.01 * setup.model.A(th)
        mags = np.abs(np.linalg.eigvals(Ad_th + 0.01 * setup.model.B @ fixed.K))
        assert np.max(mags) < math.exp(-sigma * 0.01) + 1e-4


@pytest.mark.slow
def test_lqr_settles_in_scenario1(s1):
    assert _settling(simulate(s1, "lqr")) < 1.0


@pytest.mark.slow
def test_lqr_settles_after_the_step_of_scenario2():
    res = simulate(_short("scenario2", 3.2), "lqr")
    assert _settling(res) < 1.0                 # measured from the step at t = 2 s
    assert res.metrics()["final_abs_wheel_speed_err"] < 0.1


# ----------------------------------------------------------------------------- linear MPC
@pytest.mark.slow
def test_linear_mpc_settles_and_every_qp_is_solved(s1):
    res = simulate(s1, "linear-mpc")
    m = res.metrics()
    assert m["settling_time_wheel_speed_s"] < 1.0
    assert m["mpc_solved_steps"] == m["mpc_steps"] == 150
    assert m["mpc_fallback_steps"] == 0
    assert m["max_abs_u_Nm"] <= 100.0 + 1e-9


def test_linear_mpc_equals_the_lqr_when_unconstrained(s1):
    """With the DARE terminal weight the unconstrained MPC is the LQR peer."""
    mpc = _peer(s1, LinearMPC, ltv=False)
    lqr = s1.make_controller("lqr")
    x = np.array([0.2, 0.1, 1e-4])                   # |u| ~ 14 N m, inside |u| <= u_max
    u = mpc.control(0, 0.0, x, x)[0]
    # the QP itself answered (the fallback is this very LQR gain, so it must not decide)
    assert mpc.records[-1].branch == Branch.SOLVED
    assert mpc.records[-1].status == SolverStatus.OPTIMAL and mpc.fallback_count == 0
    assert abs(u) > 5.0
    assert u == pytest.approx((lqr.K @ x)[0], rel=2e-3)


def test_linear_mpc_forced_failure_falls_back_to_the_shifted_plan_and_counts(s1):
    mpc = _peer(s1, LinearMPC)
    x = np.array([-40.0, -4.0, 0.01])
    u0 = mpc.control(0, 0.0, x, x)[0]
    plan = mpc._plan_u.copy()
    assert mpc.records[-1].branch == Branch.SOLVED and abs(u0) <= 100.0
    mpc._solver.update_settings(max_iter=1, eps_abs=1e-12, eps_rel=1e-12)
    u1 = mpc.control(1, 0.01, x * 0.9, x * 0.9)[0]
    assert mpc.fallback_count == 1
    assert mpc.records[-1].branch == Branch.FALLBACK
    assert mpc.records[-1].status == SolverStatus.MAX_ITER
    assert u1 == pytest.approx(plan[1] * 100.0)
    fresh = _peer(s1, LinearMPC, osqp_settings={"max_iter": 1, "eps_abs": 1e-12,
                                                "eps_rel": 1e-12})
    u = fresh.control(0, 0.0, x, x)[0]        # no plan yet: the LQR gain, saturated
    assert u == pytest.approx(float(np.clip(fresh.K_fallback @ x, -100.0, 100.0)[0]))
    assert fresh.fallback_count == 1 and fresh.status_counts["max_iter"] == 1


def test_osqp_status_map():
    assert osqp_status(int(osqp.SolverStatus.OSQP_SOLVED)) == SolverStatus.OPTIMAL
    assert osqp_status(int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE)) == SolverStatus.INFEASIBLE
    assert osqp_status(int(osqp.SolverStatus.OSQP_NON_CVX)) == SolverStatus.NUMERICAL_ERROR
    assert osqp_status(-12345) == SolverStatus.NUMERICAL_ERROR


# ----------------------------------------------------------------------------- NMPC + EKF
@pytest.mark.slow
def test_nmpc_settles_and_every_nlp_is_solved(s1):
    res = simulate(s1, "nmpc")
    m = res.metrics()
    assert m["settling_time_wheel_speed_s"] < 1.0
    assert m["mpc_solved_steps"] == m["mpc_steps"] == 150
    assert m["max_abs_u_Nm"] <= 100.0 + 1e-9
    assert res.info["estimator"] == "ekf"


def test_nmpc_forced_failure_falls_back_and_counts(s1):
    nm = _peer(s1, NonlinearMPC, ipopt_options={"max_iter": 1})
    x = np.array([-40.0, -4.0, 0.01])
    u = nm.control(0, 0.0, np.zeros(3), x)[0]
    assert nm.fallback_count == 1 and nm.records[-1].branch == Branch.FALLBACK
    assert nm.status_counts["Maximum_Iterations_Exceeded"] == 1
    assert nm.records[-1].status == SolverStatus.MAX_ITER
    assert abs(u) <= 100.0 and np.isfinite(u)
    # a solver that raises (CasADi evaluation error) is a counted fallback, not a crash
    ok = _peer(s1, NonlinearMPC)
    ok.control(0, 0.0, np.zeros(3), x)
    assert ok.records[-1].branch == Branch.SOLVED
    plan_u1 = ok._w_prev[3 * ok.N + 1]

    def broken(**kwargs):
        raise RuntimeError("Error in Function::call for 'nmpc'")

    ok._solver = broken
    u1 = ok.control(1, 0.01, np.zeros(3), x)[0]
    assert ok.fallback_count == 1 and ok.records[-1].status == SolverStatus.NUMERICAL_ERROR
    d = ok.ekf.s[3]
    ss = steady_state(s1.config.vehicle, s1.config.road.nominal, 18.0)
    expected = ss.T_m + d / s1.config.vehicle.i + 100.0 * plan_u1 - ss.T_m
    assert u1 == pytest.approx(float(np.clip(expected, -100.0, 100.0)))


def test_nmpc_reads_only_the_measurement(s1):
    """NaN everywhere but x[1] = y (and the LPV estimate): the NMPC and its EKF still solve."""
    nm = _peer(s1, NonlinearMPC)
    u = nm.control(0, 0.0, np.full(3, np.nan), np.array([np.nan, -4.0, np.nan]))[0]
    assert np.isfinite(u) and nm.records[-1].branch == Branch.SOLVED
    assert nm.ekf.s[1] == pytest.approx(14.0, abs=0.01)         # y = -4 + 18 rad/s


def test_nmpc_twist_bound_is_respected_by_the_plan(s1):
    nm = _peer(s1, NonlinearMPC, twist_bound=0.05)
    x = np.array([-40.0, -4.0, 0.0])
    nm.control(0, 0.0, np.zeros(3), x)
    assert nm.records[-1].branch == Branch.SOLVED
    twist = nm._w_prev[2:3 * nm.N:3] * s1.config.controller.state_scale[2]
    assert np.max(np.abs(twist)) <= 0.05 + 1e-6
    with pytest.raises(ConfigError):
        _peer(s1, NonlinearMPC, twist_bound=-1.0)


def test_ekf_converges_from_a_wrong_estimate_and_learns_the_drag_change():
    """Open loop, constant T_m*, scenario 1 road (k_a changes at t = 1 s, unknown to the EKF)."""
    cfg = load_scenario("scenario1")
    v, road = cfg.vehicle, cfg.road
    ss = steady_state(v, road.nominal, 18.0)
    ekf = ExtendedKalmanFilter(v, road.nominal, 0.01, np.concatenate([ss.z, [0.0]]))
    z, dt = np.array([200.0, 13.0, 0.0]), 0.001
    for k in range(250):
        if k:
            ekf.predict(ss.T_m)
        ekf.update(z[1])
        if k == 0:
            assert abs(ekf.s[0] - z[0]) > 40.0                # the prior is 49 rad/s off
        for j in range(10):
            cond = road.at(k * 0.01 + (j + 0.5) * dt)
            f = lambda zz, c=cond: rhs_with_conditions(v, c, zz, ss.T_m)  # noqa: E731
            k1 = f(z)
            k2 = f(z + 0.5 * dt * k1)
            k3 = f(z + 0.5 * dt * k2)
            k4 = f(z + dt * k3)
            z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    d_true = (v.k_a(road.at(2.5)) - v.k_a(road.nominal)) * z[1] ** 2
    assert abs(ekf.s[0] - z[0]) < 0.2                  # from 49 rad/s
    assert abs(ekf.s[1] - z[1]) < 0.01
    assert abs(ekf.s[2] - z[2]) < 1e-4
    assert abs(ekf.s[3] - d_true) < 0.1 * d_true, (ekf.s[3], d_true)
    assert np.all(np.linalg.eigvalsh(ekf.P) > 0)


def test_ekf_rejects_bad_covariances():
    cfg = load_scenario("scenario1")
    with pytest.raises(ConfigError, match="Q_ekf"):
        ExtendedKalmanFilter(cfg.vehicle, cfg.road.nominal, 0.01, np.zeros(4),
                             Q=-np.eye(4))


# ----------------------------------------------------------------------------- registry, PI
def test_new_kinds_are_registered(s1):
    assert {"linear-mpc", "nmpc"} <= set(CONTROLLER_KINDS)
    lm, nm = s1.make_controller("linear-mpc"), s1.make_controller("nmpc")
    assert isinstance(lm, LinearMPC) and lm.estimator == "lpv-observer (28)"
    assert isinstance(nm, NonlinearMPC) and nm.estimator == "ekf"
    assert lm.period_s == nm.period_s == 0.01 and lm.u_max == nm.u_max == 100.0


@pytest.mark.slow
def test_pi_settles_in_scenario1():
    assert _settling(simulate(_short("scenario1", 2.5), "pi")) < 2.0


@pytest.mark.slow
def test_pi_removes_the_offset_a_grade_causes():
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=4.0))
    road = cfg.road.segments
    hill = replace(road[1][1], grade_rad=0.01)        # 1 % grade after t = 1 s, unknown to both
    cfg = replace(cfg, road=type(cfg.road)(((0.0, road[0][1]), (1.0, hill))))
    setup = build(cfg)
    pi = simulate(setup, "pi").metrics()
    prop = simulate(setup, "proposed", solver="ipm").metrics()
    assert pi["final_abs_wheel_speed_err"] < 0.05
    assert prop["final_abs_wheel_speed_err"] > 2 * pi["final_abs_wheel_speed_err"]


def test_unknown_controller_kind():
    setup = build(load_scenario("scenario1"))
    with pytest.raises(ConfigError, match="controller"):
        setup.make_controller("fuzzy")
    with pytest.raises(ConfigError):
        SpeedPI(setup.config.vehicle, 0.01, 100.0, omega_n=-1.0)
    with pytest.raises(ConfigError):
        _peer(setup, LinearMPC, horizon=0)
