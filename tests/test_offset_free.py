"""The offset-free controller ``proposed-of``: augmented design, disturbance estimate, offset,
bad configurations (docs/paper-notes.md, "Offset-free tracking")."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from lti_checks import hinf_below

from camt_mpc.control.observer import LPVObserver
from camt_mpc.control.offset_free import OffsetFreeMPC
from camt_mpc.design.augmented import (
    augment,
    certificate_of3,
    closed_loop_matrices,
    closed_loop_poles,
)
from camt_mpc.design.theorem2_augmented import DEFAULT_POLE_DISK, theorem2_augmented
from camt_mpc.errors import ConfigError
from camt_mpc.sim.closed_loop import CONTROLLER_KINDS, build, simulate
from camt_mpc.sim.config import load_scenario


def grade_scenario(grade: float, t_end: float, base: str = "scenario2"):
    """``base`` with a grade of ``grade`` (rad) from t = 1 s (with the aerodynamic change of
    (52)), run for ``t_end`` s."""
    cfg = load_scenario(base)
    return replace(cfg, name="grade-step", road=cfg.road.with_grade(grade, from_s=1.0),
                   simulation=replace(cfg.simulation, t_end_s=t_end))


@pytest.fixture(scope="module")
def setup2():
    return build(load_scenario("scenario2"))


@pytest.fixture(scope="module")
def ctrl(setup2):
    return setup2.make_controller("proposed-of")


def test_registered():
    assert "proposed-of" in CONTROLLER_KINDS


def test_augmented_design_is_certified(setup2, ctrl):
    aug, des = ctrl.aug, ctrl.design
    v = setup2.config.vehicle
    # target maps of the CAMT: phi* + d/k_f and T_m* + d/i, whatever theta
    np.testing.assert_allclose(aug.N_s.ravel(), [0.0, 0.0, 1.0 / v.k_f], atol=1e-15)
    np.testing.assert_allclose(aug.N_u.ravel(), [1.0 / v.i], rtol=1e-12)
    for A in setup2.model.A_vertices:
        np.testing.assert_allclose(A @ aug.N_s + setup2.model.B @ aug.N_u + aug.E_d, 0,
                                   atol=1e-12)
    assert des.certified
    assert des.certificate_max_eig.shape == (2, 2)
    assert np.all(des.certificate_max_eig < 0) and des.p_min_eig > 0
    # independent of the LMI certificate (certificate_of3): the Hamiltonian test of every
    # vertex pair's loop (OF3) says it is stable with an L2 gain below gamma (the bounded-real
    # lemma's conclusion, by another theorem; the gain is similarity-invariant, so the LMI's
    # scaling does not enter)
    for i in range(setup2.model.p):
        for j in range(setup2.model.p):
            A, E, C = closed_loop_matrices(aug, i, j, des.F, des.L[j], *des.weights)
            assert hinf_below(A, E, C, des.gamma), (i, j)
    q, r = DEFAULT_POLE_DISK
    poles = closed_loop_poles(aug, des.F, des.L)
    assert np.all(poles.real < 0) and np.all(np.abs(poles + q) < r)
    assert np.all(des.observer_poles().real < 0)
    assert np.all(des.L[:, 3, 0] < 0)   # a speed deficit means more load


def test_certificate_rejects_wrong_gains(ctrl):
    des = ctrl.design
    bad = des.L.copy()
    bad[:, 3, 0] *= -1.0   # the disturbance gain with the wrong sign
    cert, _, _ = certificate_of3(des.aug, des.F, bad, des.P, des.gamma, scale=des.state_scale,
                                 weights=des.weights)
    assert np.max(cert) > 0


def test_disturbance_estimate_converges_to_known_load(setup2, ctrl):
    """Linear error model at a fixed theta, constant input, constant load d = 25 N m: the
    augmented observer (28) must estimate exactly that load and the state it causes."""
    model = setup2.model
    obs = ctrl.own_observer
    w_ref = 18.0
    theta = obs.k_a_nominal * 2.0 * w_ref      # thetahat = theta at y = 0 ... and near it
    A = model.A(theta)
    d, u = 25.0, np.array([3.0])
    x_inf = np.linalg.solve(A, -(model.B @ u + model.E[:, 0] * d))   # the known steady state
    x, xa, dt = x_inf.copy(), np.zeros(4), 1e-3
    for _ in range(int(4.0 / dt)):            # RK4 on the observer with the exact y
        y = np.array([x[1]])

        def f(z, y=y):
            return obs.rhs(z, u, y, w_ref)

        k1 = f(xa)
        k2 = f(xa + 0.5 * dt * k1)
        k3 = f(xa + 0.5 * dt * k2)
        k4 = f(xa + dt * k3)
        xa = xa + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(xa[3] - d) < 1e-3 * d
    np.testing.assert_allclose(xa[:3], x_inf, rtol=1e-4, atol=1e-6)


@pytest.mark.slow
def test_offset_vanishes_on_grade_step():
    cfg = grade_scenario(0.02, 4.0)
    setup = build(cfg)
    v, road = cfg.vehicle, cfg.road
    res_of = simulate(setup, "proposed-of")
    res_p = simulate(setup, "proposed")
    m_of, m_p = res_of.metrics(), res_p.metrics()
    assert m_p["final_abs_wheel_speed_err"] > 0.1            # the paper's law keeps an offset
    assert m_of["final_abs_wheel_speed_err"] < 0.02           # the offset-free one does not
    assert m_of["mpc_fallback_steps"] == 0
    # the estimate is the true extra load: grade and aerodynamic change at 25 rad/s
    true_d = (v.w_load(road.at(3.9)) - v.w_load(road.nominal)
              + (v.k_a(road.at(3.9)) - v.k_a(road.nominal)) * 25.0**2)
    assert math.isclose(res_of.info["offset_free"]["dhat_final_Nm"], true_d, rel_tol=2e-3)
    assert not res_of.info["offset_free"]["target_saturated_final"]
    assert not any("input bound" in w for w in res_of.warnings())


def test_load_beyond_input_bound_is_counted_and_warned():
    cfg = grade_scenario(0.6, 2.0, base="scenario1")  # ~1650 N m: > i u_max
    res = simulate(build(cfg), "proposed-of")
    info = res.info["offset_free"]
    assert info["target_saturated_final"] and info["target_saturated_steps"] > 0
    assert any("beyond what the input bound can hold" in w for w in res.warnings())
    assert np.all(np.abs(res.data["u"]) <= 100.0 + 1e-9)


def test_unobservable_augmentation_is_a_config_error(setup2):
    model = setup2.model
    with pytest.raises(ConfigError, match="offset_free.disturbance.*unobservable"):
        augment(model, np.hstack([model.E, model.B]))      # 2 loads, 1 measurement
    # a load that a state in ker C balances exactly: A e1 + E_d = 0, C e1 = 0
    E_bad = -model.A_vertices[0][:, [0]]
    with pytest.raises(ConfigError, match=r"rank \[\[A_1, E_d\], \[C, 0\]\]"):
        augment(model, E_bad)
    with pytest.raises(ConfigError, match="offset_free.disturbance"):
        augment(model, np.array([np.nan, 1.0, 0.0]))


def test_bad_design_options_are_config_errors(setup2, ctrl):
    with pytest.raises(ConfigError, match="offset_free.F"):
        theorem2_augmented(ctrl.aug, np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="offset_free.pole_disk"):
        theorem2_augmented(ctrl.aug, ctrl.design.F, pole_disk=(1.0, 5.0))
    with pytest.raises(ConfigError, match="offset_free.target_limit"):
        OffsetFreeMPC(ctrl.mpc, 0.5, design=ctrl.design, target_limit=1.5)


def test_plain_observer_unchanged(setup2, ctrl):
    """``proposed`` keeps the scenario's observer; only ``proposed-of`` brings its own."""
    assert isinstance(ctrl.own_observer, LPVObserver)
    assert ctrl.own_observer.model.n == 4
    assert getattr(setup2.make_controller("proposed"), "own_observer", None) is None
