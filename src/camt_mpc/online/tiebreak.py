"""Tie-break of the online problem: the analytic centre of the near-optimal set.

The minimiser (Q, Y) of min gamma s.t. (16)-(18)+(50) is not unique (the optimal face is flat),
so two correct solvers return different gains at the same gamma, and one solver's gain jumps
between samples. The tie-break makes the returned point unique and smooth in the data: after
the minimum gamma* is known, the applied point is the **analytic centre** of

    S_delta = { z :  G_b(z) >= 0 for every block b,   gamma <= (1 + delta) gamma* },

i.e. the unique minimiser of the strictly convex barrier

    phi(z) = - sum_b log det G_b(z) - log((1 + delta) gamma* - gamma).

S_delta is bounded (gamma bounds Q and Y through the weight rows of (16); Z_jj <= 1; beta in
[0, 1]) and has an interior for delta > 0, and the LMI map is injective, so phi has exactly one
minimiser, which depends smoothly on (x(k), F(k-1)) and gamma*. Its gamma is within
``delta gamma*`` of the minimum; every block keeps a margin, so the point is far from the
degenerate boundary where the gains blow up. (As delta -> 0 it tends to the analytic centre of
the optimal face, the limit of the central path an exact interior-point method follows.)

Two independent implementations solve it: :class:`AnalyticCentre` (damped Newton with an
infeasible start on the block slacks, numba, warm-started from the previous sample's centre;
used with the ``ipm`` and ``clarabel`` solvers) and
:class:`camt_mpc.online.solvers.reference.CvxpyAnalyticCentre` (CVXPY ``log_det`` through
Clarabel; used with the ``reference`` solver).

Infeasible-start Newton (Boyd & Vandenberghe, Convex Optimization, 10.3): variables z and slacks
S_b > 0 with S_b = G_b(z); with W_b = S_b^-1 and r_b = S_b - G_b(z) the Newton system is

    H dz = a,   H_ij = sum_b tr(W_b F_bi W_b F_bj),   a_i = sum_b tr((W_b + W_b r_b W_b) F_bi),
    dS_b = -r_b + sum_i dz_i F_bi,

so a full step makes S_b = G_b(z) exactly; once feasible, the step is the Newton step of phi,
damped by 1/(1 + lambda) while the Newton decrement lambda > 1/4 (self-concordance).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from camt_mpc.errors import NUMERICAL_ERRORS, is_numerical_error
from camt_mpc.jit import jit
from camt_mpc.online.problem import OnlineProblem, real_array
from camt_mpc.online.solvers.base import Solution, SolverStatus
from camt_mpc.online.solvers.ipm.linalg import chol, cholsolve, gemm, m, mv
from camt_mpc.online.solvers.ipm.structure import (
    DataSlots,
    assemble_block,
    congruence_stack,
    sparse_structure,
)
from camt_mpc.paper import TIE_BREAK_REL_GAP
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

DEFAULT_REL_GAP = TIE_BREAK_REL_GAP
"""Default delta: the applied gamma is within 1 % of the minimum."""

SPARSE_COST = 4.0
"""Cost of one gather-multiply of the sparse Newton-system route, in multiply-adds of the dense
route's matrix products (:func:`dense_blocks`). Set by timing the tie-break in the scenario 1
and 2 loops with every block dense, every block sparse and the mixes of several values (a
development measurement, not a benchmark of the repository; any value gives the same centres
to rounding)."""

MAX_NEWTON = 80
"""Newton iteration limit of one start."""

WARM_NEWTON = 12
"""Iteration limit of the warm start from the previous centre: it converges in 2-5 iterations
while the data change slowly; when they jump (a reference step, the first transient) the
previous centre can be far from the new one and the damped phase slow, so the next start is
tried instead. (8 until the early stops below; with them a warm start that is still running
at step 8 is one that converges, in 9-12 steps in scenarios 1 and 2.)"""

WARM_MIN_STEP = 0.5
"""Early stop of the warm start (infeasible phase): a backtracked step shorter than this (the
slacks S_b + t dS_b were not positive definite at t = 1 and 1/2) gives the start up. In the
transients of scenarios 1 and 2 such warm starts took 11-80 steps, the blend 8-11."""

WARM_INFEASIBLE = 4
"""Early stop of the warm start: still infeasible (no full step yet) after this many steps
gives it up (the warm starts that converge become feasible within 4 steps in scenarios 1 and
2)."""

WARM_DECREMENT_RATIO = 0.9
"""Early stop of the warm start (feasible phase): a Newton decrement above 1/4 that has fallen
by less than this factor since the previous (feasible) step gives it up: the damped phase is
crawling (the previous centre is far from the new one) and the blend start is cheaper."""

BLEND = 0.7
"""Second start: ``BLEND * previous centre + (1 - BLEND) * minimum-gamma point``. The
minimum-gamma point alone lies on the boundary of the set (its slacks are shifted into the
interior by a multiple of I, far from the centre: ~65 iterations in scenarios 1 and 2); the blend
with the previous centre is an interior-ish point near the new centre (7 iterations median, 20
at most there)."""

BLEND_INFEASIBLE = 30
"""Early stop of the blend start: still infeasible after this many steps gives it up (the
minimum-gamma start follows). The blends that converge became feasible within 14 steps in
scenarios 1 and 2, udds and the vehicles of ``benchmarks/sil_sweep.py`` looked at
(``benchmarks/tiebreak_starts.py``); the ones that did not (an ill-conditioned infeasible phase:
scenario 2 at k = 4 with m_v 1500 kg or with r_w 0.3 m, the first sample of udds) ran into
:data:`MAX_NEWTON` without ever becoming feasible."""


INFEASIBLE_DAMPING = 1e-10
"""Levenberg-Marquardt damping mu of the infeasible-start phase: while the slacks are not yet
S = G(z), a Newton system whose Cholesky factorisation fails is solved as ``H + mu diag(H)``.
The infeasible start shifts the slacks of a boundary point (the minimum-gamma point) into the
interior by a small multiple of I, and backtracking can drive them towards the boundary again,
so W_b = S_b^-1 is huge in some directions and the Jacobi-scaled H has a condition number of
1e15-1e17 (scenario 2 with r_w 0.3 m, i_g 3.2 at k = 4: ``benchmarks/tiebreak_conditioning.py``;
at the centre it is 1e6: the barrier's Hessian is not singular, the computed system of that
phase is). Its factorisation then succeeds or fails by rounding, and two implementations (numba
with BLAS, the exported C with loops) took different decisions (one gave up the start, the
other went on). The damped scaled matrix has eigenvalues >= mu, far above the rounding of its
assembly (~N eps ||D^-1/2 H D^-1/2|| ~ 3e-14), so its factorisation does not fail by rounding,
and both go on towards the same (unique) centre whichever of them needed the damping. Any
direction serves this phase: a full step makes S = G(z + dz) exactly whatever dz is. Where the
plain factorisation succeeds nothing changes, and the feasible phase (the damped Newton method
of the barrier, its decrement and self-concordance stop) keeps the exact H."""


def minimum_tolerances(tol: Tolerances) -> Tolerances:
    """Tolerances of the minimum-gamma solve that precedes the tie-break.

    The relative gap tolerance of the tailored solver is set to ``tol.gamma_star_rel_tol``
    (raised or lowered), its reduced-accuracy and suboptimality tolerances are raised to it
    (never lowered). gamma* sets the level ``(1 + delta) gamma*`` of the near-optimal set, and
    the applied centre's torque moves with it almost undamped (relative sensitivity up to
    about 2.8, ``benchmarks/centre_sensitivity.py``): where a termination test is at its edge,
    two roundings of the same iteration (numba with BLAS, the exported C) stop one iteration
    apart and their gamma* differ by up to about this tolerance. The default 1e-7 keeps that
    below 3e-7 in the torque (docs/deploy.md, software in the loop). The full feasibility
    tolerances of an ``optimal`` answer and the acceptance test are unchanged (only the
    reduced-accuracy fallback iterate may have a primal residual up to
    ``max(reduced_tol, gamma_star_rel_tol)``, and it must pass the acceptance test too), so
    the point is still verified and feasible. A within-radius infeasibility certificate is not
    strengthened by a cold repetition (``strengthen_certificates = False``): the controller
    treats it as the plain verdict.
    """
    r = float(tol.gamma_star_rel_tol)
    ipm = replace(tol.ipm, gap_tol=r,
                  reduced_tol=max(tol.ipm.reduced_tol, r),
                  subopt_tol=max(tol.ipm.subopt_tol, r), strengthen_certificates=False)
    return replace(tol, ipm=ipm)


@jit
def _slacks_pd(S, dS, t, o2, bsz, A, L):
    """Whether S_b + t dS_b is positive definite for every block."""
    for b in range(bsz.shape[0]):
        s = bsz[b]
        a2 = o2[b]
        for i in range(s):
            for j in range(s):
                A[i, j] = S[a2 + i * s + j] + t * dS[a2 + i * s + j]
        if not chol(A, L, s):
            return False
    return True


@jit
def _initial_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A, T1, L):
    """S_b = G_b(z), shifted by a multiple of I into the interior where G_b(z) is not PD.

    Returns whether no shift was needed (z strictly feasible)."""
    feasible = True
    for b in range(bsz.shape[0]):
        s = bsz[b]
        a2 = o2[b]
        assemble_block(H0, o2, s, b, kptr, kvar, eptr, er, ec, ev, z, A)
        nrm = 0.0
        for i in range(s):
            nrm = max(nrm, abs(A[i, i]))
        shift = 0.0
        for _ in range(60):
            for i in range(s):
                for j in range(s):
                    T1[i, j] = A[i, j] + (shift if i == j else 0.0)
            if chol(T1, L, s):
                break
            shift = 1e-6 * max(nrm, 1e-12) if shift == 0.0 else 4.0 * shift
        if shift > 0.0:
            feasible = False
        for i in range(s):
            for j in range(s):
                S[a2 + i * s + j] = A[i, j] + (shift if i == j else 0.0)
    return feasible


@jit
def _inverse_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, feasible, Wall, Mall,
                    Uall, A, L, R, T1):
    """Per block, from the Cholesky factor S_b = L L^T: Ut_b = L^-T (``Uall``), W_b = S_b^-1 =
    Ut Ut^T (``Wall``) and M_b = W_b + W_b r_b W_b with r_b = S_b - G_b(z) (``Mall``); False if
    S is not positive definite."""
    for b in range(bsz.shape[0]):
        s = bsz[b]
        a2 = o2[b]
        for i in range(s):
            for j in range(s):
                A[i, j] = S[a2 + i * s + j]
        if not chol(A, L, s):
            return False
        Ut = m(Uall, a2, s)
        for j in range(s):          # column j of L^-1 (lower) is row j of Ut = L^-T
            for i in range(j):
                Ut[j, i] = 0.0
            Ut[j, j] = 1.0 / L[j, j]
            for i in range(j + 1, s):
                acc = 0.0
                for k in range(j, i):
                    acc += L[i, k] * Ut[j, k]
                Ut[j, i] = -acc / L[i, i]
        for i in range(s):          # W = Ut Ut^T (Ut upper triangular: k >= max(i, j))
            for j in range(i, s):
                acc = 0.0
                for k in range(j, s):
                    acc += Ut[i, k] * Ut[j, k]
                Wall[a2 + i * s + j] = acc
                Wall[a2 + j * s + i] = acc
        for i in range(s * s):
            Mall[a2 + i] = Wall[a2 + i]
        if feasible:
            continue
        W = m(Wall, a2, s)
        Rb = m(R, 0, s)             # s x s views of the smax x smax buffers (gemm reads the
        T1b = m(T1, 0, s)           # shapes of its arguments)
        assemble_block(H0, o2, s, b, kptr, kvar, eptr, er, ec, ev, z, A)
        for i in range(s):
            for j in range(s):
                Rb[i, j] = S[a2 + i * s + j] - A[i, j]
        gemm(W, Rb, T1b)            # M += W R W
        Mb = m(Mall, a2, s)
        for i in range(s):
            for j in range(s):
                acc = 0.0
                for q in range(s):
                    acc += T1b[i, q] * W[q, j]
                Mb[i, j] += acc
    return True


@jit
def _hessian_block_dense(b, s, bsz, o2, kptr, kvar, eptr, er, ec, ev, Uall, P, Ft, Hb, H):
    """H += sum over the variables of block b of <Ut^T F_i Ut, Ut^T F_j Ut> (= tr(W F_i W F_j)):
    the scaled F_i stacked by :func:`~.structure.congruence_stack` (as the interior-point
    kernel forms its F~_i), then their Gram matrix; the dense route of large blocks."""
    k0 = kptr[b]
    kb = kptr[b + 1] - k0
    congruence_stack(k0, kb, s, eptr, er, ec, ev, Uall, o2[b], P, 0, Ft, 0)
    F2 = mv(Ft, 0, kb, s * s)
    Hv = mv(Hb, 0, kb, kb)
    gemm(F2, F2.T, Hv)
    for i in range(kb):
        vi = kvar[k0 + i]
        for j in range(kb):
            vj = kvar[k0 + j]
            if vj >= vi:
                H[vi, vj] += Hv[i, j]


@jit
def _hessian_block_sparse(b, s, o2, kptr, kvar, eptr, er, ec, ev, Wall, H):
    """H_ij += tr(W F_i W F_j) over the variables of block b from the sparse F_i (entries
    (p, q) of F_i and (r, t) of F_j: F_i[p, q] F_j[r, t] W[q, r] W[t, p]); small blocks."""
    a2 = o2[b]
    for k in range(kptr[b], kptr[b + 1]):
        vi = kvar[k]
        for k2 in range(kptr[b], kptr[b + 1]):
            vj = kvar[k2]
            if vj < vi:
                continue
            acc = 0.0
            for q in range(eptr[k], eptr[k + 1]):
                p_ = er[q]
                q_ = ec[q]
                fv = ev[q]
                for q2 in range(eptr[k2], eptr[k2 + 1]):
                    acc += (fv * ev[q2] * Wall[a2 + q_ * s + er[q2]]
                            * Wall[a2 + ec[q2] * s + p_])
            H[vi, vj] += acc


@jit
def _newton_system(N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, Wall, Mall, Uall, P, Ft,
                   Hb, H, a):
    """H_ij = sum_b tr(W_b F_bi W_b F_bj), a_i = sum_b tr(M_b F_bi); block b by the dense
    route when ``dense[b]`` (see :func:`dense_blocks`), else from the sparse F."""
    for i in range(N):
        a[i] = 0.0
        for j in range(N):
            H[i, j] = 0.0
    for b in range(bsz.shape[0]):
        s = bsz[b]
        a2 = o2[b]
        for k in range(kptr[b], kptr[b + 1]):
            acc = 0.0
            for q in range(eptr[k], eptr[k + 1]):
                acc += ev[q] * Mall[a2 + ec[q] * s + er[q]]
            a[kvar[k]] += acc
        if kptr[b + 1] == kptr[b]:
            continue
        if dense[b]:
            _hessian_block_dense(b, s, bsz, o2, kptr, kvar, eptr, er, ec, ev, Uall, P, Ft, Hb,
                                 H)
        else:
            _hessian_block_sparse(b, s, o2, kptr, kvar, eptr, er, ec, ev, Wall, H)
    for i in range(N):
        for j in range(i):
            H[i, j] = H[j, i]


def dense_blocks(bsz: np.ndarray, kptr: np.ndarray, eptr: np.ndarray) -> np.ndarray:
    """Which blocks take the dense route of the Newton system.

    The sparse route costs one gather-multiply per pair of nonzeros of two variables of the
    block (``sum_{i <= j} nnz_i nnz_j``), the dense one ``kb s^3 + kb^2 s^2`` multiply-adds in
    two matrix products (kb variables, order s); a gather-multiply is taken to cost
    :data:`SPARSE_COST` multiply-adds of the products. The choice changes only the time, not
    the result beyond rounding.

    Parameters
    ----------
    bsz, kptr, eptr : ndarray of int
        Block orders, per-block variable pointers and per-pair nonzero pointers of
        :func:`~camt_mpc.online.solvers.ipm.structure.sparse_structure`.

    Returns
    -------
    ndarray of bool
        ``True`` for the blocks of the dense route.
    """
    out = np.zeros(len(bsz), dtype=np.bool_)
    for b, s in enumerate(bsz):
        nnz = np.diff(eptr[kptr[b]:kptr[b + 1] + 1]).astype(float)
        kb = len(nnz)
        sparse = 0.5 * (nnz.sum() ** 2 + (nnz ** 2).sum())
        out[b] = kb > 0 and SPARSE_COST * sparse > kb * s ** 3 + kb ** 2 * s ** 2
    return out


@jit
def _slack_step(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, dz, S, dS, A):
    """dS_b = G_b(z + dz) - S_b (= -r_b + sum_i dz_i F_bi)."""
    for b in range(bsz.shape[0]):
        s = bsz[b]
        a2 = o2[b]
        assemble_block(H0, o2, s, b, kptr, kvar, eptr, er, ec, ev, z, A)
        for k in range(kptr[b], kptr[b + 1]):
            di = dz[kvar[k]]
            for q in range(eptr[k], eptr[k + 1]):
                A[er[q], ec[q]] += di * ev[q]
        for i in range(s):
            for j in range(s):
                dS[a2 + i * s + j] = A[i, j] - S[a2 + i * s + j]


@jit
def _set_slacks_to_blocks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A):
    """S_b = G_b(z) exactly (r = 0)."""
    for b in range(bsz.shape[0]):
        s = bsz[b]
        a2 = o2[b]
        assemble_block(H0, o2, s, b, kptr, kvar, eptr, er, ec, ev, z, A)
        for i in range(s):
            for j in range(s):
                S[a2 + i * s + j] = A[i, j]


@jit
def _centre_kernel(N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, H0, z0, max_iter, tol,
                   z_out, min_step=0.0, max_infeasible=-1, decrement_ratio=np.inf):
    """Analytic centre of {z : G_b(z) >= 0}; returns (code, iterations, lambda).

    code 0 converged (the decrement measured <= tol), 4 converged (the self-concordance bound
    of the last full step <= tol; lambda is that bound), 1 iteration limit, 2 singular Newton
    system, 3 no admissible step, 6 given up early (the warm start's stops: an infeasible-phase
    step shorter than ``min_step``, still infeasible after ``max_infeasible`` steps (< 0: no
    limit), or a feasible-phase decrement above 1/4 that fell by less than
    ``decrement_ratio`` since the previous feasible step).
    """
    nb = bsz.shape[0]
    smax = 1
    for b in range(nb):
        smax = max(smax, bsz[b])
    T2n = o2[nb]
    S, dS, Wall, Mall = np.empty(T2n), np.empty(T2n), np.empty(T2n), np.empty(T2n)
    Uall = np.empty(T2n)
    kmax = 1
    for b in range(nb):
        kmax = max(kmax, kptr[b + 1] - kptr[b])
    P, Ft, Hb = np.empty(kmax * smax * smax), np.empty(kmax * smax * smax), np.empty(kmax * kmax)
    A, L = np.empty((smax, smax)), np.empty((smax, smax))
    R, T1 = np.empty((smax, smax)), np.empty((smax, smax))
    H, LH = np.empty((N, N)), np.empty((N, N))
    a, dz = np.empty(N), np.empty(N)
    z = z_out
    for i in range(N):
        z[i] = z0[i]
    feasible = _initial_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A, T1, L)
    lam = np.inf
    lam_prev = np.inf       # the decrement of the previous step if it was a feasible-phase one
    it = 0
    code = 1
    for it in range(max_iter):
        if not _inverse_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, feasible,
                               Wall, Mall, Uall, A, L, R, T1):
            return 3, it, lam
        _newton_system(N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, Wall, Mall, Uall, P, Ft,
                       Hb, H, a)
        if not chol(H, LH, N):
            if feasible:
                return 2, it, lam
            for i in range(N):      # Levenberg-Marquardt damping of the infeasible phase
                H[i, i] += INFEASIBLE_DAMPING * H[i, i]
            if not chol(H, LH, N):
                return 2, it, lam
        for i in range(N):
            dz[i] = a[i]
        cholsolve(LH, dz, N)
        lam2 = 0.0
        for i in range(N):
            lam2 += a[i] * dz[i]
        lam = math.sqrt(max(lam2, 0.0))
        if feasible and lam <= tol:
            code = 0
            break
        if feasible and lam > 0.25 and lam > decrement_ratio * lam_prev:
            return 6, it + 1, lam
        lam_prev = lam if feasible else np.inf
        _slack_step(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, dz, S, dS, A)
        bound = (lam / (1.0 - lam)) ** 2 if lam < 1.0 else np.inf
        if feasible and bound <= tol and _slacks_pd(S, dS, 1.0, o2, bsz, A, L):
            # quadratic phase: after this full step the decrement is <= (lam / (1 - lam))^2
            # (self-concordance), below tol; no further system is needed to confirm it
            for i in range(N):
                z[i] += dz[i]
            return 4, it + 1, bound
        # damped Newton (self-concordance) once feasible; backtracking keeps S positive definite
        t = 1.0 / (1.0 + lam) if feasible and lam > 0.25 else 1.0
        ok = False
        for _ in range(60):
            if _slacks_pd(S, dS, t, o2, bsz, A, L):
                ok = True
                break
            t *= 0.5
        if not ok:
            return 3, it, lam
        if not feasible and t < min_step:
            return 6, it + 1, lam
        for i in range(N):
            z[i] += t * dz[i]
        if feasible or t == 1.0:
            feasible = True     # a full step makes S = G(z) exactly
            _set_slacks_to_blocks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A)
        else:
            for i in range(T2n):
                S[i] += t * dS[i]
            if 0 <= max_infeasible <= it + 1:
                return 6, it + 1, lam
    return code, it + 1, lam


class AnalyticCentre:
    """Analytic centre of the near-optimal set of an :class:`OnlineProblem` (numba Newton).

    Parameters
    ----------
    prob : OnlineProblem
    rel_gap : float
        delta: the set is ``gamma <= (1 + delta) gamma*`` (> 0).
    warm_start : bool
        Start from the previous centre (else from the minimum-gamma point).
    tol : Tolerances
        ``tol.newton_tol`` is the convergence threshold of the Newton decrement.
    """

    name = "analytic-centre"

    def __init__(self, prob: OnlineProblem, rel_gap: float = DEFAULT_REL_GAP,
                 warm_start: bool = True, tol: Tolerances = DEFAULT_TOLERANCES) -> None:
        if not rel_gap > 0:
            raise ValueError(f"rel_gap must be > 0, got {rel_gap!r}")
        self.prob = prob
        self.rel_gap = float(rel_gap)
        self.warm_start = warm_start
        self.newton_tol = float(tol.newton_tol)
        n, N = prob.n, prob.n_vars
        F0, Fi = prob.lmi_form(np.zeros(n), np.zeros((prob.m, n)))
        # the level block gamma_max - gamma >= 0, appended as a 1 x 1 block
        lvl = np.zeros((N, 1, 1))
        lvl[N - 2, 0, 0] = -1.0
        F0 = [*F0, np.zeros((1, 1))]
        Fi = [*Fi, lvl]
        ints, self._ev, H0 = sparse_structure(F0, Fi)
        self._bsz, _o1, self._o2, self._kptr, self._kvar, _fo, self._eptr, self._er, \
            self._ec = ints
        self._dense = dense_blocks(self._bsz, self._kptr, self._eptr)
        self._H0_base = H0
        self._level_index = int(self._o2[len(F0) - 1])
        self._slots = DataSlots(prob, self._o2)
        self._N = N
        self._prev: np.ndarray | None = None
        #: the warm start when there is neither a previous centre nor a hint (e.g. the centre of
        #: the problem that defined the controller's initial gain); None: the minimum-gamma point
        self.home: np.ndarray | None = None
        self._z_out = np.zeros(N)
        self.last_lambda = math.nan
        #: how the last solve stopped: "decrement" (measured <= newton_tol), "bound" (the
        #: self-concordance bound of the last full step <= newton_tol), "" (not converged)
        self.last_stop = ""

    def _h0(self, xs: np.ndarray, Fs_prev: np.ndarray, gamma_max: float) -> np.ndarray:
        H0 = self._slots.fill(self._H0_base, xs, Fs_prev)
        H0[self._level_index] = gamma_max
        return H0

    def keep_as_home(self) -> None:
        """Make the last centre the warm start of last resort (see :meth:`solve`)."""
        self.home = None if self._prev is None else self._prev.copy()

    def reset(self) -> None:
        """Forget the previous centre (the next warm start is the hint or :attr:`home`)."""
        self._prev = None

    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray, z_star: np.ndarray,
              hint: np.ndarray | None = None) -> Solution:
        """The analytic centre for data ``(xs, Fs_prev)`` given a minimum-gamma point ``z_star``.

        Starts (each until Newton converges): the previous centre (at most
        :data:`WARM_NEWTON` iterations, given up early by the stops :data:`WARM_MIN_STEP`,
        :data:`WARM_INFEASIBLE` and :data:`WARM_DECREMENT_RATIO`), its :data:`BLEND` with
        ``z_star`` (given up when still infeasible after :data:`BLEND_INFEASIBLE` steps), then
        ``z_star``;
        ``hint`` (e.g. the centre another rung of the controller's alpha ladder applied last)
        stands in for the previous centre when there is none, and :attr:`home` when there is
        neither.

        Returns ``OPTIMAL`` with the centre, or ``NUMERICAL_ERROR`` (no point) when Newton did
        not converge or raised; the caller then keeps the minimum-gamma point (counted as a
        failed tie-break). A complex ``xs`` or ``Fs_prev`` is a :class:`ValueError`.
        """
        t0 = time.perf_counter()
        xs, Fs_prev = real_array("xs", xs, 1), real_array("Fs_prev", Fs_prev, 2)
        z_star = np.asarray(z_star, dtype=float)
        gamma_max = (1.0 + self.rel_gap) * float(z_star[-2])
        H0 = self._h0(xs, Fs_prev, gamma_max)
        warm = next((w for w in (self._prev, hint, self.home) if w is not None), None)
        # (kind, iteration limit, the early stops: min step, max infeasible steps, ratio)
        starts: list[tuple[str, int, float, int, float]] = [
            ("star", MAX_NEWTON, 0.0, -1, math.inf)]
        if self.warm_start and warm is not None:
            warm = np.asarray(warm, dtype=float)
            starts = [("warm", WARM_NEWTON, WARM_MIN_STEP, WARM_INFEASIBLE,
                       WARM_DECREMENT_RATIO),
                      ("blend", MAX_NEWTON, 0.0, BLEND_INFEASIBLE, math.inf), *starts]
        total = 0
        code, lam = -1, math.nan
        try:
            for kind, cap, min_step, max_infeasible, ratio in starts:
                z0 = (warm if kind == "warm" else z_star if kind == "star"
                      else BLEND * warm + (1.0 - BLEND) * z_star)
                code, iters, lam = _centre_kernel(
                    self._N, self._bsz, self._o2, self._kptr, self._kvar, self._eptr, self._er,
                    self._ec, self._ev, self._dense, H0, np.ascontiguousarray(z0, dtype=float),
                    cap, self.newton_tol, self._z_out, min_step, max_infeasible, ratio)
                total += int(iters)
                if code in (0, 4):
                    break
        except NUMERICAL_ERRORS as err:   # the arithmetic failed: a status, not an exception
            if not is_numerical_error(err):
                raise                     # a programming error is never a numerical failure
            self._prev = None
            self.last_lambda, self.last_stop = math.nan, ""
            return Solution(SolverStatus.NUMERICAL_ERROR, None, total,
                            time.perf_counter() - t0,
                            f"analytic centre: {type(err).__name__}: {err}")
        self.last_lambda = float(lam)
        self.last_stop = {0: "decrement", 4: "bound"}.get(int(code), "")
        dt = time.perf_counter() - t0
        if code not in (0, 4):
            self._prev = None
            return Solution(SolverStatus.NUMERICAL_ERROR, None, total, dt,
                            f"analytic centre: Newton code {code}, lambda {lam:.2e}")
        z = self._z_out.copy()
        self._prev = z.copy()
        return Solution(SolverStatus.OPTIMAL, z, total, dt, "")

    def warmup(self) -> float:
        """Compile (or load) the kernel with one centring at the origin; returns ms."""
        from camt_mpc.online.solvers.ipm import InteriorPointSolver

        t0 = time.perf_counter()
        xs, Fs = np.zeros(self.prob.n), np.zeros((self.prob.m, self.prob.n))
        sol = InteriorPointSolver(self.prob).solve(xs, Fs)
        if sol.solved:
            self.solve(xs, Fs, sol.z)
        self.reset()
        return 1e3 * (time.perf_counter() - t0)
