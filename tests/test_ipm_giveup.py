"""A verdict on every infeasible problem (issue 20, item 7).

The tailored IPM keeps, at every iteration, the best Farkas candidate of its dual iterate
(``termination.certificate_candidates``); a run that ends without a verdict (iteration limit,
stall) has that candidate and its final dual iterate checked in numpy, and reports
``infeasible`` / ``infeasible_within_radius`` with the verified certificate instead of
``max_iter``. Each certificate is re-verified here from the LMI data alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings
from camt_mpc.online.solvers import fuzz
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.paper import bryson_weights
from camt_mpc.settings import DEFAULT_TOLERANCES, IPMSettings

#: vehicles of a wide fuzz draw (every parameter x 0.2 ... 5) on which the kernel ran into the
#: iteration limit on an infeasible problem before the give-up check (seed 7 of the issue-20
#: scan; parameters copied so that the test does not depend on the generator)
OTHER_VEHICLES = [
    dict(veh=dict(J_m=0.012618239789880723, J_g=1.2086857218174658, J_w=1.370280579357233,
                  c_m=0.04484232788503221, c_f=144.9265283870128, k_f=5520.994950407503,
                  i_g=10.071364966688412, i_o=0.9086921840242774, m_v=1484.4323113066494,
                  r_w=0.9107318321721999),
         th=1.5318255074883471, u_max=1.0403208151736223, w_max=18.043002612474385,
         alpha=0.1908123271480606, eps=-0.14843667493393162, q_min=0.0,
         xs=[0.022553035543541402, -0.0008322261719506569, -0.00030999246474156065],
         Fs=[[-2.154559374077527, -0.8755972507243027, -2.4797917929360134]]),
    dict(veh=dict(J_m=0.002750979654303152, J_g=2.4597590991975724, J_w=1.6718945269743393,
                  c_m=0.10332563852133142, c_f=207.1373515556906, k_f=7273.238482450275,
                  i_g=4.051848704383143, i_o=15.503159217451108, m_v=545.9065716510603,
                  r_w=1.4024287043601464),
         th=1.6021603807202933, u_max=12.351281715878955, w_max=13.180995365981945,
         alpha=0.07201604933004548, eps=-0.25674914631702545, q_min=0.01,
         xs=[-0.15824946393947717, 0.00019965972583151648, -43.17334182522868],
         Fs=[[0.0, 0.0, 0.0]]),
    dict(veh=dict(J_m=0.0027971449187306676, J_g=3.1625545617139355, J_w=4.175723566393125,
                  c_m=0.10757925569147303, c_f=126.7674140702497, k_f=9891.167547276915,
                  i_g=17.366361064013976, i_o=12.381204266882245, m_v=318.1155937911355,
                  r_w=0.2838678822105147),
         th=1.3760755236837183, u_max=1.7687773874093493, w_max=18.56196475899756,
         alpha=0.49647071549416494, eps=None, q_min=0.01,
         xs=[-0.011641943579998992, -0.005183795406005399, -0.039131841698833096],
         Fs=[[-0.166034316052083, 0.3811911343491563, 0.17948206561240654]]),
]


def _vehicle_case(d: dict) -> tuple[OnlineProblem, np.ndarray, np.ndarray]:
    model = PolytopicErrorModel.from_vehicle(VehicleParams(**d["veh"]),
                                             ParameterBox(-d["th"], d["th"]))
    L, R = bryson_weights(d["u_max"])
    st = OnlineProblemSettings(T=0.01, u_max=[d["u_max"]], w_max=[d["w_max"]], L_weight=L,
                               R_weight=R, alpha=d["alpha"], eps=d["eps"], q_min=d["q_min"])
    return OnlineProblem.from_model(model, st), np.array(d["xs"]), np.array(d["Fs"])


def _verify_certificate(prob, xs, Fs, cert, radius) -> None:
    """The certificate re-checked from the LMI data: every W_b PSD, sum <F0_b, W_b> = -1 and
    no point with ||z|| < 1/||g|| is feasible, g_i = sum_b <F_b[i], W_b>."""
    F0, Fi = prob.lmi_form(xs, Fs)
    W = cert.W
    o = 0
    h = 0.0
    g = np.zeros(prob.n_vars)
    for f0, fi in zip(F0, Fi, strict=True):
        s = f0.shape[0]
        Wb = W[o:o + s * s].reshape(s, s)
        o += s * s
        lam = np.linalg.eigvalsh(0.5 * (Wb + Wb.T))
        assert lam[0] >= -1e-12 * max(1.0, abs(lam[-1]))
        h += float(np.sum(f0 * Wb))
        g += np.tensordot(fi, Wb, axes=([1, 2], [0, 1]))
    assert o == W.size
    assert h == pytest.approx(-1.0, rel=1e-9)
    assert 1.0 / np.linalg.norm(g) >= 0.999 * radius
    assert radius > 0.0


@pytest.mark.parametrize("case", range(len(OTHER_VEHICLES)))
def test_other_vehicles_get_a_verdict_not_max_iter(case):
    prob, xs, Fs = _vehicle_case(OTHER_VEHICLES[case])
    solver = InteriorPointSolver(prob, reuse_certificates=False, warm_start=False)
    r = solver.solve(xs, Fs)
    assert r.status.is_infeasible, (r.status, r.detail)
    assert r.z is None and r.certificate is not None
    _verify_certificate(prob, xs, Fs, r.certificate, r.radius)
    assert solver.n_give_up_verdicts == 1
    assert "Farkas certificate" in r.detail


def _constructed_infeasible(n: int, seed: int):
    """A random LPV problem of order n with a state so large that (17) cannot hold with the
    floor on Q and a bounded input: the kernel detects it at some iteration k."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        prob, _label = fuzz.random_synthetic_problem(rng, n=n, coupling=True)
        xs = 10.0 ** rng.uniform(1.0, 2.0) * rng.choice([-1.0, 1.0], size=n)
        Fs = np.zeros((prob.m, n))
        s = InteriorPointSolver(prob, reuse_certificates=False, warm_start=False)
        r = s.solve(xs, Fs)
        if r.status == "infeasible" and s.global_certificate is None and r.iterations >= 6:
            return prob, xs, Fs, r.iterations
    raise AssertionError(f"no infeasible case of order {n} found")


@pytest.mark.parametrize("n,seed", [(2, 1), (4, 2), (6, 3),
                                    pytest.param(8, 5, marks=pytest.mark.slow)])
def test_constructed_infeasible_cut_short_still_get_a_verdict(n, seed):
    """With the iteration limit two iterations before the kernel's own Farkas stop, the run
    ends at the limit; its dual iterate already proves infeasibility (in numpy)."""
    prob, xs, Fs, k = _constructed_infeasible(n, seed)
    tol = dataclasses.replace(DEFAULT_TOLERANCES, ipm=IPMSettings(max_iter=k - 2))
    solver = InteriorPointSolver(prob, tol, reuse_certificates=False, warm_start=False)
    r = solver.solve(xs, Fs)
    assert r.status.is_infeasible, (n, k, r.status, r.detail)
    assert solver.n_give_up_verdicts == 1
    _verify_certificate(prob, xs, Fs, r.certificate, r.radius)


def _paper_problem() -> OnlineProblem:
    model = PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))
    L, R = bryson_weights(100.0)
    st = OnlineProblemSettings(T=0.01, u_max=[100.0], w_max=[10.0], L_weight=L, R_weight=R)
    return OnlineProblem.from_model(model, st)


def test_feasible_problem_at_the_limit_stays_max_iter():
    """A give-up on a feasible problem is not turned into a verdict."""
    prob = _paper_problem()
    xs, Fs = np.array([0.1, -0.2, 0.1]), np.zeros((prob.m, prob.n))
    assert InteriorPointSolver(prob, reuse_certificates=False).solve(xs, Fs).solved
    for k in (2, 5, 8):
        tol = dataclasses.replace(DEFAULT_TOLERANCES, ipm=IPMSettings(max_iter=k))
        s = InteriorPointSolver(prob, tol, reuse_certificates=False, warm_start=False)
        r = s.solve(xs, Fs)
        assert r.status == "max_iter" and s.n_give_up_verdicts == 0, (k, r.status)


def test_recession_check():
    """The dual-infeasibility check: no recession direction exists for the online problem
    (gamma >= 0 is implied); with the objective reversed (max gamma) the gamma axis is one."""
    prob, _xs, _Fs = _vehicle_case(OTHER_VEHICLES[0])
    s = InteriorPointSolver(prob, reuse_certificates=False)
    c = prob.objective().astype(float)
    rng = np.random.default_rng(3)
    for _ in range(20):
        assert s.checker.check_recession(rng.normal(size=c.size), c) is None
    e = c / np.linalg.norm(c)
    assert s.checker.check_recession(-e, c) is None
    d = s.checker.check_recession(e, -c)
    assert d is not None and float(-c @ d.d) == pytest.approx(-1.0)
