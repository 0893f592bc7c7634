"""The per-sample perturbation radius bound (R) of the online solutions (issue 20, item 2):
it must never exceed the radius the numpy verifier finds by bisection, in any direction, and in
particular not along the direction that attacks the limiting block."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import X0_ERR, online_settings

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.radius import (
    RadiusBound,
    attack_direction,
    bisect_radius,
    limiting_block,
    perturbed_problem,
    unit_direction,
)
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.tiebreak import AnalyticCentre
from camt_mpc.online.verify import verify


def _applied(prob, scale, Fs):
    """The point the controller applies: the analytic centre within 1 % of min gamma."""
    xs = scale * prob.scaling.x_to_scaled(X0_ERR)
    star = InteriorPointSolver(prob).solve(xs, Fs)
    c = AnalyticCentre(prob, 0.01, warm_start=False).solve(xs, Fs, star.z)
    assert star.solved and c.solved
    return xs, c.z


@pytest.mark.parametrize("scale, F", [(1.0, [-0.1, -16.0, 5.0]), (0.3, [0.0, 0.0, 0.0]),
                                      (0.02, [-0.1, -16.0, 5.0])])
def test_bound_is_below_the_bisected_radius(paper_model, scale, F):
    prob = OnlineProblem.from_model(paper_model, online_settings())
    Fs = prob.scaling.F_to_scaled(np.array([F]))
    xs, z = _applied(prob, scale, Fs)
    rb = RadiusBound(prob)
    v = verify(prob, xs, Fs, z)
    assert v.ok and min(v.min_eigs.values()) > 0
    r, name = rb.bound(xs, Fs, z, v.min_eigs), limiting_block(rb, xs, Fs, z, v.min_eigs)
    assert 0 < r < np.inf
    rng = np.random.default_rng(3)
    dirs = [attack_direction(prob, xs, Fs, z, name),
            (np.array(prob.Ac), prob.Bc), (-np.array(prob.Ac), -prob.Bc)]
    dirs += [(rng.standard_normal(np.shape(prob.Ac)), rng.standard_normal(prob.Bc.shape))
             for _ in range(2)]
    radii = [bisect_radius(prob, xs, Fs, z, dA, dB) for dA, dB in dirs]
    assert all(r <= x for x in radii), (r, radii)
    # not vacuous: along the direction attacking the limiting block the bisected radius is
    # within a bounded factor of the bound (measured 164, 322, 498 for the three cases: Weyl
    # ignores how little of the eigenvector lies in the perturbed rows; docs/measures.md)
    assert radii[0] <= 2e3 * r, (r, radii[0], name)


def test_just_beyond_the_attacked_radius_the_point_fails(paper_model):
    """The bisection finds where the same point stops being feasible (it can fail)."""
    prob = OnlineProblem.from_model(paper_model, online_settings())
    Fs = prob.scaling.F_to_scaled(np.array([[-0.1, -16.0, 5.0]]))
    xs, z = _applied(prob, 1.0, Fs)
    rb = RadiusBound(prob)
    v = verify(prob, xs, Fs, z)
    assert v.ok and min(v.min_eigs.values()) > 0
    r, name = rb.bound(xs, Fs, z, v.min_eigs), limiting_block(rb, xs, Fs, z, v.min_eigs)
    dA, dB = unit_direction(prob, *attack_direction(prob, xs, Fs, z, name))
    rad = bisect_radius(prob, xs, Fs, z, dA, dB)
    v = verify(perturbed_problem(prob, 1.05 * rad, dA, dB), xs, Fs, z)
    assert min(v.min_eigs.values()) < 0
    v = verify(perturbed_problem(prob, r, dA, dB), xs, Fs, z)
    assert min(v.min_eigs.values()) >= 0


def test_bound_reads_q_and_y_from_the_decision_vector(paper_problem):
    """The fast bound (z read directly) equals (R) written out with unpack and numpy norms."""
    prob = paper_problem
    Fs = prob.scaling.F_to_scaled(np.array([[-0.1, -16.0, 5.0]]))
    xs, z = _applied(prob, 0.5, Fs)
    v = verify(prob, xs, Fs, z)
    Q, Y = prob.unpack(z)[:2]
    q, y = np.linalg.norm(Q), np.linalg.norm(Y)
    nb = np.linalg.norm(prob.Bb, 2)
    ref = np.inf
    for ll in range(prob.p):
        a = np.linalg.norm(prob.Ab[ll] - np.eye(prob.n), 2)
        ac = np.linalg.norm(prob.Ac[ll], 2)
        for name, c in ((f"(16)_{ll + 1}", a * q + nb * y),
                        (f"(17)_{ll + 1}", a * np.linalg.norm(xs) + nb * abs((Fs @ xs)[0])),
                        (f"(50)_{ll + 1}", 2 * (ac * q + np.linalg.norm(prob.Bc, 2) * y))):
            ref = min(ref, max(0.0, v.min_eigs[name]) / c)
    assert RadiusBound(prob).bound(xs, Fs, z, v.min_eigs) == pytest.approx(ref, rel=1e-12)
