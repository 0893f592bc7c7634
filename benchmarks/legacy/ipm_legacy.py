"""Tailored primal-dual interior-point solver of the online LMI problem (issue 4).

The per-step problem of :mod:`camt_mpc.online.problem` is a small SDP in LMI ("dual") form

    min c^T x   s.t.   G_b(x) = F0_b + sum_i x_i Fi_b  >= 0   for every block b,

with 12 variables and blocks of orders 11, 11, 5, 5, 4, 1, 3, 3, 3 for the CAMT (p = 2, n = 3,
m = 1, nw = 1); any p, n, m, nw work. Only F0 of the (17) blocks changes from step to step.

Algorithm (``docs/solver.md`` has the derivation and references): the homogeneous self-dual
embedding of CVXOPT's ``conelp`` (Andersen, Dahl & Vandenberghe), restricted to semidefinite
cones, with the Nesterov-Todd scaling, the Mehrotra predictor-corrector, and a dense N x N Schur
complement ``M_ij = <W^-T Fi W^-1, W^-T Fj W^-1>`` assembled block by block from the sparse,
constant Fi, solved by Cholesky. Infeasibility is declared on an (approximate) Farkas
certificate: a dual point ``Z >= 0`` with ``||[<Fi, Z>]_i|| <= FEAS_TOL`` and
``sum_b <F0_b, Z_b> = -1``. Before "optimal" is returned, the point is checked in the kernel with
the acceptance test of :func:`camt_mpc.online.problem.verify` (tolerance halved), so the solver
never returns a point that the numpy verification rejects.

Warm start: the starting point is a blend ``WARM_WEIGHT * previous solution + (1 -
WARM_WEIGHT) * cold start of the base data`` (Skajaa, Andersen & Ye 2013; the cold partner is
computed once at construction); a warm-started solve that does not end optimal or infeasible
is repeated cold.

Everything numeric runs in one numba ``@njit(cache=True)`` kernel without LAPACK: small
Householder/QL eigensolvers (one eigendecomposition per block and iteration for the NT scaling
update), step lengths from a Gershgorin and a Cholesky pre-test (blocks that cannot limit the
step are skipped) and Laguerre's iteration on the Sturm recurrence of the tridiagonal form for
the blocks that can; BLAS (``np.dot``) only for products large enough to pay for the call.
"""

from __future__ import annotations

import math
import time

import numpy as np

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.solvers.base import Solution, SolverStatus
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

try:  # numba is a hard dependency; keep the import error readable
    import numba
    from numba import carray, njit, types
    from numba.extending import intrinsic
except ImportError as _err:  # pragma: no cover
    raise ImportError("camt_mpc.online.solvers.ipm needs numba") from _err

__all__ = ["MAX_ITER", "WARM_WEIGHT", "InteriorPointSolver", "warmup"]

#: Iteration limit of the interior-point method.
MAX_ITER = 100
#: Fraction of the distance to the boundary taken by the combined step.
STEP = 0.98
#: Exponent of the Mehrotra centering heuristic sigma = (1 - alpha_aff)^EXPON.
EXPON = 3
#: The self-check accepts a point when every block's min eigenvalue is >=
#: -VERIFY_SAFETY * verify_rel_tol * max(1, ||block||) (verify() uses factor 1).
VERIFY_SAFETY = 0.5
#: Primal and dual residual tolerances (relative, CVXOPT definitions) and absolute/relative gap
#: tolerance of the IPM. The primal feasibility that matters is enforced by the self-check.
FEAS_TOL = 1e-7
DFEAS_TOL = 1e-6
GAP_TOL = 1e-6
GAP_TOL_ABS = 1e-12
#: Reduced accuracy accepted only when the iteration cannot reach the full tolerances
#: (stall, lost accuracy, failed factorisation, iteration limit); the point must still pass
#: the self-check.
REDUCED_TOL = 1e-6
#: ... or with pres <= REDUCED_TOL and a relative suboptimality bound (gap plus dual residual
#: times ||x||, relative to |c'x|) <= SUBOPT_TOL (near-infeasible problems with a huge dual).
SUBOPT_TOL = 1e-5
#: Warm start: the starting point is WARM_WEIGHT * (previous solution) + (1 - WARM_WEIGHT) *
#: (standard cold starting point), tau = kappa = 1 (Skajaa, Andersen & Ye 2013).
WARM_WEIGHT = 0.9999

_INFO_KEYS = ("pres", "dres", "gap", "relgap", "pinfres", "tau", "kappa", "reduced", "subopt")
#: kernel return code -> (status, detail)
_STATUS = {0: (SolverStatus.OPTIMAL, ""), 1: (SolverStatus.INFEASIBLE, ""),
           2: (SolverStatus.MAX_ITER, ""), 3: (SolverStatus.TIME_LIMIT, ""),
           4: (SolverStatus.NUMERICAL_ERROR, "singular Schur complement"),
           5: (SolverStatus.NUMERICAL_ERROR, "numerical stall"),
           6: (SolverStatus.NUMERICAL_ERROR, "dual infeasible (problem unbounded)"),
           7: (SolverStatus.NUMERICAL_ERROR, "non-finite iterate"),
           8: (SolverStatus.NUMERICAL_ERROR, "scaling update failed"),
           9: (SolverStatus.NUMERICAL_ERROR, "work buffer too small")}


def _jit(fn):
    """``njit(cache=True)``, falling back to an uncached build when no cache dir is usable.

    Numba stores the cache next to this file, or (when that is not writable, e.g. a
    site-packages install) in the user-wide cache dir; ``NUMBA_CACHE_DIR`` overrides both. If
    no location is usable, numba refuses ``cache=True`` at decoration time; then compile in
    memory instead.
    """
    try:
        return njit(cache=True)(fn)
    except Exception:  # pragma: no cover - depends on the file system
        return njit(cache=False)(fn)


# =====================================================================================
# small dense kernels
# =====================================================================================
@_jit
def _chol(A, L, s):
    """Lower Cholesky factor of A[:s, :s] into L[:s, :s]; False if not positive definite."""
    for j in range(s):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j):
            L[i, j] = 0.0
        for i in range(j + 1, s):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
    return True


@_jit
def _tridiag(A, s, d, e, v, p):
    """Householder tridiagonalisation of symmetric A[:s, :s] (destroyed): diag d, off-diag e."""
    for k in range(s - 2):
        nrm = 0.0
        for i in range(k + 1, s):
            nrm += A[i, k] * A[i, k]
        d[k] = A[k, k]
        if nrm == 0.0:
            e[k] = 0.0
            continue
        nrm = math.sqrt(nrm)
        alpha = -nrm if A[k + 1, k] >= 0.0 else nrm
        vn = 0.0
        for i in range(k + 1, s):
            v[i] = A[i, k]
        v[k + 1] -= alpha
        for i in range(k + 1, s):
            vn += v[i] * v[i]
        e[k] = alpha
        if vn == 0.0:
            continue
        for i in range(k + 1, s):
            t = 0.0
            for j in range(k + 1, s):
                t += A[i, j] * v[j]
            p[i] = 2.0 * t / vn
        kk = 0.0
        for i in range(k + 1, s):
            kk += v[i] * p[i]
        kk /= vn
        for i in range(k + 1, s):
            p[i] -= kk * v[i]
        for i in range(k + 1, s):
            vi = v[i]
            pi = p[i]
            for j in range(k + 1, s):
                A[i, j] -= vi * p[j] + pi * v[j]
    if s >= 2:
        d[s - 2] = A[s - 2, s - 2]
        d[s - 1] = A[s - 1, s - 1]
        e[s - 2] = A[s - 1, s - 2]
    else:
        d[0] = A[0, 0]


@_jit
def _sturm(d, e, s, x):
    """Number of eigenvalues < x of the symmetric tridiagonal (d, e)."""
    pivmin = 1e-300
    cnt = 0
    q = d[0] - x
    if abs(q) < pivmin:
        q = -pivmin
    if q < 0.0:
        cnt += 1
    for i in range(1, s):
        q = d[i] - x - e[i - 1] * e[i - 1] / q
        if abs(q) < pivmin:
            q = -pivmin
        if q < 0.0:
            cnt += 1
    return cnt


@_jit
def _gersh_lo(d, e, s):
    lo = np.inf
    for i in range(s):
        r = 0.0
        if i > 0:
            r += abs(e[i - 1])
        if i < s - 1:
            r += abs(e[i])
        if d[i] - r < lo:
            lo = d[i] - r
    return lo


@_jit
def _neg_lmin(d, e, s, tcur, rtol):
    """max(tcur, -lambda_min) with -lambda_min over-estimated by at most a factor (1 + rtol).

    ``tcur >= 0``. Returns ``tcur`` when lambda_min >= -tcur (a single Sturm count). Otherwise
    Laguerre's iteration on the characteristic polynomial of the tridiagonal (d, e), started
    below the spectrum (Gershgorin): for a real-rooted polynomial it increases monotonically to
    lambda_min and converges cubically, so every iterate is a lower bound of lambda_min. The
    result is confirmed by a Sturm count (bisection as a fallback).
    """
    hi = -tcur
    if _sturm(d, e, s, hi) == 0:
        return tcur
    lo = _gersh_lo(d, e, s)
    lo = lo - 1e-14 * abs(lo) - 1e-300
    if not lo < hi:
        return -lo
    x = lo
    fs = float(s)
    for _ in range(40):
        # pivots q_i of T - x I and their first two derivatives in x
        q = d[0] - x
        if not q > 0.0:
            break
        q1 = -1.0
        q2 = 0.0
        g = q1 / q
        h = g * g
        for i in range(1, s):
            e2 = e[i - 1] * e[i - 1]
            iq = 1.0 / q
            iq2 = iq * iq
            qn = d[i] - x - e2 * iq
            q1n = -1.0 + e2 * q1 * iq2
            q2n = e2 * (q2 * iq2 - 2.0 * q1 * q1 * iq2 * iq)
            q = qn
            q1 = q1n
            q2 = q2n
            if not q > 0.0:
                break
            r = q1 / q
            g += r
            h += r * r - q2 / q
        if not q > 0.0:
            break
        # g = sum 1/(x - l_j) < 0, h = sum 1/(x - l_j)^2
        disc = (fs - 1.0) * (fs * h - g * g)
        if disc < 0.0:
            disc = 0.0
        den = g - math.sqrt(disc)
        if not den < 0.0:
            break
        dxl = -fs / den
        xn = x + dxl
        if not xn > x:
            break
        x = xn
        if dxl <= 0.25 * rtol * abs(x) or x >= hi:
            break
    # safety: x must be a lower bound of lambda_min (no eigenvalue below it)
    xl = x - 1e-12 * abs(x) - 1e-300
    if xl >= hi:
        return tcur
    if _sturm(d, e, s, xl) == 0:
        return -xl
    for _ in range(200):
        if hi - lo <= rtol * abs(lo):
            break
        mid = 0.5 * (lo + hi)
        if _sturm(d, e, s, mid) >= 1:
            hi = mid
        else:
            lo = mid
    return -lo


# =====================================================================================
# dense kernels for the NT scaling (no LAPACK: for orders <= ~15 this is faster)
# =====================================================================================
@_jit
def _tridiag_q(Wf, ao, s, d, e, qo, v, p):
    """Householder tridiagonalisation A = Qt^T T Qt of symmetric A (destroyed).

    A and Q are the s x s row-major matrices at Wf[ao:ao + s*s] and Wf[qo:qo + s*s]; all
    inner loops run over 1-d row views (contiguous, vectorisable). On return ``Q`` holds
    Qt = Q^T (the rows are the transformed basis vectors). ``v``, ``p``: work vectors (s).
    """
    A = _m(Wf, ao, s)
    Q = _m(Wf, qo, s)
    for i in range(s):
        Qi = _vv(Wf, qo + i * s, s)
        for j in range(s):
            Qi[j] = 1.0 if i == j else 0.0
    for k in range(s - 2):
        nrm = 0.0
        for i in range(k + 1, s):
            nrm += A[i, k] * A[i, k]
        d[k] = A[k, k]
        if nrm == 0.0:
            e[k] = 0.0
            continue
        nrm = math.sqrt(nrm)
        alpha = -nrm if A[k + 1, k] >= 0.0 else nrm
        for i in range(k + 1, s):
            v[i] = A[i, k]
        v[k + 1] -= alpha
        vn = 0.0
        for i in range(k + 1, s):
            vn += v[i] * v[i]
        e[k] = alpha
        if vn == 0.0:
            continue
        beta = 2.0 / vn
        # p = beta A22 v ; q = p - (v^T p / vn) v ; A22 -= v q^T + q v^T
        kk = 0.0
        for i in range(k + 1, s):
            Ai = _vv(Wf, ao + i * s, s)
            t = 0.0
            for j in range(k + 1, s):
                t += Ai[j] * v[j]
            t *= beta
            p[i] = t
            kk += v[i] * t
        kk /= vn
        for i in range(k + 1, s):
            p[i] -= kk * v[i]
        for i in range(k + 1, s):
            Ai = _vv(Wf, ao + i * s, s)
            vi = v[i]
            qi = p[i]
            for j in range(k + 1, s):
                Ai[j] -= vi * p[j] + qi * v[j]
        # Qt <- H_k Qt  (Qt = Q^T is accumulated: row operations are contiguous)
        # w = v^T Qt is kept in row k of A (no longer needed)
        w = _vv(Wf, ao + k * s, s)
        for j in range(s):
            w[j] = 0.0
        for i in range(k + 1, s):
            Qi = _vv(Wf, qo + i * s, s)
            vi = v[i]
            for j in range(s):
                w[j] += vi * Qi[j]
        for i in range(k + 1, s):
            Qi = _vv(Wf, qo + i * s, s)
            bvi = beta * v[i]
            for j in range(s):
                Qi[j] -= bvi * w[j]
    if s >= 2:
        d[s - 2] = A[s - 2, s - 2]
        d[s - 1] = A[s - 1, s - 1]
        e[s - 2] = A[s - 1, s - 2]
    else:
        d[0] = A[0, 0]
    e[s - 1] = 0.0
    return Q


@_jit
def _hyp(a, b):
    """sqrt(a^2 + b^2) without the cost of libm hypot (which guards over/underflow)."""
    aa = abs(a)
    bb = abs(b)
    mx = max(aa, bb)
    if mx > 1e150 or (mx < 1e-150 and mx > 0.0):
        return math.hypot(a, b)
    return math.sqrt(aa * aa + bb * bb)


@_jit
def _tql(d, e, s, zf, zo):
    """Implicit QL on the tridiagonal (d, e); eigenvectors accumulated into the *rows* of z.

    z is the s x s row-major matrix at zf[zo:zo + s*s]. With z = Qt from :func:`_tridiag_q`,
    row j of z is the eigenvector of d[j]. False on failure.
    """
    for l in range(s):
        it = 0
        while True:
            m = l
            while m < s - 1:
                dd = abs(d[m]) + abs(d[m + 1])
                if abs(e[m]) <= 2.2e-16 * dd:
                    break
                m += 1
            if m == l:
                break
            it += 1
            if it > 60:
                return False
            g = (d[l + 1] - d[l]) / (2.0 * e[l])
            r = _hyp(g, 1.0)
            g = d[m] - d[l] + e[l] / (g + (r if g >= 0.0 else -r))
            sn = 1.0
            cs = 1.0
            p = 0.0
            i = m - 1
            early = False
            while i >= l:
                f = sn * e[i]
                bb = cs * e[i]
                r = _hyp(f, g)
                e[i + 1] = r
                if r == 0.0:
                    d[i + 1] -= p
                    e[m] = 0.0
                    early = True
                    break
                sn = f / r
                cs = g / r
                g = d[i + 1] - p
                r = (d[i] - g) * sn + 2.0 * cs * bb
                p = sn * r
                d[i + 1] = g + p
                g = cs * r - bb
                z0 = _vv(zf, zo + i * s, s)        # rows i, i + 1 as 1-d views: the
                z1 = _vv(zf, zo + (i + 1) * s, s)  # rotation loop vectorises
                for k in range(s):
                    f = z1[k]
                    a = z0[k]
                    z1[k] = sn * a + cs * f
                    z0[k] = cs * a - sn * f
                i -= 1
            if early:
                continue
            d[l] -= p
            e[l] = g
            e[m] = 0.0
    return True


@_jit
def _cholsolve(L, y, n):
    """Solve (L L^T) x = y in place."""
    for i in range(n):
        t = y[i]
        for k in range(i):
            t -= L[i, k] * y[k]
        y[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = y[i]
        for k in range(i + 1, n):
            t -= L[k, i] * y[k]
        y[i] = t / L[i, i]


@_jit
def _lmin_bisect(A, s, d, e, v, p, rtol):
    """Lower bound of lambda_min(A) (A destroyed) by Sturm bisection to relative accuracy rtol."""
    _tridiag(A, s, d, e, v, p)
    lo = _gersh_lo(d, e, s)
    hi = -np.inf
    for i in range(s):
        r = 0.0
        if i > 0:
            r += abs(e[i - 1])
        if i < s - 1:
            r += abs(e[i])
        if d[i] + r > hi:
            hi = d[i] + r
    lo = lo - 1e-12 * abs(lo) - 1e-300
    hi = hi + 1e-12 * abs(hi) + 1e-300
    for _ in range(200):
        if hi - lo <= rtol * max(abs(lo), abs(hi), 1e-300):
            break
        mid = 0.5 * (lo + hi)
        if _sturm(d, e, s, mid) >= 1:
            hi = mid
        else:
            lo = mid
    return lo


#: Products with fewer multiply-adds than this are done with loops (a BLAS call costs ~0.2 us).
_BLAS_MIN = 400


@_jit
def _gemm(A, B, C):
    """C = A @ B (any layouts of A, B; C contiguous)."""
    m, k = A.shape
    n = B.shape[1]
    if m * k * n >= _BLAS_MIN:
        np.dot(A, B, C)
        return
    for i in range(m):
        for j in range(n):
            C[i, j] = 0.0
        for q in range(k):
            a = A[i, q]
            for j in range(n):
                C[i, j] += a * B[q, j]


@_jit
def _gemv(A, x, y):
    """y = A @ x."""
    m, k = A.shape
    if m * k >= _BLAS_MIN:
        np.dot(A, x, y)
        return
    for i in range(m):
        acc = 0.0
        for q in range(k):
            acc += A[i, q] * x[q]
        y[i] = acc


@_jit
def _gevm(x, A, y):
    """y = x @ A."""
    m, k = A.shape
    if m * k >= _BLAS_MIN:
        np.dot(x, A, y)
        return
    for j in range(k):
        y[j] = 0.0
    for i in range(m):
        a = x[i]
        for j in range(k):
            y[j] += a * A[i, j]


@_jit
def _transpose(A, B, s):
    """B[:s, :s] = A[:s, :s]^T."""
    for i in range(s):
        for j in range(s):
            B[i, j] = A[j, i]


@intrinsic
def _ptr_at(typingctx, arr, off):
    """Pointer to ``arr[off]`` (1-d float64 array), for :func:`_mv`."""
    sig = types.CPointer(types.float64)(arr, off)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.gep(ary.data, [args[1]])

    return sig, codegen


@_jit
def _mv(buf, off, r, c):
    """The r x c matrix stored (row-major, contiguous) at buf[off:off + r*c], as a view.

    A ``numba.carray`` on the raw pointer: unlike ``buf[...].reshape(...)`` (a runtime helper
    call plus reference counting, ~35 ns, several hundred times per iteration) it costs
    nothing. The view does not own a reference; ``buf`` must outlive it (it always does here:
    all buffers live for the whole kernel call).
    """
    return carray(_ptr_at(buf, off), (r, c))


@_jit
def _vv(buf, off, n):
    """buf[off:off + n] as a non-owning view (see :func:`_mv`)."""
    return carray(_ptr_at(buf, off), (n,))


@_jit
def _m(buf, off, s):
    """The s x s matrix stored (row-major, contiguous) at buf[off:off + s*s] (a view)."""
    return _mv(buf, off, s, s)


@_jit
def _nt_update(Sp, Zp, s, R, Rti, lam, W, d, e, v):
    """NT scaling of the pair (Sp, Zp) (both PD), composed into R and Rti = R^-T.

    With Sp = Ls Ls^T and Ls^T Zp Ls = V diag(w) V^T: lambda = sqrt(w),
    R~ = Ls V diag(lambda^-1/2) and R~^-T = Zp Ls V diag(lambda^-3/2); then R <- R R~,
    Rti <- Rti R~^-T and lam <- lambda. ``W`` is a flat work buffer of >= 6 s^2. False if a
    factorisation fails.
    """
    Ls = _m(W, 0, s)
    T1 = _m(W, s * s, s)
    T2 = _m(W, 2 * s * s, s)
    T3 = _m(W, 3 * s * s, s)
    T4 = _m(W, 4 * s * s, s)
    if not _chol(Sp, Ls, s):
        return False
    _gemm(Zp, Ls, T1)
    _gemm(Ls.T, T1, T2)
    for i in range(s):
        for j in range(i + 1, s):
            a = 0.5 * (T2[i, j] + T2[j, i])
            T2[i, j] = a
            T2[j, i] = a
    # lam is free until the eigenvalues are known: work vector of the tridiagonalisation
    _tridiag_q(W, 2 * s * s, s, d, e, 3 * s * s, v, lam)
    if not _tql(d, e, s, W, 3 * s * s):
        return False
    for j in range(s):
        if not d[j] > 0.0:
            return False
        lam[j] = math.sqrt(d[j])
    T5 = _m(W, 5 * s * s, s)
    _transpose(T3, T5, s)   # explicit V (BLAS NN is ~2x faster than NT at these sizes)
    _gemm(Ls, T5, T2)
    _gemm(T1, T5, T4)
    for j in range(s):
        v[j] = math.sqrt(lam[j])       # v is free again: sqrt(lambda), hoisted
    for i in range(s):
        for j in range(s):
            sl = v[j]
            T2[i, j] /= sl
            T4[i, j] /= sl * lam[j]
    _gemm(R, T2, Ls)
    _gemm(Rti, T4, T1)
    for i in range(s):
        for j in range(s):
            R[i, j] = Ls[i, j]
            Rti[i, j] = T1[i, j]
    return True


@_jit
def _self_check(xs, N, bsz, o2, kptr, kvar, eptr, er, ec, ev, H0, n_state, vtol, A, td, te,
                tv, tp):
    """The acceptance test of verify(), with the safety factor already in ``vtol``.

    Every block G_b(xs) must have lambda_min >= -vtol * max(1, nrm_b), nrm_b a lower bound of
    ||G_b||_2, and Q (the first n(n+1)/2 entries of xs, upper triangle row by row) must have
    lambda_min(Q) > 1e-12 ||Q||_F.
    """
    nb = bsz.shape[0]
    for b in range(nb):
        s = bsz[b]
        Hb = _m(H0, o2[b], s)
        for i in range(s):
            for j in range(s):
                A[i, j] = Hb[i, j]
        for k in range(kptr[b], kptr[b + 1]):
            xi = xs[kvar[k]]
            for q in range(eptr[k], eptr[k + 1]):
                A[er[q], ec[q]] += xi * ev[q]
        nf = 0.0
        nd = 0.0
        for i in range(s):
            nd = max(nd, abs(A[i, i]))
            for j in range(s):
                nf += A[i, j] * A[i, j]
        nrm = max(nd, math.sqrt(nf / s), 1.0)
        _tridiag(A, s, td, te, tv, tp)
        if _sturm(td, te, s, -vtol * nrm) > 0:
            return False
    n = n_state
    k = 0
    nf = 0.0
    for i in range(n):
        for j in range(i, n):
            A[i, j] = xs[k]
            A[j, i] = xs[k]
            nf += xs[k] * xs[k] * (1.0 if i == j else 2.0)
            k += 1
    _tridiag(A, n, td, te, tv, tp)
    if _sturm(td, te, n, 1e-12 * math.sqrt(nf)) > 0:
        return False
    return True


# =====================================================================================
# the solver kernel
# =====================================================================================
@_jit
def _work_len(T2n, n1, nft, ss, smax, kmax, N):
    """Length of the flat work buffer of :func:`_ipm_kernel`."""
    return 10 * T2n + n1 + 2 * nft + 15 * ss + 5 * smax + kmax + kmax * kmax + 2 * N * N + 7 * N


@_jit
def _ipm_kernel(N, bsz, o1, o2, kptr, kvar, fo, eptr, er, ec, ev, H0, c, L0, Z0c, n_state,
                omega, x_prev, S_prev, Z_prev, x0c, S0c, feastol, dfeastol, abstol, reltol,
                redtol, subtol, vtol, max_iter, deadline, verbose, work, xs, S_out, Z_out, info):
    """Homogeneous self-dual NT interior-point method for min c^T x, H0 + sum x_i F_i >= 0.

    Block b (order bsz[b]) is stored row-major at offset o2[b] of the flat matrix buffers
    (H0, Z0c, S_prev, Z_prev); the pairs k in [kptr[b], kptr[b+1]) list the variables kvar[k]
    that enter it, with the entries eptr[k]..eptr[k+1] of (er, ec, ev). ``omega`` in [0, 1)
    blends the previous solution (x_prev, S_prev, Z_prev) into the standard starting point
    (warm start; 0 = cold). Returns (code, x, iterations, info, S, Z) with S, Z the final
    normalised slack and dual iterates and info = [pres, dres, gap, relgap, pinfres, tau,
    kappa, reduced, subopt]. ``work`` (flat, >= :func:`_work_len` entries, contents irrelevant)
    holds all work arrays; ``xs`` (N), ``S_out``, ``Z_out`` (o2[nb]) and ``info`` (9) are
    the output arrays (returned).
    """
    nb = bsz.shape[0]
    K = kvar.shape[0]
    smax = 1
    kmax = 1
    nu = 0
    for b in range(nb):
        smax = max(smax, bsz[b])
        kmax = max(kmax, kptr[b + 1] - kptr[b])
        nu += bsz[b]
    T2n = o2[nb]
    ss = smax * smax
    # all work arrays are non-owning views into ``work`` (allocated once by the solver object;
    # no allocation and no reference counting per solve); length: _work_len()
    if (work.shape[0] < _work_len(T2n, o1[nb], fo[K], ss, smax, kmax, N)
            or xs.shape[0] < N or S_out.shape[0] < T2n or Z_out.shape[0] < T2n
            or info.shape[0] < 9):
        return 9, xs, 0, info, S_out, Z_out
    wo = 0
    R = _vv(work, wo, T2n)
    wo += T2n
    Rti = _vv(work, wo, T2n)
    wo += T2n
    Ht = _vv(work, wo, T2n)
    wo += T2n
    rzt = _vv(work, wo, T2n)
    wo += T2n
    U = _vv(work, wo, T2n)
    wo += T2n
    dzt = _vv(work, wo, T2n)
    wo += T2n
    dst = _vv(work, wo, T2n)
    wo += T2n
    dza = _vv(work, wo, T2n)
    wo += T2n
    dsa = _vv(work, wo, T2n)
    wo += T2n
    z1 = _vv(work, wo, T2n)
    wo += T2n
    lam = _vv(work, wo, o1[nb])
    wo += o1[nb]
    Ft = _vv(work, wo, fo[K])
    wo += fo[K]
    Tt = _vv(work, wo, fo[K])
    wo += fo[K]
    W = _vv(work, wo, 8 * ss)
    wo += 8 * ss
    A1 = _m(W, 0, smax)
    WN = _vv(work, wo, 6 * ss)
    wo += 6 * ss
    td = _vv(work, wo, smax)
    wo += smax
    te = _vv(work, wo, smax)
    wo += smax
    tv = _vv(work, wo, smax)
    wo += smax
    tp = _vv(work, wo, smax)
    wo += smax
    tq = _vv(work, wo, smax)
    wo += smax
    vb = _vv(work, wo, kmax)
    wo += kmax
    vf = _vv(work, wo, ss)
    wo += ss
    Mb = _vv(work, wo, kmax * kmax)
    wo += kmax * kmax
    M = _m(work, wo, N)
    wo += N * N
    LM = _m(work, wo, N)
    wo += N * N
    x = _vv(work, wo, N)
    wo += N
    rx = _vv(work, wo, N)
    wo += N
    hrx = _vv(work, wo, N)
    wo += N
    rhs = _vv(work, wo, N)
    wo += N
    dx = _vv(work, wo, N)
    wo += N
    x1 = _vv(work, wo, N)
    wo += N
    xbest = _vv(work, wo, N)
    wo += N
    Sm = S_out
    Zm = Z_out
    for i in range(N):
        xs[i] = 0.0
    for i in range(info.shape[0]):
        info[i] = np.nan
    info[7] = 0.0

    if omega > 0.0:
        # warm start: blend with the constant cold start (x0c, S0c) of the base data
        for i in range(N):
            rhs[i] = x0c[i]
        for i in range(T2n):
            Sm[i] = S0c[i]
        shift = 0.0
    else:
        # ------------------------------------------------------------ cold starting point
        # x0 = argmin ||H0 + sum x_i F_i||:  (G^T G) x0 = -[<F_i, H0>]
        for i in range(N):
            rhs[i] = 0.0
        for b in range(nb):
            Hb = _m(H0, o2[b], bsz[b])
            for k in range(kptr[b], kptr[b + 1]):
                acc = 0.0
                for q in range(eptr[k], eptr[k + 1]):
                    acc += ev[q] * Hb[er[q], ec[q]]
                rhs[kvar[k]] -= acc
        _cholsolve(L0, rhs, N)
        ts = -np.inf
        nrms = 0.0
        for b in range(nb):
            s = bsz[b]
            Sb = _m(Sm, o2[b], s)
            Hb = _m(H0, o2[b], s)
            for i in range(s):
                for j in range(s):
                    Sb[i, j] = Hb[i, j]
            for k in range(kptr[b], kptr[b + 1]):
                xi = rhs[kvar[k]]
                for q in range(eptr[k], eptr[k + 1]):
                    Sb[er[q], ec[q]] += xi * ev[q]
            Ab = _m(W, 0, s)
            for i in range(s):
                for j in range(s):
                    Ab[i, j] = Sb[i, j]
                    nrms += Sb[i, j] * Sb[i, j]
            lo = _lmin_bisect(Ab, s, td, te, tv, tp, 1e-6)
            if -lo > ts:
                ts = -lo
        nrms = math.sqrt(nrms)
        # shift into the interior: s0 += (1 + ts) I when ts = -lambda_min(s0) >= -1e-8 ||s0||
        shift = 1.0 + ts if ts >= -1e-8 * max(nrms, 1.0) else 0.0
    if True:
        om0 = 1.0 - omega
        for i in range(N):
            x[i] = omega * x_prev[i] + om0 * rhs[i]
        for b in range(nb):
            s = bsz[b]
            a2 = o2[b]
            for i in range(s):
                Sm[a2 + i * s + i] += shift
            for i in range(s * s):
                Sm[a2 + i] = omega * S_prev[a2 + i] + om0 * Sm[a2 + i]
                Zm[a2 + i] = omega * Z_prev[a2 + i] + om0 * Z0c[a2 + i]
            Rb = _m(R, a2, s)
            Rtib = _m(Rti, a2, s)
            for i in range(s):
                for j in range(s):
                    Rb[i, j] = 1.0 if i == j else 0.0
                    Rtib[i, j] = Rb[i, j]
            Ab = _m(W, 0, s)
            Sb = _m(Sm, a2, s)
            for i in range(s):
                for j in range(s):
                    Ab[i, j] = Sb[i, j]
            if not _nt_update(Ab, _m(Zm, a2, s), s, Rb, Rtib, _vv(lam, o1[b], s), WN, td,
                              te, tv):
                return 8, xs, 0, info, Sm, Zm
        tau = 1.0
        kappa = 1.0

    resx0 = 0.0
    for i in range(N):
        resx0 += c[i] * c[i]
    resx0 = max(1.0, math.sqrt(resx0))
    resz0 = 0.0
    for i in range(T2n):
        resz0 += H0[i] * H0[i]
    resz0 = max(1.0, math.sqrt(resz0))

    code = 2
    it = 0
    have_best = False
    best_meas = np.inf
    for it in range(max_iter + 1):
        if deadline > 0.0:
            with numba.objmode(now="float64"):
                now = time.perf_counter()
            if now > deadline:
                code = 3
                break
        # ------------------------------------------------ unscaled s = R L R^T, z = Rti L Rti^T
        for b in range(nb):
            s = bsz[b]
            a2 = o2[b]
            a1 = o1[b]
            Rb = _m(R, a2, s)
            Rtib = _m(Rti, a2, s)
            B1 = _m(W, 0, s)
            B2 = _m(W, ss, s)
            for j in range(s):
                tq[j] = math.sqrt(lam[a1 + j])
            for i in range(s):
                for j in range(s):
                    sl = tq[j]
                    B1[i, j] = Rb[i, j] * sl
                    B2[i, j] = Rtib[i, j] * sl
            B3 = _m(W, 2 * ss, s)
            _transpose(B1, B3, s)
            _gemm(B1, B3, _m(Sm, a2, s))
            _transpose(B2, B3, s)
            _gemm(B2, B3, _m(Zm, a2, s))
        # ------------------------------------------------ residuals (unscaled)
        for i in range(N):
            hrx[i] = 0.0
        for b in range(nb):
            Zb = _m(Zm, o2[b], bsz[b])
            for k in range(kptr[b], kptr[b + 1]):
                acc = 0.0
                for q in range(eptr[k], eptr[k + 1]):
                    acc += ev[q] * Zb[er[q], ec[q]]
                hrx[kvar[k]] += acc
        cx = 0.0
        nhrx = 0.0
        nrx = 0.0
        for i in range(N):
            rx[i] = c[i] * tau - hrx[i]
            cx += c[i] * x[i]
            nhrx += hrx[i] * hrx[i]
            nrx += rx[i] * rx[i]
        nhrx = math.sqrt(nhrx)
        nrx = math.sqrt(nrx)
        hz = 0.0
        nhrz = 0.0
        nrz = 0.0
        for b in range(nb):
            s = bsz[b]
            a2 = o2[b]
            Sb = _m(Sm, a2, s)
            Zb = _m(Zm, a2, s)
            Hb = _m(H0, a2, s)
            B1 = _m(W, 0, s)
            for i in range(s):
                for j in range(s):
                    B1[i, j] = Sb[i, j]
                    hz += Hb[i, j] * Zb[i, j]
            for k in range(kptr[b], kptr[b + 1]):
                xi = x[kvar[k]]
                for q in range(eptr[k], eptr[k + 1]):
                    B1[er[q], ec[q]] -= xi * ev[q]
            for i in range(s):
                for j in range(s):
                    nhrz += B1[i, j] * B1[i, j]
                    t = B1[i, j] - tau * Hb[i, j]
                    B1[i, j] = t
                    nrz += t * t
            # scaled data of the block: rzt = Rti^T rho_z Rti, Ht = Rti^T H0 Rti, Ft
            Rtib = _m(Rti, a2, s)
            B2 = _m(W, ss, s)
            _gemm(B1, Rtib, B2)
            _gemm(Rtib.T, B2, _m(rzt, a2, s))
            _gemm(Hb, Rtib, B2)
            _gemm(Rtib.T, B2, _m(Ht, a2, s))
            k0 = kptr[b]
            k1 = kptr[b + 1]
            kb = k1 - k0
            if kb > 0:
                # Pw = [F_1 Rti | ... | F_kb Rti] (s x kb s, contiguous scatter), so that the
                # stacked [Rti^T F_i] = Pw^T and Ft = Pw^T Rti
                ws = kb * s
                Pw = _mv(Tt, fo[k0], s, ws)
                for i in range(kb * s * s):
                    Tt[fo[k0] + i] = 0.0
                for kk in range(kb):
                    k = k0 + kk
                    for q in range(eptr[k], eptr[k + 1]):
                        vv = ev[q]
                        prow = _vv(Tt, fo[k0] + er[q] * ws + kk * s, s)
                        rrow = _vv(Rti, a2 + ec[q] * s, s)
                        for j in range(s):
                            prow[j] += vv * rrow[j]
                _gemm(Pw.T, Rtib, _mv(Ft, fo[k0], kb * s, s))
        nhrz = math.sqrt(nhrz)
        nrz = math.sqrt(nrz)
        rt = kappa + cx + hz
        gap = 0.0
        for i in range(o1[nb]):
            gap += lam[i] * lam[i]
        mu = (gap + tau * kappa) / (nu + 1)
        gap = gap / (tau * tau)
        pcost = cx / tau
        dcost = -hz / tau
        relgap = np.inf
        if pcost < 0.0:
            relgap = gap / -pcost
        elif dcost > 0.0:
            relgap = gap / dcost
        pres = nrz / tau / resz0
        dres = nrx / tau / resx0
        pinfres = np.inf
        if hz < 0.0:
            pinfres = nhrx / resx0 / (-hz)
        info[0] = pres
        info[1] = dres
        info[2] = gap
        info[3] = relgap
        info[4] = pinfres
        info[5] = tau
        info[6] = kappa
        if verbose:
            print(it, pcost, dcost, gap, pres, dres, pinfres, tau, kappa)
        if not (math.isfinite(pres) and math.isfinite(dres) and math.isfinite(gap)
                and math.isfinite(tau)):
            code = 7
            break
        # bound on the relative suboptimality of x/tau from the approximate dual point z/tau:
        # c'x' >= -<h, z>/tau - ||rho_x||/tau ||x'|| for every feasible x'; evaluated with
        # ||x'|| = ||x/tau|| (meaningful when the dual is huge, e.g. near-infeasible problems)
        nxs = 0.0
        for i in range(N):
            nxs += x[i] * x[i]
        nxs = math.sqrt(nxs) / tau
        sub = (max(gap, 0.0) + nrx / tau * nxs) / max(abs(pcost), 1e-300)
        info[8] = sub
        if verbose:
            print("   subopt", sub)
        if pres <= redtol and ((dres <= redtol and (gap <= abstol or relgap <= redtol))
                               or sub <= subtol):
            for i in range(N):
                xs[i] = x[i] / tau
            if pres <= feastol and dres <= dfeastol and (gap <= abstol or relgap <= reltol):
                if _self_check(xs, N, bsz, o2, kptr, kvar, eptr, er, ec, ev, H0, n_state, vtol,
                               A1, td, te, tv, tp):
                    code = 0
                    break
            meas = max(pres, min(max(dres, min(gap, relgap)), sub))
            if meas < best_meas:
                best_meas = meas
                have_best = True
                for i in range(N):
                    xbest[i] = xs[i]
        if have_best and max(pres, dres) > 100.0 * best_meas:
            code = 5   # the iteration has lost accuracy: stop, fall back to the best iterate
            break
        if pinfres <= feastol:
            code = 1
            break
        if cx < 0.0 and nhrz / resz0 / (-cx) <= feastol:
            code = 6
            break
        if it == max_iter:
            code = 2
            break

        # ------------------------------------------------ Schur complement M = G~^T G~
        for i in range(N):
            for j in range(N):
                M[i, j] = 0.0
        for b in range(nb):
            s = bsz[b]
            k0 = kptr[b]
            kb = kptr[b + 1] - k0
            if kb == 0:
                continue
            F2 = _mv(Ft, fo[k0], kb, s * s)
            Mv = _mv(Mb, 0, kb, kb)
            _gemm(F2, F2.T, Mv)
            for i in range(kb):
                ii = kvar[k0 + i]
                for j in range(kb):
                    M[ii, kvar[k0 + j]] += Mv[i, j]
        for i in range(N):
            for j in range(i + 1, N):
                a = 0.5 * (M[i, j] + M[j, i])
                M[i, j] = a
                M[j, i] = a
        if not _chol(M, LM, N):
            dmax = 0.0
            for i in range(N):
                dmax = max(dmax, M[i, i])
            for i in range(N):
                M[i, i] += 1e-13 * dmax + 1e-300
            if not _chol(M, LM, N):
                code = 4
                break
        # x1: M x1 = G~^T h~ - c = -[<Ft_i, Ht>] - c ; z1 = G~ x1 - h~ = -Ht - sum x1_i Ft_i
        for i in range(N):
            x1[i] = -c[i]
        for b in range(nb):
            s = bsz[b]
            k0 = kptr[b]
            kb = kptr[b + 1] - k0
            if kb == 0:
                continue
            F2 = _mv(Ft, fo[k0], kb, s * s)
            _gemv(F2, _vv(Ht, o2[b], s * s), _vv(vb, 0, kb))
            for i in range(kb):
                x1[kvar[k0 + i]] -= vb[i]
        _cholsolve(LM, x1, N)
        nz1 = 0.0
        for b in range(nb):
            s = bsz[b]
            a2 = o2[b]
            k0 = kptr[b]
            kb = kptr[b + 1] - k0
            if kb > 0:
                F2 = _mv(Ft, fo[k0], kb, s * s)
                for i in range(kb):
                    vb[i] = x1[kvar[k0 + i]]
                _gevm(_vv(vb, 0, kb), F2, _vv(vf, 0, s * s))
            else:
                for i in range(s * s):
                    vf[i] = 0.0
            for i in range(s * s):
                t = -Ht[a2 + i] - vf[i]
                z1[a2 + i] = t
                nz1 += t * t

        sigma = 0.0
        step = 0.0
        dtau = 0.0
        dkap = 0.0
        dtau_a = 0.0
        dkap_a = 0.0
        for ipass in range(2):
            om = 1.0 - sigma
            # U = lambda o\ r_s, r_s = -lambda o lambda + sigma mu I - (dsa o dza)
            for b in range(nb):
                s = bsz[b]
                a2 = o2[b]
                a1 = o1[b]
                B1 = _m(W, 0, s)
                if ipass == 1:
                    _gemm(_m(dsa, a2, s), _m(dza, a2, s), B1)
                Ub = _m(U, a2, s)
                for r in range(s):
                    for q in range(s):
                        rs = 0.0
                        if r == q:
                            rs = -lam[a1 + r] * lam[a1 + r] + sigma * mu
                        if ipass == 1:
                            rs -= 0.5 * (B1[r, q] + B1[q, r])
                        Ub[r, q] = 2.0 * rs / (lam[a1 + r] + lam[a1 + q])
            rk = -tau * kappa + sigma * mu
            if ipass == 1:
                rk -= dtau_a * dkap_a
            # dx0: M dx0 = -om rho_x + [<Ft_i, U + om rzt>]
            for i in range(N):
                dx[i] = -om * rx[i]
            for b in range(nb):
                s = bsz[b]
                a2 = o2[b]
                for i in range(s * s):
                    dst[a2 + i] = U[a2 + i] + om * rzt[a2 + i]
                k0 = kptr[b]
                kb = kptr[b + 1] - k0
                if kb == 0:
                    continue
                F2 = _mv(Ft, fo[k0], kb, s * s)
                _gemv(F2, _vv(dst, a2, s * s), _vv(vb, 0, kb))
                for i in range(kb):
                    dx[kvar[k0 + i]] += vb[i]
            _cholsolve(LM, dx, N)
            # dz0~ = U + om rzt - sum dx0_i Ft_i
            hdz = 0.0
            cdx = 0.0
            for i in range(N):
                cdx += c[i] * dx[i]
            for b in range(nb):
                s = bsz[b]
                a2 = o2[b]
                k0 = kptr[b]
                kb = kptr[b + 1] - k0
                if kb > 0:
                    F2 = _mv(Ft, fo[k0], kb, s * s)
                    for i in range(kb):
                        vb[i] = dx[kvar[k0 + i]]
                    _gevm(_vv(vb, 0, kb), F2, _vv(vf, 0, s * s))
                else:
                    for i in range(s * s):
                        vf[i] = 0.0
                for i in range(s * s):
                    t = dst[a2 + i] - vf[i]
                    dzt[a2 + i] = t
                    hdz += Ht[a2 + i] * t
            bt = -om * rt
            dtau = -(bt - rk / tau - cdx - hdz) / (kappa / tau + nz1)
            dkap = (rk - kappa * dtau) / tau
            for i in range(N):
                dx[i] += dtau * x1[i]
            for b in range(nb):
                s = bsz[b]
                a2 = o2[b]
                Dz = _m(dzt, a2, s)
                Ds = _m(dst, a2, s)
                Z1 = _m(z1, a2, s)
                Ub = _m(U, a2, s)
                for r in range(s):
                    for q in range(r, s):
                        a = 0.5 * (Dz[r, q] + Dz[q, r]) + dtau * 0.5 * (Z1[r, q] + Z1[q, r])
                        Dz[r, q] = a
                        Dz[q, r] = a
                        a3 = 0.5 * (Ub[r, q] + Ub[q, r]) - a
                        Ds[r, q] = a3
                        Ds[q, r] = a3
            # ---- step length: max t of -lambda_min(Lambda^-1/2 D Lambda^-1/2), -dtau/tau, ...
            # (t starts at the cap: a step longer than 1 is never taken)
            t = 1.0 if ipass == 0 else STEP
            rtol = 3e-2 if ipass == 0 else 1e-3
            for b in range(nb):
                s = bsz[b]
                a2 = o2[b]
                a1 = o1[b]
                for r in range(s):
                    tq[r] = 1.0 / math.sqrt(lam[a1 + r])
                B1 = _m(W, 0, s)
                B4 = _m(W, 3 * ss, s)
                for kk in range(2):
                    D = _m(dst, a2, s) if kk == 0 else _m(dzt, a2, s)
                    glo = np.inf
                    for r in range(s):
                        acc = 0.0
                        for q in range(s):
                            a = D[r, q] * tq[r] * tq[q]
                            B1[r, q] = a
                            if q != r:
                                acc += abs(a)
                        if B1[r, r] - acc < glo:
                            glo = B1[r, r] - acc
                    if glo >= -t:
                        continue   # Gershgorin: this block cannot bind
                    # Cholesky test of B + t I: this block cannot bind if it is PD
                    for r in range(s):
                        B1[r, r] += t
                    ok = _chol(B1, B4, s)
                    for r in range(s):
                        B1[r, r] -= t
                    if ok:
                        continue
                    _tridiag(B1, s, td, te, tv, tp)
                    t = _neg_lmin(td, te, s, t, rtol)
            if -dtau / tau > t:
                t = -dtau / tau
            if -dkap / kappa > t:
                t = -dkap / kappa
            if ipass == 0:
                step = 1.0 if t <= 1.0 else 1.0 / t
                sigma = (1.0 - step) ** EXPON
                for i in range(T2n):
                    dsa[i] = dst[i]
                    dza[i] = dzt[i]
                dtau_a = dtau
                dkap_a = dkap
            else:
                step = 1.0 if t <= STEP else STEP / t
        if verbose:
            print("   step", step, "sigma", sigma)
        if not (step > 1e-10):
            code = 5
            break
        # ------------------------------------------------ update iterate and scaling
        for i in range(N):
            x[i] += step * dx[i]
        tau += step * dtau
        kappa += step * dkap
        failed = False
        for b in range(nb):
            s = bsz[b]
            a2 = o2[b]
            a1 = o1[b]
            Ds = _m(dst, a2, s)
            Dz = _m(dzt, a2, s)
            B2 = _m(W, ss, s)
            B3 = _m(W, 2 * ss, s)
            for r in range(s):
                for q in range(s):
                    base = lam[a1 + r] if r == q else 0.0
                    B2[r, q] = base + step * Ds[r, q]
                    B3[r, q] = base + step * Dz[r, q]
            if not _nt_update(B2, B3, s, _m(R, a2, s), _m(Rti, a2, s), _vv(lam, a1, s), WN,
                              td, te, tv):
                failed = True
                break
        if failed:
            code = 8
            break
    if code != 0 and code != 1 and code != 3 and have_best:
        if _self_check(xbest, N, bsz, o2, kptr, kvar, eptr, er, ec, ev, H0, n_state, vtol,
                       A1, td, te, tv, tp):
            code = 0
            info[7] = 1.0
            for i in range(N):
                xs[i] = xbest[i]
    # final normalised iterates (for warm starts)
    for b in range(nb):
        s = bsz[b]
        a2 = o2[b]
        a1 = o1[b]
        Rb = _m(R, a2, s)
        Rtib = _m(Rti, a2, s)
        B1 = _m(W, 0, s)
        B2 = _m(W, ss, s)
        for j in range(s):
            tq[j] = math.sqrt(lam[a1 + j] / tau)
        for i in range(s):
            for j in range(s):
                sl = tq[j]
                B1[i, j] = Rb[i, j] * sl
                B2[i, j] = Rtib[i, j] * sl
        B3 = _m(W, 2 * ss, s)
        _transpose(B1, B3, s)
        _gemm(B1, B3, _m(Sm, a2, s))
        _transpose(B2, B3, s)
        _gemm(B2, B3, _m(Zm, a2, s))
    return code, xs, it, info, Sm, Zm


# =====================================================================================
# Python front end
# =====================================================================================
def _sparse_structure(F0: list[np.ndarray], Fi: list[np.ndarray]):
    """Packed storage of the LMI data for the kernel.

    Block b (order bsz[b]) lives row-major at offset o2[b] of flat s^2-buffers and o1[b] of flat
    s-buffers. For every block the pairs k in [kptr[b], kptr[b+1]) list the variables kvar[k]
    that enter it (ascending), with the nonzero entries eptr[k]..eptr[k+1] of the symmetrised
    F_i (both triangles) in (er, ec, ev); fo[k] is the offset of pair k in the buffer of scaled
    F_i (blocks contiguous).
    """
    nb = len(F0)
    N = Fi[0].shape[0]
    bsz = np.array([f.shape[0] for f in F0], dtype=np.int64)
    o1 = np.concatenate([[0], np.cumsum(bsz)]).astype(np.int64)
    o2 = np.concatenate([[0], np.cumsum(bsz ** 2)]).astype(np.int64)
    kptr = [0]
    kvar, eptr, fo, rows, cols, vals = [], [0], [0], [], [], []
    for b in range(nb):
        for i in range(N):
            Fb = 0.5 * (Fi[b][i] + Fi[b][i].T)
            r, cc = np.nonzero(Fb)
            if len(r) == 0:
                continue
            kvar.append(i)
            rows.append(r)
            cols.append(cc)
            vals.append(Fb[r, cc])
            eptr.append(eptr[-1] + len(r))
            fo.append(fo[-1] + int(bsz[b]) ** 2)
        kptr.append(len(kvar))
    H0 = np.concatenate([(0.5 * (f + f.T)).ravel() for f in F0])
    ints = (bsz, o1, o2, np.array(kptr), np.array(kvar), np.array(fo), np.array(eptr),
            np.concatenate(rows), np.concatenate(cols))
    ints = tuple(np.ascontiguousarray(a, dtype=np.int64) for a in ints)
    return (*ints, np.concatenate(vals).astype(float)), H0


class InteriorPointSolver:
    """Tailored NT/HSDE interior-point solver of :class:`OnlineProblem` (numba).

    Parameters
    ----------
    prob : OnlineProblem
    tol : Tolerances
        ``verify_rel_tol`` defines the acceptance test of the returned point (applied in the
        kernel with the factor ``VERIFY_SAFETY``). The IPM stopping tolerances are the module
        constants ``FEAS_TOL``, ``DFEAS_TOL``, ``GAP_TOL`` (and ``REDUCED_TOL`` for the
        fallback).
    time_budget_s : float or None
        Wall-time budget of one :meth:`solve` call; when exceeded, the status is
        ``"time_limit"`` and no point is returned (checked once per iteration and at the end).
    warm_start : bool
        Start from a blend of the previous optimal point (default True).
    warm_weight : float
        Blend weight in [0, 1) of the previous point.
    """

    name = "ipm"

    def __init__(self, prob: OnlineProblem, tol: Tolerances = DEFAULT_TOLERANCES,
                 time_budget_s: float | None = None, *, warm_start: bool = True,
                 warm_weight: float = WARM_WEIGHT) -> None:
        if time_budget_s is not None and not time_budget_s > 0:
            raise ValueError(f"time_budget_s must be > 0 or None, got {time_budget_s!r}")
        if not 0.0 <= warm_weight < 1.0:
            raise ValueError(f"warm_weight must be in [0, 1), got {warm_weight!r}")
        self.prob = prob
        self.tol = tol
        self.time_budget_s = time_budget_s
        self.max_iter = MAX_ITER
        self.verbose = 0
        #: warm start from the previous optimal point (blend weight ``warm_weight``)
        self.warm_start = bool(warm_start)
        self.warm_weight = float(warm_weight)
        #: number of warm-started solves that had to be repeated cold
        self.n_cold_retries = 0
        self.last_info: dict[str, float] = {}
        n, p, nw = prob.n, prob.p, prob.nw
        rng = np.random.default_rng(12345)
        xs0 = np.zeros(n)
        F0, Fi = prob.lmi_form(xs0, np.zeros((prob.m, n)))
        self._F0_base = F0
        self._struct, H0 = _sparse_structure(F0, Fi)
        self._o2 = self._struct[2]
        self._H0_base = H0
        self._c = prob.objective().astype(float)
        N = prob.n_vars
        # the per-step data: v_l enters F0 of block (17)_l at (0, 1 + nw + k) and (1 + nw + k, 0)
        names = prob.block_names()
        self._b17 = np.array([names.index(f"(17)_{l + 1}") for l in range(p)], dtype=np.int64)
        j0 = 1 + nw
        s17 = 1 + nw + n
        self._idx_row = np.concatenate([self._o2[b] + j0 + np.arange(n) for b in self._b17])
        self._idx_col = np.concatenate([self._o2[b] + (j0 + np.arange(n)) * s17
                                        for b in self._b17])
        self._fast_f0 = self._check_fast_f0(rng, Fi)
        # starting point data (constant): M0 = G^T G, z0 = argmin ||z|| s.t. G^T z + c = 0
        M0 = np.zeros((N, N))
        dense = [np.stack([0.5 * (F + F.T) for F in Fb]) for Fb in Fi]  # (N, s, s) per block
        for Db in dense:
            flat = Db.reshape(N, -1)
            M0 += flat @ flat.T
        try:
            L0 = np.linalg.cholesky(M0)
        except np.linalg.LinAlgError as err:
            raise ValueError("the LMI map x -> sum x_i F_i is not injective") from err
        w = np.linalg.solve(M0, self._c)  # z0 = G w with M0 w = -c, G w = -sum w_i F_i
        Zb = [np.tensordot(w, Db, axes=1) for Db in dense]
        tz = max(-np.linalg.eigvalsh(Z)[0] for Z in Zb)
        nrmz = float(np.sqrt(sum(np.sum(Z ** 2) for Z in Zb)))
        if tz >= -1e-8 * max(nrmz, 1.0):
            Zb = [Z + (1.0 + tz) * np.eye(Z.shape[0]) for Z in Zb]
        Z0 = np.concatenate([Z.ravel() for Z in Zb])
        self._L0 = np.ascontiguousarray(L0)
        self._Z0 = Z0
        self._zero_x = np.zeros(N)
        self._zero_S = np.zeros_like(H0)
        self._prev = None
        # work and output buffers of the kernel (allocated once; outputs are copied by solve)
        bsz, o1, o2, kptr, fo = (self._struct[j] for j in (0, 1, 2, 3, 5))
        nbl = len(bsz)
        smax = max(1, int(bsz.max()))
        kmax = max(1, int(np.max(np.diff(kptr))))
        T2n = int(o2[nbl])
        self._work = np.empty(int(_work_len(T2n, int(o1[nbl]), int(fo[-1]), smax * smax, smax,
                                            kmax, N)))
        self._xs_out = np.zeros(N)
        self._S_out = np.zeros(T2n)
        self._Z_out = np.zeros(T2n)
        self._info = np.zeros(9)
        # constant cold start of the base data (xs = 0), blended into warm starts
        x0c = np.linalg.solve(M0, -np.array([sum(float(np.sum(Db[i] * (0.5 * (f + f.T))))
                                                for Db, f in zip(dense, F0, strict=True))
                                            for i in range(N)]))
        S0b = [0.5 * (f + f.T) + np.tensordot(x0c, Db, axes=1) for Db, f in zip(dense, F0,
                                                                              strict=True)]
        ts = max(-np.linalg.eigvalsh(S)[0] for S in S0b)
        nrms = float(np.sqrt(sum(np.sum(S ** 2) for S in S0b)))
        if ts >= -1e-8 * max(nrms, 1.0):
            S0b = [S + (1.0 + ts) * np.eye(S.shape[0]) for S in S0b]
        self._x0c = np.ascontiguousarray(x0c)
        self._S0c = np.concatenate([S.ravel() for S in S0b])

    # ------------------------------------------------------------------ data
    def _check_fast_f0(self, rng: np.random.Generator, Fi_ref: list[np.ndarray]) -> bool:
        """Confirm that F0 = F0(0) + placement of v_l and that the F_i do not depend on the data."""
        prob = self.prob
        xs = rng.normal(size=prob.n)
        Fs = rng.normal(size=(prob.m, prob.n))
        F0, Fi = prob.lmi_form(xs, Fs)
        fast = self._h0(xs, Fs, force_fast=True)
        ok = np.allclose(fast, np.concatenate([f.ravel() for f in F0]), rtol=1e-13, atol=1e-13)
        ok = ok and all(np.array_equal(a, b) for a, b in zip(Fi, Fi_ref, strict=True))
        return bool(ok)

    def _h0(self, xs: np.ndarray, Fs_prev: np.ndarray, force_fast: bool = False) -> np.ndarray:
        prob = self.prob
        if not (force_fast or self._fast_f0):
            F0, _ = prob.lmi_form(xs, Fs_prev)
            return np.concatenate([(0.5 * (f + f.T)).ravel() for f in F0])
        V = prob.vertex_images(xs, Fs_prev)
        H0 = self._H0_base.copy()
        H0[self._idx_row] = V.ravel()
        H0[self._idx_col] = V.ravel()
        return H0

    def reset(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._prev = None

    # ------------------------------------------------------------------ solve
    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray) -> Solution:
        """Solve the problem for scaled state ``xs`` and scaled previous gain ``Fs_prev``.

        A warm-started solve that ends neither optimal nor infeasible is repeated from the cold
        starting point (within the time budget). "optimal" is only returned for a point that
        passed the in-kernel :func:`verify` test.
        """
        t0 = time.perf_counter()
        deadline = t0 + self.time_budget_s if self.time_budget_s is not None else -1.0
        try:
            xs = np.asarray(xs, dtype=float).reshape(-1)
            Fs_prev = np.atleast_2d(np.asarray(Fs_prev, dtype=float))
            if xs.shape != (self.prob.n,) or Fs_prev.shape != (self.prob.m, self.prob.n):
                return Solution(SolverStatus.INVALID_DATA, None, 0, time.perf_counter() - t0,
                                "mis-shaped data")
            if not (np.isfinite(xs).all() and np.isfinite(Fs_prev).all()):
                return Solution(SolverStatus.INVALID_DATA, None, 0, time.perf_counter() - t0,
                                "non-finite data")
            H0 = self._h0(xs, Fs_prev)
            warm = self.warm_start and self._prev is not None
            code, z, iters, info, S_out, Z_out = self._run(H0, warm, deadline)
            total = int(iters)
            if warm and code not in (0, 1, 3):
                self.n_cold_retries += 1
                code, z, iters, info, S_out, Z_out = self._run(H0, False, deadline)
                total += int(iters)
        except Exception as err:  # noqa: BLE001 - report, never raise into the control loop
            self._prev = None
            return Solution(SolverStatus.NUMERICAL_ERROR, None, -1, time.perf_counter() - t0,
                            f"{type(err).__name__}: {err}")
        dt = time.perf_counter() - t0
        self.last_info = dict(zip(_INFO_KEYS, info.tolist(), strict=True))
        self.last_info["warm"] = float(warm)
        if code == 0:
            self._prev = (z.copy(), S_out.copy(), Z_out.copy())
        status, detail = _STATUS.get(int(code), (SolverStatus.NUMERICAL_ERROR, f"code {code}"))
        if code == 0 and self.time_budget_s is not None and dt > self.time_budget_s:
            return Solution(SolverStatus.TIME_LIMIT, None, total, dt, "answered late")
        return Solution(status, z.copy() if code == 0 else None, total, dt, detail)

    def _run(self, H0: np.ndarray, warm: bool, deadline: float):
        if warm:
            omega = float(self.warm_weight)
            xp, Sp, Zp = self._prev
        else:
            omega, xp, Sp, Zp = 0.0, self._zero_x, self._zero_S, self._zero_S
        return _ipm_kernel(
            self.prob.n_vars, *self._struct, H0, self._c, self._L0, self._Z0, self.prob.n,
            omega, xp, Sp, Zp, self._x0c, self._S0c, FEAS_TOL, DFEAS_TOL, GAP_TOL_ABS, GAP_TOL,
            REDUCED_TOL, SUBOPT_TOL,
            float(VERIFY_SAFETY * self.tol.verify_rel_tol), int(self.max_iter), float(deadline),
            int(self.verbose), self._work, self._xs_out, self._S_out, self._Z_out, self._info)

    def warmup(self) -> float:
        """Trigger compilation (or cache load) with one solve; returns its wall time in ms."""
        t0 = time.perf_counter()
        self.solve(np.zeros(self.prob.n), np.zeros((self.prob.m, self.prob.n)))
        dt = (time.perf_counter() - t0) * 1e3
        self.reset()
        return dt


def warmup(prob: OnlineProblem | None = None) -> float:
    """Compile (or load from the cache) the numba kernel; returns the first-call time in ms.

    Only the first call in a process pays the compile/cache-load cost; later calls return the
    time of an ordinary solve.
    """
    if prob is None:
        from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
        from camt_mpc.model.params import VehicleParams
        from camt_mpc.online.problem import OnlineProblemSettings
        model = PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))
        st = OnlineProblemSettings(T=0.01, u_max=[100.0], w_max=[10.0],
                                   L_weight=np.diag([1 / 50**2, 1 / 5**2, 1 / 0.01**2]),
                                   R_weight=np.array([[1e-4]]))
        prob = OnlineProblem.from_model(model, st)
    return InteriorPointSolver(prob).warmup()
