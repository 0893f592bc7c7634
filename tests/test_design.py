"""Tests of the offline observer design (Theorem 2 corrected, fixed-gain check, epsilon GEVP)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from lti_checks import hinf_below

from camt_mpc import design as D
from camt_mpc.errors import ConfigError, UncertifiedDesignError
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel, error_matrices, printed_a11
from camt_mpc.model.params import VehicleParams
from camt_mpc.settings import DEFAULT_TOLERANCES

L51 = np.array([[135.2528, 483.3522, -0.0569], [127.6370, 461.3938, -0.0469]])
NOTE_GAMMA_MIN = 0.0030198  # note 6.1 (unscaled solve of the same degenerate problem)


@pytest.fixture(scope="module")
def vehicle() -> VehicleParams:
    return VehicleParams()


@pytest.fixture(scope="module")
def model(vehicle: VehicleParams) -> PolytopicErrorModel:
    return PolytopicErrorModel.from_vehicle(vehicle, ParameterBox(-0.58, 0.58))


@pytest.fixture(scope="module")
def printed_model(vehicle: VehicleParams) -> PolytopicErrorModel:
    A0, A_th, B, E, C = error_matrices(vehicle)
    A0 = A0.copy()
    A0[0, 0] = printed_a11(vehicle)
    return PolytopicErrorModel.from_affine(A0, A_th, B, E, C, ParameterBox(-0.58, 0.58))


@pytest.fixture(scope="module")
def design(model: PolytopicErrorModel) -> D.ObserverDesign:
    return D.theorem2(model)


def _pair_loop(model: PolytopicErrorModel, des: D.ObserverDesign, i: int, j: int):
    """The loop of vertex pair (i, j) written here from (28)-(29) (plant at theta_i, observer
    and feedback u = +F* xhat at theta-hat_j), in (xhat, e): not the certificate's code."""
    Ai, Aj, B, E, C = (model.A_vertices[i], model.A_vertices[j], model.B, model.E, model.C)
    L, n = des.L[j], Ai.shape[0]
    A = np.block([[Aj + B @ des.F_star, L @ C], [Ai - Aj, Ai - L @ C]])
    return A, np.vstack([np.zeros((n, E.shape[1])), E]), np.hstack([C, C])


def test_theorem2_certified_and_stable(model, design):
    assert design.status in ("optimal", "optimal_inaccurate")
    assert design.certified
    assert design.L.shape == (2, 3, 1) and design.F_star.shape == (1, 3)
    assert design.certificate_max_eig.shape == (2, 2)
    assert np.all(design.certificate_max_eig < 0)
    # the solver's strictness margin (1e-6) is what binds at the degenerate optimum
    assert np.all(design.certificate_max_eig < -0.5 * DEFAULT_TOLERANCES.lmi_margin)
    # independent of the LMI: the Hamiltonian test of each vertex pair's loop says it is
    # stable with an L2 gain below gamma, and gamma is not vacuous (below gamma / 2: no)
    for i in range(model.p):
        for j in range(model.p):
            A, E, C = _pair_loop(model, design, i, j)
            assert hinf_below(A, E, C, design.gamma), (i, j)
            assert not hinf_below(A, E, C, 0.5 * design.gamma), (i, j)
    assert design.observer_poles().shape == (2, 2, 3)
    assert design.observer_poles_max_real() < 0
    assert np.all(np.linalg.eigvalsh(design.X1) > 0) and np.all(np.linalg.eigvalsh(design.X2) > 0)


def test_theorem2_values_near_note(design):
    # min gamma is degenerate (note 6.1): gamma is bounded only by the margins, so allow +-35 %
    assert 0.65 * NOTE_GAMMA_MIN < design.gamma < 1.2 * NOTE_GAMMA_MIN
    poles = design.observer_poles()
    for i in range(2):
        for j in range(2):
            z = poles[i, j]
            pair = z[np.abs(z.imag) > 1.0]
            fast = z[np.abs(z.imag) <= 1.0]
            # the driveline pair stays near its open-loop value, as in the note (-11.40 +- 42.47j)
            assert pair.size == 2
            assert np.allclose(np.sort(np.abs(pair.imag)), 42.47, rtol=0.03)
            assert np.allclose(pair.real, -11.40, rtol=0.12)
            # one fast real pole ~ -L_2 (note: -439.6; here solver-path dependent)
            assert fast.size == 1 and fast[0].real < -100
            assert fast[0].real == pytest.approx(-design.L[j, 1, 0], rel=0.05)


def test_refined_gains_are_moderate_and_certified(model):
    des = D.theorem2(model, refine_gain=1.1)
    assert des.certified
    g_min = D.theorem2(model).gamma
    assert des.gamma <= 1.1 * g_min * (1 + 1e-6)
    fast = des.observer_poles().real.min()
    assert -1500 < fast < -100  # a moderate fast pole, same order as the note's -439.6
    assert des.observer_poles_max_real() < 0
    for i in range(model.p):          # certified by another route than the LMI certificate
        for j in range(model.p):
            assert hinf_below(*_pair_loop(model, des, i, j), des.gamma), (i, j)


def test_svd_change_of_variables_general_C():
    rng = np.random.default_rng(7)
    C = rng.normal(size=(2, 3))
    U, s, V = D.output_svd(C)
    assert np.allclose(U @ np.hstack([np.diag(s), np.zeros((2, 1))]) @ V.T, C)
    G = rng.normal(size=(2, 2))
    X11 = G @ G.T + 0.1 * np.eye(2)
    X22 = np.array([[0.7]])
    X2 = D.structured_x2(V, X11, X22)
    Xb = D.x2_bar(U, s, X11)
    assert np.allclose(C @ X2, Xb @ C, atol=1e-12)
    # the paper's printed Xbar2 = U X11 S^-1 U^-1 (E9) is wrong as soon as S != I
    Xb_printed = U @ X11 @ np.diag(1 / s) @ np.linalg.inv(U)
    assert not np.allclose(C @ X2, Xb_printed @ C, atol=1e-6)
    with pytest.raises(ConfigError):
        D.output_svd(np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]]))


def test_theorem2_general_two_output_model(model):
    # ny = 2 with a C that is not a selection of unit rows (wheel speed and a mix of wheel speed
    # and twist); the SVD has S != I, so E9 matters. (Measuring the motor speed makes Clarabel
    # stop with a solver error on this degenerate problem; see the module notes.)
    C2 = np.array([[0.02, 1.0, 0.0], [0.0, 0.3, 100.0]])
    m2 = PolytopicErrorModel.from_affine(model.A0, model.A_theta, model.B, model.E, C2,
                                         model.box)
    des = D.theorem2(m2, state_scale=(50.0, 5.0, 1.0))
    assert des.L.shape == (2, 3, 2)
    assert des.certified and des.observer_poles_max_real() < 0
    for i in range(m2.p):
        for j in range(m2.p):
            assert hinf_below(*_pair_loop(m2, des, i, j), des.gamma), (i, j)
    json.dumps(des.to_dict(), allow_nan=False)


def test_paper_gains_certify_with_corrected_model_only(model, printed_model):
    ok = D.certify_observer_gains(model, L51, gamma=0.05)
    assert ok.certified
    assert ok.margin_s == pytest.approx(0.00249, abs=2e-5)  # note 6.1: s = +0.00249 (~ gamma^2)
    assert np.max(ok.certificate_max_eig) < 0
    assert ok.observer_poles_max_real() < 0
    bad = D.certify_observer_gains(printed_model, L51, gamma=0.05)
    assert not bad.certified
    assert bad.margin_s < 0  # note: -0.00855 unscaled; -0.0120 in the default scaling
    assert np.max(bad.certificate_max_eig) > 0
    assert bad.observer_poles_max_real() > 0  # eig(A_i - L_j C) unstable (+2.06 +- 43.9j)
    unscaled = D.certify_observer_gains(printed_model, L51, gamma=0.05, state_scale=(1, 1, 1))
    assert unscaled.margin_s == pytest.approx(-0.00855, abs=2e-4)


def test_paper_gains_min_gamma_mode(model, printed_model):
    ok = D.certify_observer_gains(model, L51)
    assert ok.certified and ok.gamma < 0.05
    bad = D.certify_observer_gains(printed_model, L51)  # min-gamma infeasible -> margin fallback
    assert not bad.certified
    assert bad.gamma == pytest.approx(D.NOTE_GAMMA)
    with pytest.raises(ConfigError):
        D.certify_observer_gains(model, L51[:, :2])
    with pytest.raises(ConfigError):
        D.certify_observer_gains(model, L51, gamma=-1.0)


def test_printed_lmi_point_fails_true_41(model):
    pr = D.theorem2_printed(model)
    assert pr.status == "optimal"
    assert not pr.certified
    assert np.max(pr.certificate_max_eig) > 0.1  # note: +0.72


def test_epsilon_loose_negative_verified(model, design):
    t = D.design_epsilon(model, design)
    assert t.epsilon is not None and t.epsilon_info is not None
    info = t.epsilon_info
    assert info.verified
    assert -1.0 < t.epsilon < -0.1  # note 4.5: -0.27 .. -0.53 for its recomputed L
    assert np.all(info.certificate_max_eig < 0)
    # independent of lower_lognorm (what epsilon uses): mu^-_P(A) is the smallest eigenvalue
    # of P^-1/2 sym(A P) P^-1/2, from a Cholesky factor here
    Lc = np.linalg.cholesky(0.5 * (info.X1 + info.X1.T))
    lo = np.inf
    for Aj in model.A_vertices:
        Acl = Aj + model.B @ info.F_star
        H = Acl @ info.X1 + info.X1 @ Acl.T
        M = np.linalg.solve(Lc, np.linalg.solve(Lc, 0.5 * (H + H.T)).T)
        lo = min(lo, 0.5 * float(np.linalg.eigvalsh(0.5 * (M + M.T))[0]))
    assert lo == pytest.approx(t.epsilon, rel=1e-7, abs=1e-9)
    assert info.bracket[1] - info.bracket[0] <= DEFAULT_TOLERANCES.bisection_tol + 1e-12
    # the rest of the design is unchanged
    assert np.array_equal(t.L, design.L) and t.certified == design.certified


def test_epsilon_tight_with_paper_gains(model):
    r = D.epsilon_gevp(model, L51, normalisation="tight")
    assert r.verified and r.epsilon < 0
    assert np.all(r.certificate_max_eig < 0)
    with pytest.raises(ConfigError):
        D.epsilon_gevp(model, L51, normalisation="bogus")


def test_other_box_certifies(vehicle):
    m09 = PolytopicErrorModel.from_vehicle(vehicle, ParameterBox(0.0, 0.9))
    des = D.theorem2(m09)
    assert des.certified and des.observer_poles_max_real() < 0
    for i in range(m09.p):
        for j in range(m09.p):
            assert hinf_below(*_pair_loop(m09, des, i, j), des.gamma), (i, j)
    assert 0.65 * 0.00303 < des.gamma < 1.2 * 0.00303
    assert des.box.to_list() == [[0.0], [0.9]]


def test_impossible_gamma_raises(model):
    # gamma^2 >= lmi_margin = 1e-6 is implied by the margined (39), so gamma <= 1e-4 is
    # infeasible; Clarabel may still return an "inaccurate" point, which the a-posteriori check
    # must reject
    with pytest.raises(UncertifiedDesignError) as err:
        D.theorem2(model, max_gamma=1e-4)
    assert np.isnan(err.value.margin) or err.value.status != "optimal"


def test_certificate_failure_raises(model):
    # the solver succeeds, but the certificate demands max eig < -1, impossible because of the
    # -gamma^2 I block of (41): the numpy check, not the solver, must reject the point
    tol = replace(DEFAULT_TOLERANCES, certify_tol=1.0)
    with pytest.raises(UncertifiedDesignError) as err:
        D.theorem2(model, tol)
    assert -1.0 <= err.value.margin < 0
    assert err.value.status == "optimal"


def test_L_at_and_to_dict(design):
    assert np.allclose(design.L_at(-0.58), design.L[0])
    assert np.allclose(design.L_at(5.0), design.L[1])  # clipped to the box
    assert np.allclose(design.L_at(0.0), 0.5 * (design.L[0] + design.L[1]))
    d = json.loads(json.dumps(design.to_dict(), allow_nan=False))
    for key in ("L", "gamma", "epsilon", "F_star", "certificate_max_eig", "certified",
                "theta_bounds", "observer_poles_max_real", "status", "observer_poles"):
        assert key in d
    assert len(d["L"]) == 2 and len(d["L"][0]) == 3
    assert d["certified"] is True and d["epsilon"] is None
    assert d["theta_bounds"] == [[-0.58], [0.58]]
