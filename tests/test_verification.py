"""The a-posteriori check of an online solution (camt_mpc.online.verify) against numbers
recomputed here from the problem's LMI form ``G_b(z) = F0_b + sum_i z_i F_b[i]`` (a path that
neither :func:`verify` nor :class:`Verifier` takes), on points chosen to sit on each side of
every rule: the relative tolerance, a positive definite Q, finite data, the worst block.
Written against the surviving mutants of ``mutmut`` (docs/testing.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.online.verify import Verification, Verifier, gain_from_solution, verify
from camt_mpc.settings import DEFAULT_TOLERANCES


def _data(prob, seed=3):
    rng = np.random.default_rng(seed)
    xs = rng.normal(size=prob.n)
    Fs = rng.normal(size=(prob.m, prob.n))
    return xs, Fs


def _point(prob, Q, seed=5):
    """A decision vector with the given Q and random Y, Z, gamma, beta."""
    rng = np.random.default_rng(seed)
    return prob.pack(Q, rng.normal(size=(prob.m, prob.n)), np.eye(prob.m), 2.0, 0.5)


def _expected(prob, xs, Fs, z):
    """Minimum eigenvalue, scale max(1, max |eig|) and relative violation of every block."""
    F0, Fi = prob.lmi_form(xs, Fs)
    out = {}
    for name, A, B in zip(prob.block_names(), F0, Fi, strict=True):
        ev = np.linalg.eigvalsh(A + np.tensordot(z, B, axes=1))
        scale = max(1.0, float(np.max(np.abs(ev))))
        out[name] = (float(ev[0]), scale, max(0.0, -float(ev[0])) / scale)
    return out


def _checks(prob, tol=DEFAULT_TOLERANCES):
    """Both forms of the check, as functions of (xs, Fs, z)."""
    v = Verifier(prob, tol)
    return {"verify": lambda xs, Fs, z: verify(prob, xs, Fs, z, tol), "Verifier": v.check}


@pytest.mark.parametrize("form", ["verify", "Verifier"])
def test_the_numbers_of_every_block_and_the_worst(paper_problem, form):
    prob = paper_problem
    xs, Fs = _data(prob)
    z = _point(prob, np.diag([1.0, 2.0, 3.0]))
    exp = _expected(prob, xs, Fs, z)
    rep = _checks(prob)[form](xs, Fs, z)
    assert set(rep.min_eigs) == set(exp) == set(rep.scales)
    for name, (ev, scale, _) in exp.items():
        assert rep.min_eigs[name] == pytest.approx(ev, rel=1e-9, abs=1e-9)
        assert rep.scales[name] == pytest.approx(scale, rel=1e-9)
    worst = max(exp, key=lambda b: exp[b][2])
    assert exp[worst][2] > DEFAULT_TOLERANCES.verify_rel_tol      # a random Y violates
    assert rep.worst_block == worst and not rep.ok
    assert rep.max_violation == pytest.approx(exp[worst][2], rel=1e-9)
    assert rep.reason == f"block {worst} violated by {rep.max_violation:.2e} (relative)"
    assert rep.min_margin == pytest.approx(min(ev / s for ev, s, _ in exp.values()), rel=1e-9)


@pytest.mark.parametrize("form", ["verify", "Verifier"])
def test_the_relative_tolerance_decides(paper_problem, form):
    """Accepted when the worst relative violation is within verify_rel_tol, not beyond."""
    prob = paper_problem
    xs, Fs = _data(prob)
    z = _point(prob, np.diag([1.0, 2.0, 3.0]))
    w = max(r for _, _, r in _expected(prob, xs, Fs, z).values())
    loose = replace(DEFAULT_TOLERANCES, verify_rel_tol=w * (1 + 1e-6))
    tight = replace(DEFAULT_TOLERANCES, verify_rel_tol=w * (1 - 1e-6))
    ok = _checks(prob, loose)[form](xs, Fs, z)
    assert ok.ok and ok.reason == "" and ok.max_violation == pytest.approx(w, rel=1e-9)
    assert ok.min_eigs and ok.scales
    assert not _checks(prob, tight)[form](xs, Fs, z).ok


@pytest.mark.parametrize("form", ["verify", "Verifier"])
@pytest.mark.parametrize("q_diag", [[1.0, -1.0, 2.0], [1.0, 0.0, 2.0]])
def test_q_must_be_positive_definite(paper_problem, form, q_diag):
    """An indefinite or singular Q is refused (there is no F = Y Q^-1) even within the
    tolerance; the block numbers are still reported."""
    prob = paper_problem
    xs, Fs = _data(prob)
    z = _point(prob, np.diag(q_diag))
    exp = _expected(prob, xs, Fs, z)
    w = max(r for _, _, r in exp.values())
    loose = replace(DEFAULT_TOLERANCES, verify_rel_tol=10 * w + 1.0)
    rep = _checks(prob, loose)[form](xs, Fs, z)
    assert not rep.ok and rep.worst_block == "Q" and rep.reason == "Q is not positive definite"
    assert set(rep.min_eigs) == set(exp) and set(rep.scales) == set(exp)
    assert rep.max_violation == pytest.approx(w, rel=1e-9)


@pytest.mark.parametrize("form", ["verify", "Verifier"])
def test_non_finite_or_mis_shaped_points_are_refused_without_numbers(paper_problem, form):
    prob = paper_problem
    xs, Fs = _data(prob)
    check = _checks(prob)[form]
    z = _point(prob, np.eye(3))
    bad = z.copy()
    bad[2] = np.inf
    for zz in (bad, z[:-1]):
        rep = check(xs, Fs, zz)
        assert rep == Verification(False, {}, "", float("inf"),
                                   "non-finite or mis-shaped solution")
    assert np.isnan(rep.min_margin)


def test_verify_accepts_a_row_of_data(paper_problem):
    """The state may come as a (1, n) row and the point as a list: they are flattened."""
    prob = paper_problem
    xs, Fs = _data(prob)
    z = _point(prob, np.diag([1.0, 2.0, 3.0]))
    a = verify(prob, xs, Fs, z)
    b = verify(prob, xs.reshape(1, -1), Fs, list(z))
    assert a == b


def test_active_blocks_are_those_at_their_relative_threshold():
    v = Verification(True, {"(16)a": 2e-6, "(16)b": 5.0, "(17)": 1e-6}, "", 0.0,
                     scales={"(16)a": 2.0, "(16)b": 5.0, "(17)": 1.0})
    assert v.active("(16)")                  # 2e-6 <= 1e-6 * 2: on the threshold is active
    assert v.active("(17)")
    assert not v.active("(16)b")
    assert not v.active("(16)", rel_tol=0.9e-6)
    assert not v.active("(18)")
    assert v.min_margin == pytest.approx(1e-6)


def test_gain_is_y_times_q_inverse(paper_problem):
    """F = Y Q^-1 for a positive definite Q (compiled Cholesky) and for any other regular Q
    (numpy); a singular Q raises; a complex point is an error naming z."""
    prob = paper_problem
    for q in ([1.0, 2.0, 3.0], [1.0, -2.0, 3.0]):
        Q = np.diag(q)
        Q[0, 1] = Q[1, 0] = 0.3
        z = _point(prob, Q)
        Y = prob.unpack(z)[1]
        F = gain_from_solution(prob, z)
        assert F.shape == (prob.m, prob.n)
        assert np.allclose(F @ Q, Y, rtol=1e-10, atol=1e-12)
        assert np.array_equal(gain_from_solution(prob, z.reshape(1, -1)), F)
    with pytest.raises(np.linalg.LinAlgError):
        gain_from_solution(prob, _point(prob, np.diag([1.0, 0.0, 2.0])))
    with pytest.raises(ValueError, match="^z must be real"):
        gain_from_solution(prob, _point(prob, np.eye(3)) + 0j)


@pytest.mark.parametrize("form", ["verify", "Verifier"])
def test_complex_data_is_an_error_naming_the_argument(paper_problem, form):
    prob = paper_problem
    xs, Fs = _data(prob)
    z = _point(prob, np.eye(3))
    check = _checks(prob)[form]
    for args, name in (((xs + 1j, Fs, z), "xs"), ((xs, Fs + 1j, z), "Fs_prev"),
                       ((xs, Fs, z + 1j), "z")):
        with pytest.raises(ValueError, match=f"^{name} must be real"):
            check(*args)


@pytest.mark.parametrize("form", ["verify", "Verifier"])
def test_a_violation_equal_to_the_tolerance_is_accepted(paper_problem, form):
    """The rule is ``worst > verify_rel_tol`` refuses: a point whose worst relative violation
    is the tolerance itself is accepted (the value computed by the same check in the same
    process, so the equality is exact)."""
    prob = paper_problem
    xs, Fs = _data(prob)
    z = _point(prob, np.diag([1.0, 2.0, 3.0]))
    w = _checks(prob)[form](xs, Fs, z).max_violation
    assert w > 0
    rep = _checks(prob, replace(DEFAULT_TOLERANCES, verify_rel_tol=w))[form](xs, Fs, z)
    assert rep.ok and rep.max_violation == w and rep.reason == ""


def test_an_interior_point_is_accepted_with_a_real_block_as_its_worst(paper_problem):
    """The analytic centre of the near-optimal set is strictly inside every block: no
    violation, and the worst block reported is the first block (every relative violation is
    0), a name of the problem, never an empty or made-up one."""
    from camt_mpc.online.solvers.reference import CvxpyClarabelSolver
    from camt_mpc.online.tiebreak import AnalyticCentre

    prob = paper_problem
    xs, Fs = np.array([0.1, 0.2, 0.3]), np.zeros((1, 3))
    z = AnalyticCentre(prob).solve(xs, Fs, CvxpyClarabelSolver(prob).solve(xs, Fs).z).z
    exp = _expected(prob, xs, Fs, z)
    assert min(ev for ev, _, _ in exp.values()) > 0              # strictly inside
    for form, check in _checks(prob).items():
        rep = check(xs, Fs, z)
        assert rep.ok, form
        assert rep.max_violation == 0.0 and rep.worst_block == prob.block_names()[0], form
