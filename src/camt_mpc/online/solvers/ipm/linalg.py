"""Small dense linear algebra of the interior-point kernel (numba, no LAPACK).

For the orders of the online problem (blocks <= ~15, N = 12) hand-written loops beat LAPACK,
whose call overhead alone is 5-15 us: Cholesky factorisation and solve, one Householder
tridiagonalisation (optionally accumulating the orthogonal factor), the Sturm count, Laguerre's
iteration for lambda_min, bisection, the implicit QL eigensolver; BLAS (``np.dot``) only for
products above :data:`BLAS_MIN` multiply-adds. :func:`mv`, :func:`vv`, :func:`m` and
:func:`row` are non-owning ``numba.carray`` views of contiguous storage (no reference counting).
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic

from camt_mpc.jit import jit

__all__ = ["BLAS_MIN", "chol", "cholsolve", "gemm", "gemv", "gersh_lo", "gevm", "hyp", "jit",
           "jit_inline", "lmin_bisect", "m", "mv", "neg_lmin", "row", "sturm", "tql", "transpose",
           "tridiag", "vv"]


def jit_inline(fn):
    """:func:`jit` with numba-level inlining (``inline="always"``) into every caller.

    Used for the stages of the kernel: their code is compiled once, as part of the kernel,
    instead of as separate functions that take the problem and workspace records as
    arguments (each call would marshal a few hundred values and update the reference counts of
    the records' arrays, and LLVM would re-optimise every callee in each caller).
    """
    try:
        return njit(cache=True, inline="always")(fn)
    except RuntimeError:  # pragma: no cover - numba: "cannot cache function ...: no locator"
        return njit(cache=False, inline="always")(fn)


# =====================================================================================
# carray views (no meminfo, no reference counting)
# =====================================================================================
@intrinsic
def _ptr_at(typingctx, arr, off):
    """Pointer to the element ``off`` (flat, C order) of a contiguous array."""
    sig = types.CPointer(arr.dtype)(arr, off)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.gep(ary.data, [args[1]])

    return sig, codegen


@jit
def mv(buf, off, r, c):
    """The r x c matrix stored (row-major, contiguous) at buf[off:off + r*c], as a view.

    A ``numba.carray`` on the raw pointer: unlike ``buf[...].reshape(...)`` (a runtime helper
    call plus reference counting, ~35 ns, several hundred times per iteration) it costs
    nothing. The view does not own a reference; ``buf`` must outlive it (it always does here:
    all buffers live for the whole kernel call).
    """
    return carray(_ptr_at(buf, off), (r, c))


@jit
def vv(buf, off, n):
    """buf[off:off + n] as a non-owning view (see :func:`mv`)."""
    return carray(_ptr_at(buf, off), (n,))


@jit
def m(buf, off, s):
    """The s x s matrix stored (row-major, contiguous) at buf[off:off + s*s] (a view)."""
    return mv(buf, off, s, s)


@jit
def row(A, i):
    """Row i of the C-contiguous 2-d array A as a non-owning 1-d view."""
    nc = A.shape[1]
    return carray(_ptr_at(A, i * nc), (nc,))


# =====================================================================================
# Cholesky
# =====================================================================================
@jit
def chol(A, L, s):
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


# =====================================================================================
# symmetric eigenvalue problems
# =====================================================================================
@jit
def tridiag(A, s, d, e, v, p, Q, accumulate):
    """Householder tridiagonalisation A = Qt^T T Qt of symmetric A[:s, :s] (destroyed).

    T has the diagonal d[:s] and the off-diagonal e[:s - 1] (e[s - 1] = 0). With
    ``accumulate``, Q[:s, :s] receives Qt = Q^T (its rows are the transformed basis vectors,
    accumulated by contiguous row operations; row k of A serves as work space); otherwise Q is
    not touched (pass any 2-d array). ``v``, ``p``: work vectors (s). A and Q are C-contiguous
    2-d arrays (A may be larger than s x s); the inner loops run over 1-d row views.

    The reflector's image ``p = 2 A22 v / ||v||^2`` is rounded as ``t * (2 / ||v||^2)`` when
    accumulating and as ``2 t / ||v||^2`` otherwise: the two uses (NT scaling update;
    eigenvalue bounds for step lengths and acceptance) keep their established rounding.
    """
    if accumulate:
        for i in range(s):
            Qi = row(Q, i)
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
            Ai = row(A, i)
            t = 0.0
            for j in range(k + 1, s):
                t += Ai[j] * v[j]
            if accumulate:
                t *= beta
            else:
                t = 2.0 * t / vn
            p[i] = t
            kk += v[i] * t
        kk /= vn
        for i in range(k + 1, s):
            p[i] -= kk * v[i]
        for i in range(k + 1, s):
            Ai = row(A, i)
            vi = v[i]
            qi = p[i]
            for j in range(k + 1, s):
                Ai[j] -= vi * p[j] + qi * v[j]
        if accumulate:
            # Qt <- H_k Qt; w = v^T Qt is kept in row k of A (no longer needed)
            w = row(A, k)
            for j in range(s):
                w[j] = 0.0
            for i in range(k + 1, s):
                Qi = row(Q, i)
                vi = v[i]
                for j in range(s):
                    w[j] += vi * Qi[j]
            for i in range(k + 1, s):
                Qi = row(Q, i)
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


@jit
def sturm(d, e, s, x):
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


@jit
def gersh_lo(d, e, s):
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


@jit
def neg_lmin(d, e, s, tcur, rtol):
    """max(tcur, -lambda_min) with -lambda_min over-estimated by at most a factor (1 + rtol).

    ``tcur >= 0``. Returns ``tcur`` when lambda_min >= -tcur (a single Sturm count). Otherwise
    Laguerre's iteration on the characteristic polynomial of the tridiagonal (d, e), started
    below the spectrum (Gershgorin): for a real-rooted polynomial it increases monotonically to
    lambda_min and converges cubically, so every iterate is a lower bound of lambda_min. The
    result is confirmed by a Sturm count (bisection as a fallback).
    """
    hi = -tcur
    if sturm(d, e, s, hi) == 0:
        return tcur
    lo = gersh_lo(d, e, s)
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
    if sturm(d, e, s, xl) == 0:
        return -xl
    for _ in range(200):
        if hi - lo <= rtol * abs(lo):
            break
        mid = 0.5 * (lo + hi)
        if sturm(d, e, s, mid) >= 1:
            hi = mid
        else:
            lo = mid
    return -lo



@jit
def hyp(a, b):
    """sqrt(a^2 + b^2) without the cost of libm hypot (which guards over/underflow)."""
    aa = abs(a)
    bb = abs(b)
    mx = max(aa, bb)
    if mx > 1e150 or (mx < 1e-150 and mx > 0.0):
        return math.hypot(a, b)
    return math.sqrt(aa * aa + bb * bb)


@jit
def tql(d, e, s, Z):
    """Implicit QL on the tridiagonal (d, e); eigenvectors accumulated into the *rows* of Z.

    Z is an s x s C-contiguous matrix. With Z = Qt from :func:`tridiag` (``accumulate``), row j
    of Z is the eigenvector of d[j]. False on failure.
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
            r = hyp(g, 1.0)
            g = d[m] - d[l] + e[l] / (g + (r if g >= 0.0 else -r))
            sn = 1.0
            cs = 1.0
            p = 0.0
            i = m - 1
            early = False
            while i >= l:
                f = sn * e[i]
                bb = cs * e[i]
                r = hyp(f, g)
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
                z0 = row(Z, i)        # rows i, i + 1 as 1-d views: the
                z1 = row(Z, i + 1)    # rotation loop vectorises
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


@jit
def cholsolve(L, y, n):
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


@jit
def lmin_bisect(A, s, d, e, v, p, rtol):
    """Lower bound of lambda_min(A) (A destroyed) by Sturm bisection to relative accuracy rtol."""
    tridiag(A, s, d, e, v, p, A, False)
    lo = gersh_lo(d, e, s)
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
        if sturm(d, e, s, mid) >= 1:
            hi = mid
        else:
            lo = mid
    return lo


#: Products with fewer multiply-adds than this are done with loops (a BLAS call costs ~0.2 us).
BLAS_MIN = 400


@jit
def gemm(A, B, C):
    """C = A @ B (any layouts of A, B; C contiguous)."""
    m, k = A.shape
    n = B.shape[1]
    if m * k * n >= BLAS_MIN:
        np.dot(A, B, C)
        return
    for i in range(m):
        for j in range(n):
            C[i, j] = 0.0
        for q in range(k):
            a = A[i, q]
            for j in range(n):
                C[i, j] += a * B[q, j]


@jit
def gemv(A, x, y):
    """y = A @ x."""
    m, k = A.shape
    if m * k >= BLAS_MIN:
        np.dot(A, x, y)
        return
    for i in range(m):
        acc = 0.0
        for q in range(k):
            acc += A[i, q] * x[q]
        y[i] = acc


@jit
def gevm(x, A, y):
    """y = x @ A."""
    m, k = A.shape
    if m * k >= BLAS_MIN:
        np.dot(x, A, y)
        return
    for j in range(k):
        y[j] = 0.0
    for i in range(m):
        a = x[i]
        for j in range(k):
            y[j] += a * A[i, j]


@jit
def transpose(A, B, s):
    """B[:s, :s] = A[:s, :s]^T."""
    for i in range(s):
        for j in range(s):
            B[i, j] = A[j, i]
