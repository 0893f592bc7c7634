"""Parameters, plant, LPV error model: validation and exactness (issue 2, items 2-5)."""

from __future__ import annotations

import numpy as np
import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import (
    ParameterBox,
    PolytopicErrorModel,
    discretize_euler,
    discretize_zoh,
    envelope_box,
    error_matrices,
    printed_a11,
    steady_state,
    theta_hat,
)
from camt_mpc.model.params import RoadConditions, RoadSchedule, VehicleParams
from camt_mpc.model.plant import CAMTPlant, rhs_with_conditions

VEH = VehicleParams()
ROAD0 = RoadConditions()
ROAD1 = RoadConditions(rho_air=1.4, C_d=0.4, A_f=2.6)


def test_derived_constants_match_note():
    assert VEH.i == pytest.approx(13.85393, rel=1e-6)
    assert VEH.J_mg == pytest.approx(0.016163, rel=1e-4)
    assert VEH.J_v == pytest.approx(91.763, rel=1e-5)
    assert VEH.k_a(ROAD0) == pytest.approx(0.010783, rel=1e-4)
    assert VEH.k_a(ROAD1) / VEH.k_a(ROAD0) == pytest.approx(1.498, rel=1e-3)
    assert VEH.w_load(ROAD0) == pytest.approx(45.24, rel=1e-3)


@pytest.mark.parametrize("field,value", [
    ("k_f", -6000.0),          # non-positive stiffness
    ("m_v", 0.0),              # zero mass
    ("J_m", float("nan")),     # NaN
    ("r_w", float("inf")),     # inf
    ("i_g", "3.7"),            # wrong type
    ("c_f", True),             # bool is not a number
])
def test_vehicle_validation_names_field(field, value):
    with pytest.raises(ConfigError) as exc:
        VehicleParams.from_dict({field: value})
    assert exc.value.field == f"vehicle.{field}"
    assert repr(value) in str(exc.value)


def test_unknown_key_and_road_validation():
    with pytest.raises(ConfigError, match="vehicle.kf"):
        VehicleParams.from_dict({"kf": 1.0})
    with pytest.raises(ConfigError, match="road.C_r"):
        RoadConditions.from_dict({"C_r": -0.1})
    with pytest.raises(ConfigError, match="road.grade_rad"):
        RoadConditions.from_dict({"grade_rad": 2.0})
    with pytest.raises(ConfigError, match="t_start_s"):
        RoadSchedule.from_list([{"t_start_s": 0.0}, {"t_start_s": 0.0}])


def test_road_schedule_inherits_and_switches():
    sched = RoadSchedule.from_list([{"t_start_s": 0.0, "C_r": 0.02}, {"t_start_s": 1.0,
                                                                      "rho_air": 1.4}])
    assert sched.at(0.999).rho_air == 1.2
    assert sched.at(1.0).rho_air == 1.4
    assert sched.at(1.0).C_r == 0.02  # inherited
    assert sched.switch_times == (1.0,)


def test_steady_state_is_equilibrium_with_corrected_phi():
    for w_ref in (13.0, 18.0, 25.0):
        ss = steady_state(VEH, ROAD0, w_ref)
        assert np.allclose(rhs_with_conditions(VEH, ROAD0, ss.z, ss.T_m), 0.0, atol=1e-10)
        # E2: the printed phi* (without w*/k_f) is not an equilibrium
        z_printed = ss.z.copy()
        z_printed[2] = VEH.k_a(ROAD0) * w_ref**2 / VEH.k_f
        assert abs(rhs_with_conditions(VEH, ROAD0, z_printed, ss.T_m)[0]) > 1.0


def test_error_model_is_exact_on_random_states():
    A0, A_th, B, E, _ = error_matrices(VEH)
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(200):
        w_ref = rng.uniform(5, 30)
        road = RoadConditions(rho_air=rng.uniform(1.0, 1.5), C_d=rng.uniform(0.2, 0.5),
                              A_f=rng.uniform(2.0, 3.0), C_r=rng.uniform(0, 0.03),
                              grade_rad=rng.uniform(-0.05, 0.05))
        ss = steady_state(VEH, road, w_ref)
        x = rng.normal(size=3) * np.array([50, 5, 0.01])
        x[1] = max(x[1], -w_ref + 0.1)  # forward driving
        u = rng.normal() * 100
        w_true = VEH.w_load(road) + rng.normal() * 20
        road_w = RoadConditions(road.rho_air, road.C_d, road.A_f, 0.0, 0.0)
        # plant with an arbitrary load w: emulate by a grade-free road plus the load term
        z = ss.z + x
        f = rhs_with_conditions(VEH, road_w, z, ss.T_m + u)
        f[1] -= w_true / VEH.J_v
        theta = VEH.k_a(road) * (2 * w_ref + x[1])
        lin = (A0 + theta * A_th) @ x + B[:, 0] * u + E[:, 0] * (w_true - ss.w_nominal)
        worst = max(worst, float(np.max(np.abs(f - lin) / (1 + np.abs(f)))))
    assert worst < 1e-10


def test_A_entries_match_finite_difference_jacobian():
    ss = steady_state(VEH, ROAD0, 18.0)
    A0, A_th, B, _, _ = error_matrices(VEH)
    A_ref = A0 + VEH.k_a(ROAD0) * 2 * 18.0 * A_th  # theta at x2 = 0
    J = np.zeros((3, 3))
    for j in range(3):
        h = 1e-6 * max(1.0, abs(ss.z[j]))
        dz = np.zeros(3)
        dz[j] = h
        fp = rhs_with_conditions(VEH, ROAD0, ss.z + dz, ss.T_m)
        fm = rhs_with_conditions(VEH, ROAD0, ss.z - dz, ss.T_m)
        J[:, j] = (fp - fm) / (2 * h)
    # the Jacobian's (2,2) entry is -(c_f + 2 k_a w*)/J_v; theta at x2=0 is 2 k_a w*: same
    assert np.allclose(J, A_ref, rtol=1e-6, atol=1e-8)
    dTm = 1e-3
    Bfd = (rhs_with_conditions(VEH, ROAD0, ss.z, ss.T_m + dTm)
           - rhs_with_conditions(VEH, ROAD0, ss.z, ss.T_m)) / dTm
    assert np.allclose(Bfd, B[:, 0], rtol=1e-8)


def test_vertex_eigenvalues_and_printed_a11():
    model = PolytopicErrorModel.from_vehicle(VEH, ParameterBox(-0.58, 0.58))
    ev = [np.sort_complex(np.linalg.eigvals(A)) for A in model.A_vertices]
    assert np.allclose(ev[0], [-11.487 - 43.184j, -11.487 + 43.184j, -0.298], atol=2e-3)
    assert ev[1][-1].real == pytest.approx(-0.310, abs=1e-3)
    assert model.A_vertices[0][0, 0] == pytest.approx(-22.8198, rel=1e-5)
    assert printed_a11(VEH) == pytest.approx(4.2585, rel=1e-4)
    A_printed = model.A_vertices[0].copy()
    A_printed[0, 0] = printed_a11(VEH)
    assert np.max(np.linalg.eigvals(A_printed).real) > 0  # printed model: open-loop unstable


def test_polytope_weights_reproduce_A_exactly():
    model = PolytopicErrorModel.from_vehicle(VEH, ParameterBox(-0.58, 0.58))
    for th in np.linspace(-0.58, 0.58, 13):
        w = model.box.weights(th)
        assert np.all(w >= 0) and w.sum() == pytest.approx(1.0)
        assert np.allclose(model.A_scheduled(th), model.A(th), atol=1e-12)
    assert model.box.weights(-0.58)[0] == pytest.approx(1.0)   # rho_1 = 1 at theta_lo
    assert np.allclose(model.box.weights(5.0), [0.0, 1.0])      # clipped (Fig. 2)


def test_multiparameter_box_general_p():
    box = ParameterBox([0.0, -1.0], [1.0, 1.0])
    assert box.p == 4
    A0 = np.diag([-1.0, -2.0])
    A_th = np.array([np.diag([0.5, 0.0]), np.array([[0.0, 1.0], [0.0, 0.0]])])
    model = PolytopicErrorModel.from_affine(A0, A_th, np.ones((2, 1)), np.ones((2, 1)),
                                            np.array([[1.0, 0.0]]), box)
    rng = np.random.default_rng(0)
    for _ in range(20):
        th = [rng.uniform(0, 1), rng.uniform(-1, 1)]
        assert np.allclose(model.A_scheduled(th), model.A(th))


def test_envelope_box_and_theta_hat():
    box = envelope_box(VEH, (10.0, 30.0), [ROAD0, ROAD1])
    assert box.lo[0] == pytest.approx(VEH.k_a(ROAD0) * 20.0)
    assert box.hi[0] == pytest.approx(VEH.k_a(ROAD1) * 60.0)
    paper = ParameterBox(-0.58, 0.58)
    assert theta_hat(0.0, 18.0, VEH.k_a(ROAD0), paper) == pytest.approx(0.3882, abs=1e-4)
    assert theta_hat(50.0, 25.0, VEH.k_a(ROAD0), paper) == 0.58
    with pytest.raises(ConfigError):
        ParameterBox(1.0, 0.0)


def test_discretisations():
    model = PolytopicErrorModel.from_vehicle(VEH, ParameterBox(-0.58, 0.58))
    rad = []
    for A in model.A_vertices:
        Ad, Bd = discretize_euler(A, model.B, 0.01)
        rad.append(sorted(np.abs(np.linalg.eigvals(Ad))))
        Az, Bz = discretize_zoh(A, model.B, 0.01)
        # ZOH is exact for a held input: compare with a fine RK4 integration
        x, u = np.array([1.0, 0.1, 1e-4]), 2.0
        h = 1e-5

        def f(s, A=A, u=u):
            return A @ s + model.B[:, 0] * u
        for _ in range(1000):
            k1 = f(x)
            k2 = f(x + h / 2 * k1)
            k3 = f(x + h / 2 * k2)
            k4 = f(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        x_zoh = Az @ np.array([1.0, 0.1, 1e-4]) + Bz[:, 0] * u
        assert np.allclose(x, x_zoh, rtol=1e-7, atol=1e-10)
    assert rad[0][-1] == pytest.approx(0.9970, abs=1e-4)
    assert rad[0][0] == pytest.approx(0.98486, abs=1e-4)
    # Euler keeps the polytope exact: I + T A(theta) is the convex combination of the vertices
    th = 0.2
    w = model.box.weights(th)
    Ad_mix = sum(wi * discretize_euler(A, model.B, 0.01)[0]
                 for wi, A in zip(w, model.A_vertices, strict=True))
    assert np.allclose(Ad_mix, discretize_euler(model.A(th), model.B, 0.01)[0])


def test_plant_road_switch_changes_drag():
    sched = RoadSchedule(((0.0, ROAD0), (1.0, ROAD1)))
    plant = CAMTPlant(VEH, sched)
    assert plant.road_torque(1.5, 18.0) - plant.road_torque(0.5, 18.0) == pytest.approx(
        (VEH.k_a(ROAD1) - VEH.k_a(ROAD0)) * 18.0**2)
    assert plant.theta(1.5, 18.0, 18.0) == pytest.approx(0.5815, abs=1e-4)
    # T_f = c_f (omega_m / i - omega_w) + k_f phi, eq. (2)
    assert plant.shaft_torque(np.array([249.0, 18.0, 0.01])) == pytest.approx(
        VEH.c_f * (249.0 / VEH.i - 18.0) + VEH.k_f * 0.01, rel=1e-12)


def test_road_with_grade_step():
    """RoadSchedule.with_grade sets the grade from a time on, splitting a segment if needed."""
    from camt_mpc.model.params import RoadConditions, RoadSchedule

    road = RoadSchedule(((0.0, RoadConditions()), (1.0, RoadConditions(C_d=0.4))))
    at_switch = road.with_grade(0.02, from_s=1.0)
    assert at_switch.switch_times == (1.0,)
    assert at_switch.at(0.5).grade_rad == 0.0 and at_switch.at(1.5).grade_rad == 0.02
    assert at_switch.at(1.5).C_d == 0.4
    split = road.with_grade(-0.01, from_s=2.5)
    assert split.switch_times == (1.0, 2.5)
    assert split.at(2.0).grade_rad == 0.0 and split.at(3.0).grade_rad == -0.01
    assert split.at(3.0).C_d == 0.4
