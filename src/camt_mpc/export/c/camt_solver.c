/*
 * camt_solver.c -- the online problem of camt-mpc (Theorem 1 + (50), scaled): a C99 port of
 * the project's tailored interior-point method (camt_mpc.online.solvers.ipm: homogeneous
 * self-dual embedding, Nesterov-Todd scaling, Mehrotra predictor-corrector, dense Schur
 * complement from the sparse F_i, the same termination tests, fallback iterates, in-kernel
 * acceptance test, warm-start blends, cold retries, restarts and the Farkas-certificate checks
 * of camt_mpc.online.solvers.certificate), of the tie-break's Newton method
 * (camt_mpc.online.tiebreak.AnalyticCentre: infeasible-start Newton with the self-concordance
 * stop, dense/sparse Newton-system routes, the warm/blend/star starts) and of the a posteriori
 * verification (every block's eigenvalues, Q positive definite).
 *
 * The routines follow the Python (numba) code statement by statement, so that the iterates
 * agree up to rounding; the names are those of the Python functions. All memory is static,
 * sized by the #defines of camt_data.h.
 */
#include <math.h>
#include <string.h>
#include "camt_solver.h"

#define NV CAMT_NV
#define NB CAMT_IPM_NB
#define T2N CAMT_IPM_T2N
#define N1 CAMT_IPM_N1
#define NFT CAMT_IPM_NFT
#define SMAX CAMT_SMAX
#define KMAX CAMT_IPM_KMAX
#define SS (SMAX * SMAX)
#define CNB CAMT_CT_NB
#define CT2N CAMT_CT_T2N
#define CKMAX CAMT_CT_KMAX

static double s_flops;
static double s_cnt[CAMT_NCOUNT];   /* the work of the sample (CAMT_CNT_*) */
double camt_solver_flops(void) { return s_flops; }
const double *camt_solver_counters(void) { return s_cnt; }
void camt_solver_reset_flops(void)
{
    s_flops = 0.0;
    memset(s_cnt, 0, sizeof(s_cnt));
}

/* ===================================================================== small dense kernels */

/* Lower Cholesky factor of A (s x s, row-major) into L; 0 if not positive definite. */
static int chol(const double *A, double *L, int s)
{
    int i, j, k;
    for (j = 0; j < s; ++j) {
        double d = A[j * s + j];
        for (k = 0; k < j; ++k) d -= L[j * s + k] * L[j * s + k];
        if (!(d > 0.0)) return 0;
        d = sqrt(d);
        L[j * s + j] = d;
        d = 1.0 / d;
        for (i = 0; i < j; ++i) L[i * s + j] = 0.0;
        for (i = j + 1; i < s; ++i) {
            double t = A[i * s + j];
            for (k = 0; k < j; ++k) t -= L[i * s + k] * L[j * s + k];
            L[i * s + j] = t * d;
        }
    }
    s_flops += (double)s * s * s / 3.0;
    return 1;
}

/* Solve (L L^T) x = y in place. */
static void cholsolve(const double *L, double *y, int n)
{
    int i, k;
    for (i = 0; i < n; ++i) {
        double t = y[i];
        for (k = 0; k < i; ++k) t -= L[i * n + k] * y[k];
        y[i] = t / L[i * n + i];
    }
    for (i = n - 1; i >= 0; --i) {
        double t = y[i];
        for (k = i + 1; k < n; ++k) t -= L[k * n + i] * y[k];
        y[i] = t / L[i * n + i];
    }
    s_flops += 2.0 * n * n;
}

#define SP (SMAX + 3)         /* a padded row (tiles of 4 from any place < SMAX) */
static double k_P[SMAX * SP];     /* the congruences' scatter buffer (w_Tt, c_P) */
static double k_Rr[SMAX * SP];    /* the congruences' R, padded rows */

/* gemm keeps the plain triple loop's arithmetic: every entry C[i][j] is the sum of its
 * products in the order q = 0, 1, ..., k-1 from 0.0 (no reassociation; a * b is the same
 * number as b * a), so it is bit-identical to it; it is arranged so that the inner loop runs
 * along contiguous rows (it vectorises) and two sums advance at once. The kernels of the
 * scaled data below (packed forms, Gram matrices, tiles) reassociate their sums. */

/* C (m x n, contiguous) = A (m x k) B (k x n); A[i][q] = A[i * ar + q * ac], row q of B at
 * B + (rows ? rows[q] : q) * br (contiguous rows: the inner loop vectorises). */
static void gemm_rows(const double *restrict A, int ar, int ac, const double *restrict B,
                      int br, const int *rows, double *restrict C, int m, int k, int n)
{
    int i, j, q;
    for (i = 0; i + 1 < m; i += 2) {        /* two rows of C per pass over B */
        double *restrict C0 = C + i * n, *restrict C1 = C0 + n;
        for (j = 0; j < n; ++j) C0[j] = C1[j] = 0.0;
        for (q = 0; q < k; ++q) {
            double a0 = A[i * ar + q * ac], a1 = A[(i + 1) * ar + q * ac];
            const double *restrict Bq = B + (rows ? rows[q] : q) * br;
            for (j = 0; j < n; ++j) {
                C0[j] += a0 * Bq[j];
                C1[j] += a1 * Bq[j];
            }
        }
    }
    for (; i < m; ++i) {
        double *restrict Ci = C + i * n;
        for (j = 0; j < n; ++j) Ci[j] = 0.0;
        for (q = 0; q < k; ++q) {
            double a = A[i * ar + q * ac];
            const double *restrict Bq = B + (rows ? rows[q] : q) * br;
            for (j = 0; j < n; ++j) Ci[j] += a * Bq[j];
        }
    }
    s_flops += 2.0 * m * k * n;
}

static void gemm(const double *restrict A, int ar, int ac, const double *restrict B, int br,
                 double *restrict C, int m, int k, int n)
{
    gemm_rows(A, ar, ac, B, br, NULL, C, m, k, n);
}
#define NN(A, B, C, s) gemm((A), (s), 1, (B), (s), (C), (s), (s), (s))
#define TN(A, B, C, s) gemm((A), 1, (s), (B), (s), (C), (s), (s), (s))

/* ----------------------------------------------------------------- packed symmetric forms
 * The scaled data F~_i = R^T F_i R, H~, the scaled residual and the directions are symmetric:
 * they are kept in packed form (svec): the upper triangle row by row (row a: columns a..s-1,
 * from PK(a, s)), the off-diagonal entries times sqrt(2), so that the inner product
 * <X, Y> = tr(X Y) is the dot product of the packed forms (length s (s + 1) / 2 instead of
 * s^2). The sums are reassociated (several accumulators): the results equal the plain
 * loops' up to rounding (so do the numba path's BLAS products). */
#define SQRT2 1.41421356237309504880
#define RSQRT2 0.70710678118654752440
#define PK(a, s) ((a) * (s) - (a) * ((a) - 1) / 2)

/* x = svec of the symmetric part of X (s x s). */
static void svec(const double *restrict X, int s, double *restrict x)
{
    int a, b;
    for (a = 0; a < s; ++a) {
        double *restrict o = x + PK(a, s) - a;
        o[a] = X[a * s + a];
        for (b = a + 1; b < s; ++b) o[b] = RSQRT2 * (X[a * s + b] + X[b * s + a]);
    }
}

/* X (s x s, full) = the symmetric matrix of the packed x. */
static void smat(const double *restrict x, int s, double *restrict X)
{
    int a, b;
    for (a = 0; a < s; ++a) {
        const double *restrict o = x + PK(a, s) - a;
        X[a * s + a] = o[a];
        for (b = a + 1; b < s; ++b) X[a * s + b] = X[b * s + a] = RSQRT2 * o[b];
    }
}

/* out = svec(P^T R(rows, :)) for P (nq x s) with P^T R(rows, :) symmetric; row q of R at
 * R + (rows ? rows[q] : q) * s. Row a of the triangle is sum_q P[q][a] R[rows[q]][a..s-1],
 * two rows of the triangle per pass over the rows of R. */
static void congruence_packed(const double *restrict P, const int *rows, int nq,
                              const double *restrict R, int s, double *restrict out)
{
    int a, j, q;
    double nf = 0.0;
    for (a = 0; a < s; a += 2) {
        double *restrict o0 = out + PK(a, s) - a;
        if (a + 1 < s) {
            nf += nq * (2.0 + 4.0 * (s - a - 1)) + (s - a - 1) + (s - a - 2);
            double *restrict o1 = out + PK(a + 1, s) - (a + 1);
            double d0 = 0.0;
            for (j = a + 1; j < s; ++j) o0[j] = o1[j] = 0.0;
            for (q = 0; q < nq; ++q) {
                const double *restrict r = R + (rows ? rows[q] : q) * s;
                double c0 = P[q * s + a], c1 = P[q * s + a + 1];
                d0 += c0 * r[a];
                for (j = a + 1; j < s; ++j) {
                    o0[j] += c0 * r[j];
                    o1[j] += c1 * r[j];
                }
            }
            o0[a] = d0;
            for (j = a + 1; j < s; ++j) o0[j] *= SQRT2;
            for (j = a + 2; j < s; ++j) o1[j] *= SQRT2;
        } else {
            double d0 = 0.0;
            for (q = 0; q < nq; ++q) d0 += P[q * s + a] * R[(rows ? rows[q] : q) * s + a];
            o0[a] = d0;
            nf += 2.0 * nq;
        }
    }
    s_flops += nf;
}

/* C (m x m, full, symmetric) = the Gram matrix of the m vectors x_i = X + i ld of length p,
 * C[i][j] = x_i . x_j: 2 x 2 tiles on and above the diagonal (the tile on the diagonal
 * computes C[i][i+1] twice, the same products in the same order), mirrored. */
static void gram(const double *restrict X, int ld, int m, int p, double *restrict C)
{
    int i, j, k, ntile = 0;
    for (i = 0; i < m; i += 2) {
        const double *restrict a0 = X + i * ld, *restrict a1 = (i + 1 < m) ? a0 + ld : a0;
        for (j = i; j < m; j += 2) {
            const double *restrict b0 = X + j * ld, *restrict b1 = (j + 1 < m) ? b0 + ld : b0;
            double c00 = 0.0, c01 = 0.0, c10 = 0.0, c11 = 0.0;
            for (k = 0; k < p; ++k) {
                double x0 = a0[k], x1 = a1[k], y0 = b0[k], y1 = b1[k];
                c00 += x0 * y0;
                c01 += x0 * y1;
                c10 += x1 * y0;
                c11 += x1 * y1;
            }
            ++ntile;
            C[i * m + j] = C[j * m + i] = c00;
            if (j + 1 < m) C[i * m + j + 1] = C[(j + 1) * m + i] = c01;
            if (i + 1 < m) {
                C[(i + 1) * m + j] = C[j * m + i + 1] = c10;
                if (j + 1 < m) C[(i + 1) * m + j + 1] = C[(j + 1) * m + i + 1] = c11;
            }
        }
    }
    s_flops += 8.0 * ntile * p;
}

/* y_i = x_i . v for the m vectors x_i = X + i ld of length p, four at a time. */
static void dots(const double *restrict X, int ld, int m, int p, const double *restrict v,
                 double *restrict y)
{
    int i, k;
    for (i = 0; i + 3 < m; i += 4) {
        const double *restrict x0 = X + i * ld, *restrict x1 = x0 + ld, *restrict x2 = x1 + ld;
        const double *restrict x3 = x2 + ld;
        double c0 = 0.0, c1 = 0.0, c2 = 0.0, c3 = 0.0;
        for (k = 0; k < p; ++k) {
            double vk = v[k];
            c0 += x0[k] * vk;
            c1 += x1[k] * vk;
            c2 += x2[k] * vk;
            c3 += x3[k] * vk;
        }
        y[i] = c0;
        y[i + 1] = c1;
        y[i + 2] = c2;
        y[i + 3] = c3;
    }
    for (; i < m; ++i) {
        const double *restrict x0 = X + i * ld;
        double c0 = 0.0, c1 = 0.0;
        for (k = 0; k + 1 < p; k += 2) {
            c0 += x0[k] * v[k];
            c1 += x0[k + 1] * v[k + 1];
        }
        if (k < p) c0 += x0[k] * v[k];
        y[i] = c0 + c1;
    }
    s_flops += 2.0 * m * p;
}

/* y = sum_i c_i x_i for the m vectors x_i = X + i ld of length p (m >= 1), two at a time. */
static void combo(const double *restrict X, int ld, int m, int p, const double *restrict c,
                  double *restrict y)
{
    int i, k;
    const double *restrict x0 = X;
    double c0 = c[0];
    if (m % 2 == 1) {
        for (k = 0; k < p; ++k) y[k] = c0 * x0[k];
        i = 1;
    } else {
        const double *restrict x1 = X + ld;
        double c1 = c[1];
        for (k = 0; k < p; ++k) y[k] = c0 * x0[k] + c1 * x1[k];
        i = 2;
    }
    for (; i < m; i += 2) {
        const double *restrict xa = X + i * ld, *restrict xb = xa + ld;
        double ca = c[i], cb = c[i + 1];
        for (k = 0; k < p; ++k) y[k] += ca * xa[k] + cb * xb[k];
    }
    s_flops += 2.0 * m * p - p;
}

/* C (m x m, full, symmetric) = A A^T for A (m x k) row-major, m, k <= SMAX (unscale's
 * R L R^T): the Gram matrix of A's rows. */
static void syrk(const double *A, int m, int k, double *C)
{
    gram(A, k, m, k, C);
}

static void transpose(const double *A, double *B, int s)
{
    int i, j;
    for (i = 0; i < s; ++i)
        for (j = 0; j < s; ++j) B[i * s + j] = A[j * s + i];
}

/* Householder tridiagonalisation of symmetric A (destroyed): diagonal d, off-diagonal e; with
 * acc, Q (not A) receives Qt = H_{s-3} ... H_0 (rows = transformed basis vectors;
 * linalg.tridiag). The reflector of step k is kept in A's column k below the diagonal and its
 * beta on the diagonal; Qt is then accumulated backwards, ((I H_{s-3}) H_{s-4}) ... H_0, each
 * reflector touching only the trailing block it acts on (4/3 s^3 instead of the forward
 * accumulation's 2 s^3; LAPACK's dorgtr order). */
static void tridiag(double *A, int s, double *d, double *e, double *v, double *p, double *Q,
                    int acc)
{
    int i, j, k;
    for (k = 0; k < s - 2; ++k) {
        double nrm2 = 0.0, nrm, alpha, vn, beta, kk = 0.0;
        for (i = k + 1; i < s; ++i) nrm2 += A[i * s + k] * A[i * s + k];
        d[k] = A[k * s + k];
        if (acc) A[k * s + k] = 0.0;       /* beta 0: no reflector */
        if (nrm2 == 0.0) {
            e[k] = 0.0;
            continue;
        }
        nrm = sqrt(nrm2);
        alpha = (A[(k + 1) * s + k] >= 0.0) ? -nrm : nrm;
        for (i = k + 1; i < s; ++i) v[i] = A[i * s + k];
        vn = 2.0 * (nrm2 - alpha * v[k + 1]);     /* |x - alpha e1|^2, alpha = -sign(x1) |x| */
        v[k + 1] -= alpha;
        e[k] = alpha;
        if (vn == 0.0) continue;
        beta = 2.0 / vn;
        for (i = k + 1; i + 1 < s; i += 2) {     /* two independent sums at a time */
            double t = 0.0, t1 = 0.0;
            const double *A0 = A + i * s, *A1 = A0 + s;
            for (j = k + 1; j < s; ++j) {
                t += A0[j] * v[j];
                t1 += A1[j] * v[j];
            }
            t *= beta;
            t1 *= beta;
            p[i] = t;
            p[i + 1] = t1;
            kk += v[i] * t;
            kk += v[i + 1] * t1;
        }
        for (; i < s; ++i) {
            double t = 0.0;
            for (j = k + 1; j < s; ++j) t += A[i * s + j] * v[j];
            t *= beta;
            p[i] = t;
            kk += v[i] * t;
        }
        kk /= vn;
        for (i = k + 1; i < s; ++i) p[i] -= kk * v[i];
        for (i = k + 1; i < s; ++i) {
            double vi = v[i], qi = p[i], *Ai = A + i * s;
            for (j = k + 1; j < s; ++j) Ai[j] -= vi * p[j] + qi * v[j];
        }
        if (acc) {
            A[k * s + k] = beta;
            for (i = k + 1; i < s; ++i) A[i * s + k] = v[i];
        }
    }
    if (s >= 2) {
        d[s - 2] = A[(s - 2) * s + s - 2];
        d[s - 1] = A[(s - 1) * s + s - 1];
        e[s - 2] = A[(s - 1) * s + s - 2];
    } else {
        d[0] = A[0];
    }
    e[s - 1] = 0.0;
    s_flops += 2.0 * (double)s * s * s;      /* the products and the update on the full square */
    if (!acc) return;
    for (i = 0; i < s; ++i)
        for (j = 0; j < s; ++j) Q[i * s + j] = (i == j) ? 1.0 : 0.0;
    for (k = s - 3; k >= 0; --k) {
        double beta = A[k * s + k];
        if (beta == 0.0) continue;
        for (i = k + 1; i < s; ++i) v[i] = A[i * s + k];
        for (i = k + 1; i < s; ++i) {          /* Q[i, k+1:] -= beta (Q[i, k+1:] v) v^T */
            double *Qi = Q + i * s, t = 0.0;
            for (j = k + 1; j < s; ++j) t += Qi[j] * v[j];
            t *= beta;
            for (j = k + 1; j < s; ++j) Qi[j] -= t * v[j];
        }
    }
    s_flops += 4.0 / 3.0 * (double)s * s * s;
}

/* Number of eigenvalues < x of the tridiagonal (d, e). */
static int sturm(const double *d, const double *e, int s, double x)
{
    const double pivmin = 1e-300;
    int cnt = 0, i;
    double q = d[0] - x;
    if (fabs(q) < pivmin) q = -pivmin;
    if (q < 0.0) ++cnt;
    for (i = 1; i < s; ++i) {
        q = d[i] - x - e[i - 1] * e[i - 1] / q;
        if (fabs(q) < pivmin) q = -pivmin;
        if (q < 0.0) ++cnt;
    }
    s_flops += 4.0 * s;
    return cnt;
}

static double gersh_lo(const double *d, const double *e, int s)
{
    double lo = INFINITY;
    int i;
    for (i = 0; i < s; ++i) {
        double r = 0.0;
        if (i > 0) r += fabs(e[i - 1]);
        if (i < s - 1) r += fabs(e[i]);
        if (d[i] - r < lo) lo = d[i] - r;
    }
    return lo;
}

/* max(tcur, -lambda_min) of the tridiagonal, over-estimated by at most (1 + rtol): Laguerre
 * from below, confirmed by a Sturm count, bisection as a fallback (linalg.neg_lmin). */
static double neg_lmin(const double *d, const double *e, int s, double tcur, double rtol)
{
    double hi = -tcur, lo, x, xl, fs = (double)s;
    int it, i;
    if (sturm(d, e, s, hi) == 0) return tcur;
    lo = gersh_lo(d, e, s);
    lo = lo - 1e-14 * fabs(lo) - 1e-300;
    if (!(lo < hi)) return -lo;
    x = lo;
    for (it = 0; it < 40; ++it) {
        double q = d[0] - x, q1 = -1.0, q2 = 0.0, g, h, disc, den, dxl, xn, iq;
        int bad = 0;
        if (!(q > 0.0)) break;
        iq = 1.0 / q;
        g = q1 * iq;
        h = g * g;
        for (i = 1; i < s; ++i) {      /* one division per step: iq = 1 / q */
            double e2 = e[i - 1] * e[i - 1], iq2 = iq * iq, r;
            double qn = d[i] - x - e2 * iq;
            double q1n = -1.0 + e2 * q1 * iq2;
            double q2n = e2 * (q2 * iq2 - 2.0 * q1 * q1 * iq2 * iq);
            q = qn;
            q1 = q1n;
            q2 = q2n;
            if (!(q > 0.0)) { bad = 1; break; }
            iq = 1.0 / q;
            r = q1 * iq;
            g += r;
            h += r * r - q2 * iq;
        }
        s_flops += 14.0 * s;
        if (bad || !(q > 0.0)) break;
        disc = (fs - 1.0) * (fs * h - g * g);
        if (disc < 0.0) disc = 0.0;
        den = g - sqrt(disc);
        if (!(den < 0.0)) break;
        dxl = -fs / den;
        xn = x + dxl;
        if (!(xn > x)) break;
        x = xn;
        if (dxl <= 0.25 * rtol * fabs(x) || x >= hi) break;
    }
    xl = x - 1e-12 * fabs(x) - 1e-300;
    if (xl >= hi) return tcur;
    if (sturm(d, e, s, xl) == 0) return -xl;
    for (it = 0; it < 200; ++it) {
        double mid;
        if (hi - lo <= rtol * fabs(lo)) break;
        mid = 0.5 * (lo + hi);
        if (sturm(d, e, s, mid) >= 1) hi = mid; else lo = mid;
    }
    return -lo;
}

static double hyp(double a, double b)
{
    double aa = fabs(a), bb = fabs(b), mx = aa > bb ? aa : bb;
    if (mx > 1e150 || (mx < 1e-150 && mx > 0.0)) return hypot(a, b);
    return sqrt(aa * aa + bb * bb);
}

/* Implicit QL on (d, e); eigenvectors accumulated into the rows of Z (none when Z is NULL:
 * the eigenvalues only); 0 on failure. The rotations' 1 / r is r / r^2, so that the square
 * root and the division run side by side (the sweep is a chain of dependent rotations). */
static int tql(double *d, double *e, int s, double *Z)
{
    int l, m, it, i, k;
    for (l = 0; l < s; ++l) {
        it = 0;
        for (;;) {
            double g, r, sn, cs, p;
            int early = 0;
            m = l;
            while (m < s - 1) {
                double dd = fabs(d[m]) + fabs(d[m + 1]);
                if (fabs(e[m]) <= 2.2e-16 * dd) break;
                ++m;
            }
            if (m == l) break;
            if (++it > 60) return 0;
            g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            r = hyp(g, 1.0);
            g = d[m] - d[l] + e[l] / (g + (g >= 0.0 ? r : -r));
            sn = 1.0;
            cs = 1.0;
            p = 0.0;
            for (i = m - 1; i >= l; --i) {
                double f = sn * e[i], bb = cs * e[i], r2 = f * f + g * g, ir;
                double *restrict z0 = Z ? Z + i * s : NULL, *restrict z1 = Z ? z0 + s : NULL;
                if (r2 > 1e-290 && r2 < 1e290) {    /* 1 / r = r / r^2: sqrt, division at once */
                    double ir2 = 1.0 / r2;
                    r = sqrt(r2);
                    ir = r * ir2;
                } else {
                    r = hypot(f, g);
                    ir = 1.0 / r;
                }
                e[i + 1] = r;
                if (r == 0.0) {
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    early = 1;
                    break;
                }
                sn = f * ir;
                cs = g * ir;
                g = d[i + 1] - p;
                r = (d[i] - g) * sn + 2.0 * cs * bb;
                p = sn * r;
                d[i + 1] = g + p;
                g = cs * r - bb;
                s_flops += 20.0;
                if (!Z) continue;
                for (k = 0; k < s; ++k) {
                    double fz = z1[k], a = z0[k];
                    z1[k] = sn * a + cs * fz;
                    z0[k] = cs * a - sn * fz;
                }
                s_flops += 6.0 * s;
            }
            if (early) continue;
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    return 1;
}

/* Lower bound of lambda_min(A) (A destroyed) by Sturm bisection (linalg.lmin_bisect). */
static double lmin_bisect(double *A, int s, double *d, double *e, double *v, double *p,
                          double rtol)
{
    double lo, hi = -INFINITY;
    int i, it;
    tridiag(A, s, d, e, v, p, A, 0);
    lo = gersh_lo(d, e, s);
    for (i = 0; i < s; ++i) {
        double r = 0.0;
        if (i > 0) r += fabs(e[i - 1]);
        if (i < s - 1) r += fabs(e[i]);
        if (d[i] + r > hi) hi = d[i] + r;
    }
    lo = lo - 1e-12 * fabs(lo) - 1e-300;
    hi = hi + 1e-12 * fabs(hi) + 1e-300;
    for (it = 0; it < 200; ++it) {
        double mid, sc = fabs(lo) > fabs(hi) ? fabs(lo) : fabs(hi);
        if (sc < 1e-300) sc = 1e-300;
        if (hi - lo <= rtol * sc) break;
        mid = 0.5 * (lo + hi);
        if (sturm(d, e, s, mid) >= 1) hi = mid; else lo = mid;
    }
    return lo;
}

/* ===================================================================== problem structure */

/* The sparse LMI data of one rung (structure.sparse_structure). */
typedef struct {
    const int *bsz, *o2, *kptr, *kvar, *eptr, *er, *ec, *fo;
    const double *ev;
    int nb;
} lmi_t;

static void ipm_lmi(int a, lmi_t *L)
{
    L->bsz = camt_ipm_bsz;
    L->o2 = camt_ipm_o2;
    L->kptr = camt_ipm_kptr[a];
    L->kvar = camt_ipm_kvar[a];
    L->eptr = camt_ipm_eptr[a];
    L->er = camt_ipm_er[a];
    L->ec = camt_ipm_ec[a];
    L->ev = camt_ipm_ev[a];
    L->fo = camt_ipm_fo[a];
    L->nb = NB;
}

static void ct_lmi(int a, lmi_t *L)
{
    L->bsz = camt_ct_bsz;
    L->o2 = camt_ct_o2;
    L->kptr = camt_ct_kptr[a];
    L->kvar = camt_ct_kvar[a];
    L->eptr = camt_ct_eptr[a];
    L->er = camt_ct_er[a];
    L->ec = camt_ct_ec[a];
    L->ev = camt_ct_ev[a];
    L->fo = NULL;
    L->nb = CNB;
}

/* out (s x s) = G_b(z) = F0_b + sum_k z_kvar[k] F_k (structure.assemble_block). */
static void assemble_block(const lmi_t *L, const double *H0, int b, const double *z,
                           double *out)
{
    int s = L->bsz[b], a2 = L->o2[b], i, k, q;
    for (i = 0; i < s * s; ++i) out[i] = H0[a2 + i];
    for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
        double zi = z[L->kvar[k]];
        for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) out[L->er[q] * s + L->ec[q]] += zi * L->ev[q];
    }
    s_flops += 2.0 * (L->eptr[L->kptr[b + 1]] - L->eptr[L->kptr[b]]);
}

/* out = svec(P^T R(rows, :)) for P (nq x SP: rows of SP places, zero beyond s) with
 * P^T R(rows, :) symmetric, row q of R at Rr + rows[q] SP (zero beyond s): the tiles of
 * 4 x 4 on and above the diagonal (the sums over q held in registers), stored packed (the
 * places below the diagonal or beyond s are computed and dropped). */
static void congruence_tiles(const double *restrict P, const double *restrict Rr,
                             const int *rows, int nq, int s, double *restrict out)
{
    int a0, j0, q, t, u, ntile = 0;
    for (a0 = 0; a0 < s; a0 += 4)
        for (j0 = a0; j0 < s; j0 += 4) {
            double acc[4][4] = {{0.0}};
            for (q = 0; q < nq; ++q) {
                const double *restrict r = Rr + rows[q] * SP + j0, *restrict c = P + q * SP + a0;
                for (t = 0; t < 4; ++t)
                    for (u = 0; u < 4; ++u) acc[t][u] += c[t] * r[u];
            }
            ++ntile;
            if (j0 > a0 && j0 + 3 < s && a0 + 3 < s) {      /* a whole tile above the diagonal */
                for (t = 0; t < 4; ++t) {
                    double *restrict o = out + PK(a0 + t, s) - (a0 + t) + j0;
                    for (u = 0; u < 4; ++u) o[u] = SQRT2 * acc[t][u];
                }
                continue;
            }
            for (t = 0; t < 4 && a0 + t < s; ++t) {
                int a = a0 + t;
                double *restrict o = out + PK(a, s) - a;
                for (u = 0; u < 4 && j0 + u < s; ++u) {
                    int b = j0 + u;
                    if (b > a) o[b] = SQRT2 * acc[t][u];
                    else if (b == a) o[b] = acc[t][u];
                }
            }
        }
    s_flops += 32.0 * nq * ntile + (double)s * (s - 1) / 2;
}

/* out = svec(R^T F_k R) for an F_k of few entries: sum over its entries (p, q) of
 * F_pq R[p][a] R[q][b] (a <= b). */
static void congruence_direct(const lmi_t *L, int k, int s, const double *restrict R,
                              double *restrict out)
{
    int a, b, q, np = s * (s + 1) / 2;
    for (a = 0; a < np; ++a) out[a] = 0.0;
    for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) {
        const double *restrict rp = R + L->er[q] * s, *restrict rq = R + L->ec[q] * s;
        double v = L->ev[q];
        for (a = 0; a < s; ++a) {
            double c = v * rp[a];
            double *restrict o = out + PK(a, s) - a;
            for (b = a; b < s; ++b) o[b] += c * rq[b];
        }
    }
    for (a = 0; a < s; ++a) {
        double *restrict o = out + PK(a, s) - a;
        for (b = a + 1; b < s; ++b) o[b] *= SQRT2;
    }
    s_flops += (L->eptr[k + 1] - L->eptr[k]) * (s + 2.0 * np) + (np - s);
}

/* The congruences R^T F_i R of the kb variables k0.. of a block of order s, packed (svec),
 * F~_i at Ft + i s^2 (the first s (s + 1) / 2 of its s^2 places); P: scatter buffer
 * (structure.congruence_stack). F_i R has nonzero rows only at the rows of F_i's entries; the
 * product R^T (F_i R) runs over those rows only (the terms left out are exact zeros) and
 * forms its upper triangle only (the product is symmetric). An F_i of one or two entries
 * (one place and its mirror) is summed entry by entry. */
static void congruence_stack(const lmi_t *L, int k0, int kb, int s, const double *R, double *P,
                             double *Ft)
{
    int kk, q, i, j, pos[SMAX], rows[SMAX];
    for (i = 0; i < s; ++i) {       /* R with padded rows */
        for (j = 0; j < s; ++j) k_Rr[i * SP + j] = R[i * s + j];
        for (; j < SP; ++j) k_Rr[i * SP + j] = 0.0;
    }
    for (kk = 0; kk < kb; ++kk) {
        int k = k0 + kk, nq = 0;
        if (L->eptr[k + 1] - L->eptr[k] <= 2) {
            congruence_direct(L, k, s, R, Ft + kk * s * s);
            continue;
        }
        for (j = 0; j < s; ++j) pos[j] = -1;
        for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) pos[L->er[q]] = 0;
        for (j = 0; j < s; ++j)
            if (pos[j] == 0) {
                pos[j] = nq;
                rows[nq++] = j;
            }
        for (j = 0; j < nq * SP; ++j) P[j] = 0.0;
        for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) {
            double val = L->ev[q];
            double *restrict prow = P + pos[L->er[q]] * SP;
            const double *restrict rrow = R + L->ec[q] * s;
            for (j = 0; j < s; ++j) prow[j] += val * rrow[j];
        }
        s_flops += 2.0 * s * (L->eptr[k + 1] - L->eptr[k]);
        congruence_tiles(P, k_Rr, rows, nq, s, Ft + kk * s * s);    /* P^T R(rows, :) */
    }
}

/* ===================================================================== IPM workspace */

static double w_R[T2N], w_Rti[T2N], w_Ht[T2N], w_rzt[T2N], w_U[T2N], w_dzt[T2N], w_dst[T2N];
/* the scaled F_i and their scatter buffer; shared with the tie-break's dense route */
#define FT_LEN (NFT > CKMAX * SS ? NFT : CKMAX * SS)
#define w_Tt k_P
static double w_dza[T2N], w_dsa[T2N], w_z1[T2N], w_lam[N1], w_Ft[FT_LEN];
static double w_W[8 * SS], w_WN[6 * SS], w_td[SMAX], w_te[SMAX], w_tv[SMAX], w_tp[SMAX];
static double w_tq[SMAX], w_vb[KMAX], w_vf[SS], w_Mb[KMAX * KMAX], w_M[NV * NV], w_LM[NV * NV];
static double w_x[NV], w_rx[NV], w_hrx[NV], w_rhs[NV], w_dx[NV], w_x1[NV], w_xbest[NV];
static double w_xrel[NV], w_xs[NV], w_Sm[T2N], w_Zm[T2N], w_info[9];

typedef struct {
    double feastol, dfeastol, abstol, reltol, redtol, subtol, vtol, step;
    int max_iter, expon, centred_kappa;
    double rdfeastol, rgaptol;
} ipm_cfg_t;

#ifndef CAMT_BUDGET_IPM
#define CAMT_BUDGET_IPM 0
#endif
#ifndef CAMT_BUDGET_CENTRE
#define CAMT_BUDGET_CENTRE 0
#endif
static int s_budget_ipm = CAMT_BUDGET_IPM, s_budget_ct = CAMT_BUDGET_CENTRE;
static int s_left_ipm, s_left_ct;
static double s_last_tau = 1.0;      /* tau of the kernel's last iterate */

void camt_solver_set_budget(int ipm, int centre)
{
    s_budget_ipm = ipm;
    s_budget_ct = centre;
}

void camt_solver_new_sample(void)
{
    s_left_ipm = s_budget_ipm;
    s_left_ct = s_budget_ct;
}

/* ----------------------------------------------------------------- starting point */

/* CVXOPT's primal start x0 (w_rhs), s0 (w_Sm); returns the shift (stages.cold_start). */
static double cold_start(int a, const lmi_t *L, const double *H0)
{
    int i, b, k, q;
    double ts = -INFINITY, nrms = 0.0;
    for (i = 0; i < NV; ++i) w_rhs[i] = 0.0;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b];
        const double *Hb = H0 + L->o2[b];
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
            double acc = 0.0;
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) acc += L->ev[q] * Hb[L->er[q] * s + L->ec[q]];
            w_rhs[L->kvar[k]] -= acc;
        }
    }
    cholsolve(camt_ipm_L0[a], w_rhs, NV);
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b];
        double *Sb = w_Sm + L->o2[b], *Ab = w_W, lo;
        const double *Hb = H0 + L->o2[b];
        for (i = 0; i < s * s; ++i) Sb[i] = Hb[i];
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
            double xi = w_rhs[L->kvar[k]];
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) Sb[L->er[q] * s + L->ec[q]] += xi * L->ev[q];
        }
        for (i = 0; i < s * s; ++i) {
            Ab[i] = Sb[i];
            nrms += Sb[i] * Sb[i];
        }
        lo = lmin_bisect(Ab, s, w_td, w_te, w_tv, w_tp, 1e-6);
        if (-lo > ts) ts = -lo;
    }
    nrms = sqrt(nrms);
    return (ts >= -1e-8 * (nrms > 1.0 ? nrms : 1.0)) ? 1.0 + ts : 0.0;
}

static double start_point(int a, const lmi_t *L, const double *H0, double omega)
{
    if (omega > 0.0) {
        memcpy(w_rhs, camt_ipm_x0c[a], sizeof(double) * NV);
        memcpy(w_Sm, camt_ipm_S0c[a], sizeof(double) * T2N);
        return 0.0;
    }
    return cold_start(a, L, H0);
}

/* ----------------------------------------------------------------- NT scaling */

/* C = A L for L lower triangular (s x s, zeros above the diagonal): the full product's sums
 * without the zero terms (row q of L has q + 1 nonzeros). */
static void mul_lower(const double *restrict A, const double *restrict Lw, double *restrict C,
                      int s)
{
    int i, j, q;
    for (i = 0; i < s; ++i) {
        double *restrict Ci = C + i * s, a = A[i * s + s - 1];
        const double *restrict Lq = Lw + (s - 1) * s;
        for (j = 0; j < s; ++j) Ci[j] = a * Lq[j];      /* the last row of L is full */
        for (q = s - 2; q >= 0; --q) {
            a = A[i * s + q];
            Lq = Lw + q * s;
            for (j = 0; j <= q; ++j) Ci[j] += a * Lq[j];
        }
    }
    s_flops += (double)s * s * (s + 1);
}

/* C = L B for L lower triangular: row i of C sums rows 0..i of B. */
static void lower_mul(const double *restrict Lw, const double *restrict B, double *restrict C,
                      int s)
{
    int i, j, q;
    for (i = 0; i < s; ++i) {
        double *restrict Ci = C + i * s, a = Lw[i * s];
        for (j = 0; j < s; ++j) Ci[j] = a * B[j];
        for (q = 1; q <= i; ++q) {
            const double *restrict Bq = B + q * s;
            a = Lw[i * s + q];
            for (j = 0; j < s; ++j) Ci[j] += a * Bq[j];
        }
    }
    s_flops += (double)s * s * (s + 1);
}

/* C = L^T B for L lower triangular and L^T B symmetric (B = Z L): the entries on and above the
 * diagonal, C[i][j] = sum_{q >= i} L[q][i] B[q][j], mirrored. */
static void lowert_mul_sym(const double *restrict Lw, const double *restrict B,
                           double *restrict C, int s)
{
    int i, j, q;
    for (i = 0; i < s; ++i) {
        double *restrict Ci = C + i * s, a = Lw[i * s + i];
        const double *restrict Bq = B + i * s;
        for (j = i; j < s; ++j) Ci[j] = a * Bq[j];
        for (q = i + 1; q < s; ++q) {
            a = Lw[q * s + i];
            Bq = B + q * s;
            for (j = i; j < s; ++j) Ci[j] += a * Bq[j];
        }
        for (j = i + 1; j < s; ++j) C[j * s + i] = Ci[j];
    }
    s_flops += (double)s * (s + 1) * (2 * s + 1) / 3.0;
}

/* NT scaling of (Sp, Zp) composed into R, Rti, lam (scaling.nt_update); W >= 6 s^2. With
 * ident, R and Rti are the identity on entry (the initial scaling): the new factors are
 * written without the products by R and Rti. Ls (lower, from the Cholesky factorisation) is
 * multiplied as a triangle, and Ls^T Z Ls (symmetric) is formed on and above the diagonal. */
static int nt_update(double *Sp, const double *Zp, int s, double *R, double *Rti, double *lam,
                     double *W, double *d, double *e, double *v, int ident)
{
    double *Ls = W, *T1 = W + s * s, *T2 = W + 2 * s * s, *T3 = W + 3 * s * s;
    double *T4 = W + 4 * s * s, *T5 = W + 5 * s * s;
    int i, j;
    if (!chol(Sp, Ls, s)) return 0;
    mul_lower(Zp, Ls, T1, s);           /* Z Ls */
    lowert_mul_sym(Ls, T1, T2, s);      /* Ls^T Z Ls */
    tridiag(T2, s, d, e, v, lam, T3, 1);
    if (!tql(d, e, s, T3)) return 0;
    for (j = 0; j < s; ++j) {
        if (!(d[j] > 0.0)) return 0;
        lam[j] = sqrt(d[j]);
    }
    transpose(T3, T5, s);
    lower_mul(Ls, T5, ident ? R : T2, s);
    NN(T1, T5, ident ? Rti : T4, s);
    for (j = 0; j < s; ++j) {
        double sl = sqrt(lam[j]);
        v[j] = 1.0 / sl;              /* the columns' factors of R and Rti */
        d[j] = 1.0 / (sl * lam[j]);
    }
    if (ident) {
        for (i = 0; i < s; ++i)
            for (j = 0; j < s; ++j) {
                R[i * s + j] *= v[j];
                Rti[i * s + j] *= d[j];
            }
        return 1;
    }
    for (i = 0; i < s; ++i)
        for (j = 0; j < s; ++j) {
            T2[i * s + j] *= v[j];
            T4[i * s + j] *= d[j];
        }
    NN(R, T2, Ls, s);
    NN(Rti, T4, T1, s);
    memcpy(R, Ls, sizeof(double) * (size_t)(s * s));
    memcpy(Rti, T1, sizeof(double) * (size_t)(s * s));
    return 1;
}

static int initial_scaling(const lmi_t *L, double omega, double shift, const double *x_prev,
                           const double *S_prev, const double *Z_prev, const double *Z0c)
{
    int i, b;
    double om0 = 1.0 - omega;
    for (i = 0; i < NV; ++i) w_x[i] = omega * x_prev[i] + om0 * w_rhs[i];
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        double *Rb = w_R + a2, *Rtib = w_Rti + a2, *Ab = w_W;
        for (i = 0; i < s; ++i) w_Sm[a2 + i * s + i] += shift;
        for (i = 0; i < s * s; ++i) {
            w_Sm[a2 + i] = omega * S_prev[a2 + i] + om0 * w_Sm[a2 + i];
            w_Zm[a2 + i] = omega * Z_prev[a2 + i] + om0 * Z0c[a2 + i];
        }
        memcpy(Ab, w_Sm + a2, sizeof(double) * (size_t)(s * s));
        if (!nt_update(Ab, w_Zm + a2, s, Rb, Rtib, w_lam + camt_ipm_o1[b], w_WN, w_td, w_te,
                       w_tv, 1))     /* R, Rti start at the identity */
            return 0;
    }
    return 1;
}

static double centred_kappa(void)
{
    double g = 0.0;
    int i;
    for (i = 0; i < N1; ++i) g += w_lam[i] * w_lam[i];
    g /= CAMT_IPM_NU;
    return g > 1e-300 ? g : 1e-300;
}

static int scaling_update(const lmi_t *L, double step)
{
    int b, r, q;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], a1 = camt_ipm_o1[b];
        double *B2 = w_W + SS, *B3 = w_W + 2 * SS;
        for (r = 0; r < s; ++r)
            for (q = 0; q < s; ++q) {
                double base = (r == q) ? w_lam[a1 + r] : 0.0;
                B2[r * s + q] = base + step * w_dst[a2 + r * s + q];
                B3[r * s + q] = base + step * w_dzt[a2 + r * s + q];
            }
        if (!nt_update(B2, B3, s, w_R + a2, w_Rti + a2, w_lam + a1, w_WN, w_td, w_te, w_tv,
                       0))
            return 0;
    }
    return 1;
}

/* s = R (L / tau) R^T into w_Sm, z = Rti (L / tau) Rti^T into w_Zm (scaling.unscale). */
static void unscale(const lmi_t *L, double tau)
{
    int b, i, j;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], a1 = camt_ipm_o1[b];
        double *B1 = w_W, *B2 = w_W + SS;
        for (j = 0; j < s; ++j) w_tq[j] = sqrt(w_lam[a1 + j] / tau);
        for (i = 0; i < s; ++i)
            for (j = 0; j < s; ++j) {
                B1[i * s + j] = w_R[a2 + i * s + j] * w_tq[j];
                B2[i * s + j] = w_Rti[a2 + i * s + j] * w_tq[j];
            }
        syrk(B1, s, s, w_Sm + a2);     /* B1 B1^T: the product B1 (B1^T), symmetric */
        syrk(B2, s, s, w_Zm + a2);
    }
}

/* ----------------------------------------------------------------- residuals, scaled data */

typedef struct { double cx, hz, nhrx, nrx, nhrz, nrz; } resid_t;

static void residuals(const lmi_t *L, const double *H0, const double *c, double tau,
                      resid_t *r)
{
    int i, b, k, q;
    double cx = 0.0, nhrx = 0.0, nrx = 0.0, hz = 0.0, nhrz = 0.0, nrz = 0.0;
    for (i = 0; i < NV; ++i) w_hrx[i] = 0.0;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b];
        const double *Zb = w_Zm + L->o2[b];
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
            double acc = 0.0;
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) acc += L->ev[q] * Zb[L->er[q] * s + L->ec[q]];
            w_hrx[L->kvar[k]] += acc;
        }
    }
    for (i = 0; i < NV; ++i) {
        w_rx[i] = c[i] * tau - w_hrx[i];
        cx += c[i] * w_x[i];
        nhrx += w_hrx[i] * w_hrx[i];
        nrx += w_rx[i] * w_rx[i];
    }
    nhrx = sqrt(nhrx);
    nrx = sqrt(nrx);
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        const double *Sb = w_Sm + a2, *Zb = w_Zm + a2, *Hb = H0 + a2;
        double *B1 = w_rzt + a2;
        for (i = 0; i < s * s; ++i) {
            B1[i] = Sb[i];
            hz += Hb[i] * Zb[i];
        }
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
            double xi = w_x[L->kvar[k]];
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) B1[L->er[q] * s + L->ec[q]] -= xi * L->ev[q];
        }
        for (i = 0; i < s * s; ++i) {
            double t;
            nhrz += B1[i] * B1[i];
            t = B1[i] - tau * Hb[i];
            B1[i] = t;
            nrz += t * t;
        }
    }
    s_flops += 6.0 * T2N + 4.0 * camt_ipm_eptr[0][camt_ipm_kptr[0][NB]];
    r->cx = cx;
    r->hz = hz;
    r->nhrx = nhrx;
    r->nrx = nrx;
    r->nhrz = sqrt(nhrz);
    r->nrz = sqrt(nrz);
}

/* The scaled residual r~ = Rti^T r Rti (w_rzt), H~ = Rti^T H0 Rti (w_Ht) and the F~_i
 * (w_Ft), all packed (svec; block b's at the start of its s^2 places). */
static void scaled_data(const lmi_t *L, const double *H0)
{
    int b;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], k0 = L->kptr[b], kb = L->kptr[b + 1] - k0;
        const double *Rtib = w_Rti + a2;
        double *B2 = w_W + SS;
        NN(w_rzt + a2, Rtib, B2, s);
        congruence_packed(Rtib, NULL, s, B2, s, w_rzt + a2);      /* Rti^T (r Rti) */
        NN(H0 + a2, Rtib, B2, s);
        congruence_packed(Rtib, NULL, s, B2, s, w_Ht + a2);
        if (kb > 0)      /* the F~_i, scattered through Tt */
            congruence_stack(L, k0, kb, s, Rtib, w_Tt, w_Ft + L->fo[k0]);
    }
}

/* ----------------------------------------------------------------- Schur complement */

static int schur_complement(const lmi_t *L)
{
    int i, j, b;
    for (i = 0; i < NV * NV; ++i) w_M[i] = 0.0;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], k0 = L->kptr[b], kb = L->kptr[b + 1] - k0;
        const double *F2;
        if (kb == 0) continue;
        F2 = w_Ft + L->fo[k0];
        gram(F2, s * s, kb, s * (s + 1) / 2, w_Mb);       /* <F~_i, F~_j> */
        for (i = 0; i < kb; ++i) {
            int ii = L->kvar[k0 + i];
            for (j = 0; j < kb; ++j) w_M[ii * NV + L->kvar[k0 + j]] += w_Mb[i * kb + j];
        }
    }
    for (i = 0; i < NV; ++i)
        for (j = i + 1; j < NV; ++j) {
            double a = 0.5 * (w_M[i * NV + j] + w_M[j * NV + i]);
            w_M[i * NV + j] = a;
            w_M[j * NV + i] = a;
        }
    if (!chol(w_M, w_LM, NV)) {
        double dmax = 0.0;
        for (i = 0; i < NV; ++i) dmax = fmax(dmax, w_M[i * NV + i]);
        for (i = 0; i < NV; ++i) w_M[i * NV + i] += 1e-13 * dmax + 1e-300;
        if (!chol(w_M, w_LM, NV)) return 0;
    }
    return 1;
}

/* The tau column: x1 = M^-1 (-c - <F~_i, H~>), z1 = -H~ - sum_i x1_i F~_i (packed in w_z1);
 * returns |z1|_F^2. */
static double tau_column(const lmi_t *L, const double *c)
{
    int i, b;
    double nz1 = 0.0;
    for (i = 0; i < NV; ++i) w_x1[i] = -c[i];
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], k0 = L->kptr[b], kb = L->kptr[b + 1] - k0;
        if (kb == 0) continue;
        dots(w_Ft + L->fo[k0], s * s, kb, s * (s + 1) / 2, w_Ht + L->o2[b], w_vb);
        for (i = 0; i < kb; ++i) w_x1[L->kvar[k0 + i]] -= w_vb[i];
    }
    cholsolve(w_LM, w_x1, NV);
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], k0 = L->kptr[b], kb = L->kptr[b + 1] - k0;
        int np = s * (s + 1) / 2;
        if (kb > 0) {
            for (i = 0; i < kb; ++i) w_vb[i] = w_x1[L->kvar[k0 + i]];
            combo(w_Ft + L->fo[k0], s * s, kb, np, w_vb, w_vf);
        } else {
            for (i = 0; i < np; ++i) w_vf[i] = 0.0;
        }
        for (i = 0; i < np; ++i) {
            double t = -w_Ht[a2 + i] - w_vf[i];
            w_z1[a2 + i] = t;
            nz1 += t * t;
        }
        s_flops += 3.0 * np;
    }
    return nz1;
}

/* ----------------------------------------------------------------- search direction */

static void complementarity_rhs(const lmi_t *L, int corrector, double sigma, double mu)
{
    int b, r, q;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], a1 = camt_ipm_o1[b];
        double *B1 = w_W, *Ub = w_U + a2;
        if (corrector) NN(w_dsa + a2, w_dza + a2, B1, s);
        for (r = 0; r < s; ++r)
            for (q = 0; q < s; ++q) {
                double rs = 0.0;
                if (r == q) rs = -w_lam[a1 + r] * w_lam[a1 + r] + sigma * mu;
                if (corrector) rs -= 0.5 * (B1[r * s + q] + B1[q * s + r]);
                Ub[r * s + q] = 2.0 * rs / (w_lam[a1 + r] + w_lam[a1 + q]);
            }
    }
}

/* The Newton direction (dx, dtau, dkappa; dst, dzt full for the step and the scaling
 * update). The right-hand side dst = U + om r~ and dzt = dst - sum_i dx_i F~_i are formed
 * packed (svec, in the first places of each block of w_dst, w_dzt), then unpacked: dzt =
 * its symmetric part + dtau z1, dst = U - dzt. */
static void newton_direction(const lmi_t *L, const double *c, double om, double rk, double rt,
                             double tau, double kappa, double nz1, double *dtau_o,
                             double *dkap_o)
{
    int i, b;
    double hdz = 0.0, cdx = 0.0, bt, dtau, dkap, nf = 0.0;
    for (i = 0; i < NV; ++i) w_dx[i] = -om * w_rx[i];
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], k0 = L->kptr[b], kb = L->kptr[b + 1] - k0;
        int np = s * (s + 1) / 2;
        double *Dp = w_dst + a2;
        svec(w_U + a2, s, Dp);
        for (i = 0; i < np; ++i) Dp[i] += om * w_rzt[a2 + i];
        if (kb == 0) continue;
        dots(w_Ft + L->fo[k0], s * s, kb, np, Dp, w_vb);
        for (i = 0; i < kb; ++i) w_dx[L->kvar[k0 + i]] += w_vb[i];
    }
    cholsolve(w_LM, w_dx, NV);
    for (i = 0; i < NV; ++i) cdx += c[i] * w_dx[i];
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], k0 = L->kptr[b], kb = L->kptr[b + 1] - k0;
        int np = s * (s + 1) / 2;
        if (kb > 0) {
            for (i = 0; i < kb; ++i) w_vb[i] = w_dx[L->kvar[k0 + i]];
            combo(w_Ft + L->fo[k0], s * s, kb, np, w_vb, w_vf);
        } else {
            for (i = 0; i < np; ++i) w_vf[i] = 0.0;
        }
        for (i = 0; i < np; ++i) {
            double t = w_dst[a2 + i] - w_vf[i];
            w_dzt[a2 + i] = t;
            hdz += w_Ht[a2 + i] * t;
        }
    }
    bt = -om * rt;
    dtau = -(bt - rk / tau - cdx - hdz) / (kappa / tau + nz1);
    dkap = (rk - kappa * dtau) / tau;
    for (i = 0; i < NV; ++i) w_dx[i] += dtau * w_x1[i];
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], np = s * (s + 1) / 2;
        double *Dz = w_dzt + a2, *Ds = w_dst + a2;
        const double *Ub = w_U + a2;
        for (i = 0; i < np; ++i) w_vf[i] = Dz[i] + dtau * w_z1[a2 + i];
        smat(w_vf, s, Dz);
        for (i = 0; i < s * s; ++i) Ds[i] = Ub[i] - Dz[i];
        nf += 9.0 * np + s * s - 2.0 * s;    /* svec, smat, the sums above */
    }
    s_flops += nf + 4.0 * NV;
    *dtau_o = dtau;
    *dkap_o = dkap;
}

static double step_length(const lmi_t *L, double t, double rtol)
{
    int b, kk, r, q;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b], a1 = camt_ipm_o1[b];
        double *B1 = w_W, *B4 = w_W + 3 * SS;
        for (r = 0; r < s; ++r) w_tq[r] = 1.0 / sqrt(w_lam[a1 + r]);
        for (kk = 0; kk < 2; ++kk) {
            const double *D = (kk == 0) ? w_dst + a2 : w_dzt + a2;
            double glo = INFINITY;
            int ok;
            for (r = 0; r < s; ++r) {
                double acc = 0.0;
                for (q = 0; q < s; ++q) {
                    double a = D[r * s + q] * w_tq[r] * w_tq[q];
                    B1[r * s + q] = a;
                    if (q != r) acc += fabs(a);
                }
                if (B1[r * s + r] - acc < glo) glo = B1[r * s + r] - acc;
            }
            s_flops += 4.0 * s * s;
            if (glo >= -t) continue;
            for (r = 0; r < s; ++r) B1[r * s + r] += t;
            ok = chol(B1, B4, s);
            for (r = 0; r < s; ++r) B1[r * s + r] -= t;
            if (ok) continue;
            tridiag(B1, s, w_td, w_te, w_tv, w_tp, B1, 0);
            t = neg_lmin(w_td, w_te, s, t, rtol);
        }
    }
    return t;
}

static double predictor_corrector(const lmi_t *L, const ipm_cfg_t *cfg, const double *c,
                                  double mu, double rt, double tau, double kappa, double nz1,
                                  double *dtau_o, double *dkap_o)
{
    double sigma = 0.0, step = 0.0, dtau = 0.0, dkap = 0.0, dtau_a = 0.0, dkap_a = 0.0;
    int ipass;
    for (ipass = 0; ipass < 2; ++ipass) {
        double om = 1.0 - sigma, rk, t;
        complementarity_rhs(L, ipass == 1, sigma, mu);
        rk = -tau * kappa + sigma * mu;
        if (ipass == 1) rk -= dtau_a * dkap_a;
        newton_direction(L, c, om, rk, rt, tau, kappa, nz1, &dtau, &dkap);
        t = step_length(L, ipass == 0 ? 1.0 : cfg->step, ipass == 0 ? 3e-2 : 1e-3);
        if (-dtau / tau > t) t = -dtau / tau;
        if (-dkap / kappa > t) t = -dkap / kappa;
        if (ipass == 0) {
            step = (t <= 1.0) ? 1.0 : 1.0 / t;
            sigma = pow(1.0 - step, (double)cfg->expon);
            memcpy(w_dsa, w_dst, sizeof(w_dsa));
            memcpy(w_dza, w_dzt, sizeof(w_dza));
            dtau_a = dtau;
            dkap_a = dkap;
        } else {
            step = (t <= cfg->step) ? 1.0 : cfg->step / t;
        }
    }
    *dtau_o = dtau;
    *dkap_o = dkap;
    return step;
}

/* ----------------------------------------------------------------- termination */

/* The acceptance test of verify() with the safety factor in vtol (termination.self_check). */
static int self_check(const lmi_t *L, const double *xs, const double *H0, double vtol)
{
    double *A = w_W;
    int b, i, j, k = 0, n = CAMT_N;
    double nf = 0.0;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b];
        double nd = 0.0, nrm;
        nf = 0.0;
        assemble_block(L, H0, b, xs, A);
        for (i = 0; i < s; ++i) {
            nd = fmax(nd, fabs(A[i * s + i]));
            for (j = 0; j < s; ++j) nf += A[i * s + j] * A[i * s + j];
        }
        nrm = fmax(fmax(nd, sqrt(nf / s)), 1.0);
        tridiag(A, s, w_td, w_te, w_tv, w_tp, A, 0);
        if (sturm(w_td, w_te, s, -vtol * nrm) > 0) return 0;
    }
    nf = 0.0;
    for (i = 0; i < n; ++i)
        for (j = i; j < n; ++j) {
            A[i * n + j] = xs[k];
            A[j * n + i] = xs[k];
            nf += xs[k] * xs[k] * (i == j ? 1.0 : 2.0);
            ++k;
        }
    tridiag(A, n, w_td, w_te, w_tv, w_tp, A, 0);
    if (sturm(w_td, w_te, n, 1e-12 * sqrt(nf)) > 0) return 0;
    return 1;
}

typedef struct {
    double pres, dres, gap, relgap, pinfres, pcost, mu, rt;
} progress_t;

static void progress(const resid_t *r, double tau, double kappa, double resx0, double resz0,
                     progress_t *p)
{
    double gap = 0.0, dcost;
    int i;
    p->rt = kappa + r->cx + r->hz;
    for (i = 0; i < N1; ++i) gap += w_lam[i] * w_lam[i];
    p->mu = (gap + tau * kappa) / (CAMT_IPM_NU + 1);
    gap = gap / (tau * tau);
    p->pcost = r->cx / tau;
    dcost = -r->hz / tau;
    p->relgap = INFINITY;
    if (p->pcost < 0.0) p->relgap = gap / -p->pcost;
    else if (dcost > 0.0) p->relgap = gap / dcost;
    p->pres = r->nrz / tau / resz0;
    p->dres = r->nrx / tau / resx0;
    p->pinfres = INFINITY;
    if (r->hz < 0.0) p->pinfres = r->nhrx / resx0 / (-r->hz);
    p->gap = gap;
    w_info[0] = p->pres;
    w_info[1] = p->dres;
    w_info[2] = gap;
    w_info[3] = p->relgap;
    w_info[4] = p->pinfres;
    w_info[5] = tau;
    w_info[6] = kappa;
}

typedef struct { int have_best, have_rel; double best_meas, rel_meas; } best_t;

static int termination(const lmi_t *L, const ipm_cfg_t *cfg, const double *H0, int it,
                       const progress_t *p, const resid_t *r, double tau, double resz0,
                       best_t *bs)
{
    double nxs = 0.0, sub;
    int i;
    if (!(isfinite(p->pres) && isfinite(p->dres) && isfinite(p->gap) && isfinite(tau)))
        return CAMT_IPM_NONFINITE;
    for (i = 0; i < NV; ++i) nxs += w_x[i] * w_x[i];
    nxs = sqrt(nxs) / tau;
    sub = (fmax(p->gap, 0.0) + r->nrx / tau * nxs) / fmax(fabs(p->pcost), 1e-300);
    w_info[8] = sub;
    if (p->pres <= cfg->redtol
        && ((p->dres <= cfg->redtol && (p->gap <= cfg->abstol || p->relgap <= cfg->redtol))
            || sub <= cfg->subtol)) {
        double meas;
        for (i = 0; i < NV; ++i) w_xs[i] = w_x[i] / tau;
        if (p->pres <= cfg->feastol && p->dres <= cfg->dfeastol
            && (p->gap <= cfg->abstol || p->relgap <= cfg->reltol))
            if (self_check(L, w_xs, H0, cfg->vtol)) return CAMT_IPM_OPTIMAL;
        meas = fmax(p->pres, fmin(fmax(p->dres, fmin(p->gap, p->relgap)), sub));
        if (meas < bs->best_meas) {
            bs->best_meas = meas;
            bs->have_best = 1;
            memcpy(w_xbest, w_xs, sizeof(w_xbest));
        }
    } else if (!bs->have_best && p->pres <= cfg->feastol && p->dres <= cfg->rdfeastol
               && (p->gap <= cfg->abstol || p->relgap <= cfg->rgaptol)) {
        double meas = fmax(p->dres, fmin(p->gap, p->relgap));
        if (meas < bs->rel_meas) {
            bs->rel_meas = meas;
            bs->have_rel = 1;
            for (i = 0; i < NV; ++i) w_xrel[i] = w_x[i] / tau;
        }
    }
    if (bs->have_best && fmax(p->pres, p->dres) > 100.0 * bs->best_meas) return CAMT_IPM_STALL;
    if (bs->have_rel && fmax(p->pres, p->dres) > 100.0 * fmax(bs->rel_meas, cfg->feastol))
        return CAMT_IPM_STALL;
    if (p->pinfres <= cfg->feastol) return CAMT_IPM_INFEASIBLE;
    if (r->cx < 0.0 && r->nhrz / resz0 / (-r->cx) <= cfg->feastol) return CAMT_IPM_DUAL_INFEASIBLE;
    if (it == cfg->max_iter) return CAMT_IPM_MAX_ITER;
    return CAMT_IPM_RUNNING;
}

static int fallback(const lmi_t *L, const ipm_cfg_t *cfg, const double *H0, int code,
                    const best_t *bs)
{
    /* a spent budget (MCU option) still returns the best verified reduced-accuracy iterate */
    if (code == CAMT_IPM_OPTIMAL || code == CAMT_IPM_INFEASIBLE || code == CAMT_IPM_TIME_LIMIT)
        return code;
    if (bs->have_best && self_check(L, w_xbest, H0, cfg->vtol)) {
        w_info[7] = 1.0;
        memcpy(w_xs, w_xbest, sizeof(w_xs));
        return CAMT_IPM_OPTIMAL;
    }
    if (bs->have_rel && self_check(L, w_xrel, H0, cfg->vtol)) {
        w_info[7] = 2.0;
        memcpy(w_xs, w_xrel, sizeof(w_xs));
        return CAMT_IPM_OPTIMAL_INACCURATE;
    }
    return code;
}

/* ----------------------------------------------------------------- the kernel */

/* kernel.ipm_kernel: the point into w_xs, the normalised iterates into w_Sm, w_Zm. */
static int ipm_kernel(int a, const ipm_cfg_t *cfg, const double *H0, double omega,
                      const double *x_prev, const double *S_prev, const double *Z_prev,
                      int *iters)
{
    lmi_t L;
    const double *c = camt_ipm_c[a];
    double shift, tau = 1.0, kappa, resx0 = 0.0, resz0 = 0.0;
    int i, it = 0, code = CAMT_IPM_MAX_ITER;
    best_t bs = {0, 0, INFINITY, INFINITY};
    ipm_lmi(a, &L);
    for (i = 0; i < NV; ++i) w_xs[i] = 0.0;
    for (i = 0; i < 9; ++i) w_info[i] = NAN;
    w_info[7] = 0.0;
    *iters = 0;
    shift = start_point(a, &L, H0, omega);
    if (!initial_scaling(&L, omega, shift, x_prev, S_prev, Z_prev, camt_ipm_Z0c[a]))
        return CAMT_IPM_SCALING_FAILED;
    kappa = (omega > 0.0 && cfg->centred_kappa) ? centred_kappa() : 1.0;
    for (i = 0; i < NV; ++i) resx0 += c[i] * c[i];
    resx0 = fmax(1.0, sqrt(resx0));
    for (i = 0; i < T2N; ++i) resz0 += H0[i] * H0[i];
    resz0 = fmax(1.0, sqrt(resz0));
    for (it = 0; it <= cfg->max_iter; ++it) {
        resid_t r;
        progress_t p;
        double nz1, step, dtau, dkap;
        unscale(&L, 1.0);
        residuals(&L, H0, c, tau, &r);
        progress(&r, tau, kappa, resx0, resz0, &p);
        code = termination(&L, cfg, H0, it, &p, &r, tau, resz0, &bs);
        if (code != CAMT_IPM_RUNNING) break;
        if (s_budget_ipm > 0 && s_left_ipm-- <= 0) {    /* MCU option: no step left */
            code = CAMT_IPM_BUDGET;
            break;
        }
        scaled_data(&L, H0);
        if (!schur_complement(&L)) {
            code = CAMT_IPM_SINGULAR_SCHUR;
            break;
        }
        nz1 = tau_column(&L, c);
        step = predictor_corrector(&L, cfg, c, p.mu, p.rt, tau, kappa, nz1, &dtau, &dkap);
        if (!(step > 1e-10)) {
            code = CAMT_IPM_STALL;
            break;
        }
        for (i = 0; i < NV; ++i) w_x[i] += step * w_dx[i];
        tau += step * dtau;
        kappa += step * dkap;
        if (!scaling_update(&L, step)) {
            code = CAMT_IPM_SCALING_FAILED;
            break;
        }
    }
    if (it > cfg->max_iter) it = cfg->max_iter;
    code = fallback(&L, cfg, H0, code, &bs);
    unscale(&L, tau);
    s_last_tau = tau;
    *iters = it;
    return code;
}

/* ----------------------------------------------------------------- the front end */

typedef struct {
    double x[NV], S[T2N], Z[T2N], H0[T2N];
    int iters;
    int solved;     /* a solution (0: the interrupted iterate of the MCU budget) */
} ipm_prev_t;

/* InteriorPointSolver._history: the last CAMT_IPM_WARM_HISTORY kept points of rung a, a ring;
 * s_hist[a][s_head[a]] is the last one (_prev), s_hist[a][(s_head[a] - j) mod H] the j-th
 * before it (j < s_nkept[a]; s_nkept[a] = 0: no previous point). */
#define NHIST CAMT_IPM_WARM_HISTORY
static ipm_prev_t s_hist[CAMT_NA][NHIST];
static int s_head[CAMT_NA], s_nkept[CAMT_NA];
static double s_history_starts;     /* warm starts from an older point than the last */

double camt_solver_history_starts(void) { return s_history_starts; }

static ipm_prev_t *last_point(int a) { return &s_hist[a][s_head[a]]; }

/* The slot of a new kept point of rung a (the oldest is dropped when the ring is full); a
 * last point that is an interrupted iterate (MCU budget) is replaced, so that a solve spread
 * over several samples does not push the kept solutions out. */
static ipm_prev_t *keep_point(int a, int solved)
{
    if (s_nkept[a] > 0 && last_point(a)->solved) {
        s_head[a] = (s_head[a] + 1) % NHIST;
        if (s_nkept[a] < NHIST) s_nkept[a] += 1;
    } else if (s_nkept[a] == 0) {
        s_head[a] = 0;
        s_nkept[a] = 1;
    }
    last_point(a)->solved = solved;
    return last_point(a);
}

static void cfg_default(ipm_cfg_t *cfg)
{
    cfg->feastol = CAMT_IPM_FEASTOL;
    cfg->dfeastol = CAMT_IPM_DFEASTOL;
    cfg->abstol = CAMT_IPM_ABSTOL;
    cfg->reltol = CAMT_IPM_RELTOL;
    cfg->redtol = CAMT_IPM_REDTOL;
    cfg->subtol = CAMT_IPM_SUBTOL;
    cfg->vtol = CAMT_IPM_VTOL;
    cfg->step = CAMT_IPM_STEP;
    cfg->max_iter = CAMT_IPM_MAX_ITERATIONS;
    cfg->expon = CAMT_IPM_EXPON;
    cfg->centred_kappa = CAMT_IPM_CENTRED_KAPPA;
    cfg->rdfeastol = CAMT_IPM_RDFEASTOL;
    cfg->rgaptol = CAMT_IPM_RGAPTOL;
}

/* InteriorPointSolver.warm_weight_for */
static double warm_weight_for(const ipm_prev_t *pv, const double *H0)
{
    double d2 = 0.0, h2 = 0.0, change;
    int i;
    if (!CAMT_IPM_WARM_ADAPTIVE) return CAMT_IPM_WARM_WEIGHT;
    for (i = 0; i < T2N; ++i) {
        double t = H0[i] - pv->H0[i];
        d2 += t * t;
        h2 += H0[i] * H0[i];
    }
    change = sqrt(d2) / fmax(1.0, sqrt(h2));
    if (!(change < CAMT_IPM_WARM_JUMP_REL)) return CAMT_IPM_WARM_JUMP;
    if (pv->iters <= CAMT_IPM_WARM_LIGHT_MAX_ITER) return CAMT_IPM_WARM_LIGHT;
    return CAMT_IPM_WARM_WEIGHT;
}

static double dist(const double *H0, const double *Hj)
{
    double d2 = 0.0;
    int i;
    for (i = 0; i < T2N; ++i) {
        double t = H0[i] - Hj[i];
        d2 += t * t;
    }
    return sqrt(d2);
}

/* InteriorPointSolver.warm_start_for: the last point, unless the data changed by at least
 * warm_jump_rel since it and an older kept solution of at most warm_history_max_iter
 * iterations has data nearer than warm_history_ratio times the last one's: the nearest of
 * those (the newest of equally near ones). Needs a previous point. */
static const ipm_prev_t *warm_start_for(int a, const double *H0)
{
    const ipm_prev_t *last = last_point(a), *best = last;
    double h2 = 0.0, d_last, d_best;
    int i, j;
    if (!CAMT_IPM_WARM_ADAPTIVE || s_nkept[a] < 2) return last;
    for (i = 0; i < T2N; ++i) h2 += H0[i] * H0[i];
    d_last = dist(H0, last->H0);
    if (d_last < CAMT_IPM_WARM_JUMP_REL * fmax(1.0, sqrt(h2))) return last;
    d_best = CAMT_IPM_WARM_HISTORY_RATIO * d_last;
    for (j = 1; j < s_nkept[a]; ++j) {
        const ipm_prev_t *e = &s_hist[a][(s_head[a] - j + NHIST) % NHIST];
        if (e->solved && e->iters <= CAMT_IPM_WARM_HISTORY_MAX_ITER) {
            double d = dist(H0, e->H0);
            if (d < d_best) {
                best = e;
                d_best = d;
            }
        }
    }
    return best;
}

static const double s_zeroT[T2N];
static const double s_zeroN[NV];

static int ipm_run(int a, const double *H0, int warm, int expon, int *iters)
{
    ipm_cfg_t cfg;
    s_cnt[CAMT_CNT_KERNEL_RUNS] += 1.0;
    cfg_default(&cfg);
    if (expon > 0) cfg.expon = expon;
    if (warm) {
        const ipm_prev_t *pv = warm_start_for(a, H0);
        if (pv != last_point(a)) s_history_starts += 1.0;
        cfg.max_iter = CAMT_IPM_WARM_MAX_ITERATIONS;
        return ipm_kernel(a, &cfg, H0, warm_weight_for(pv, H0), pv->x, pv->S, pv->Z, iters);
    }
    return ipm_kernel(a, &cfg, H0, 0.0, s_zeroN, s_zeroT, s_zeroT, iters);
}

static int is_final(int code)
{
    return code == CAMT_IPM_OPTIMAL || code == CAMT_IPM_OPTIMAL_INACCURATE
           || code == CAMT_IPM_INFEASIBLE || code == CAMT_IPM_TIME_LIMIT
           || code == CAMT_IPM_BUDGET;
}

static int is_restart(int code)
{
    return code == CAMT_IPM_STALL || code == CAMT_IPM_SINGULAR_SCHUR
           || code == CAMT_IPM_SCALING_FAILED || code == CAMT_IPM_NONFINITE;
}

/* ----------------------------------------------------------------- Farkas certificates */

/* CertificateChecker (camt_mpc.online.solvers.certificate): W_b >= 0 with sum <F0_b, W_b> =
 * -1 excludes every z with ||z|| < 1 / ||g||, g_i = sum_b <F_bi, W_b>. */
static double k_W[T2N], k_W2[T2N], k_g[NV], k_eg[NV];
static double s_cert[CAMT_NA][T2N];
static int s_have_cert[CAMT_NA];

/* _evaluate: Wn = W / -<H0, W>; the radius (>= 0), or -1 when W is not a certificate. */
static double cert_evaluate(const lmi_t *L, const double *H0, const double *W, double *Wn)
{
    const double eps = 2.220446049250313e-16;
    double h = 0.0, ah = 0.0, eh, res = 0.0;
    int i, b, k, q;
    for (i = 0; i < T2N; ++i) h += H0[i] * W[i];
    if (!(isfinite(h) && h < 0.0)) return -1.0;
    for (i = 0; i < T2N; ++i) {
        Wn[i] = W[i] / -h;
        ah += fabs(H0[i]) * fabs(Wn[i]);
    }
    for (i = 0; i < NV; ++i) k_g[i] = k_eg[i] = 0.0;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b];
        const double *Wb = Wn + L->o2[b];
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k)
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) {
                double w = Wb[L->er[q] * s + L->ec[q]];
                k_g[L->kvar[k]] += L->ev[q] * w;
                k_eg[L->kvar[k]] += fabs(L->ev[q]) * fabs(w);
            }
    }
    eh = 4.0 * T2N * eps * ah;
    for (i = 0; i < NV; ++i) {
        double t = fabs(k_g[i]) + 4.0 * T2N * eps * k_eg[i];
        res += t * t;
    }
    res = sqrt(res);
    s_flops += 8.0 * T2N;
    if (!(isfinite(res) && eh < 0.5)) return -1.0;
    return res > 0.0 ? (1.0 - eh) / res : INFINITY;
}

/* _clip: every block projected onto the PSD cone (eigenvalues clipped at 0); 0 on failure. */
static int cert_clip(const lmi_t *L, const double *W, double *out)
{
    int b, i, j, r;
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        double *A = w_W, *Q = w_W + SS;
        for (i = 0; i < s; ++i)
            for (j = 0; j < s; ++j) A[i * s + j] = 0.5 * (W[a2 + i * s + j] + W[a2 + j * s + i]);
        tridiag(A, s, w_td, w_te, w_tv, w_tp, Q, 1);
        if (!tql(w_td, w_te, s, Q)) return 0;
        for (i = 0; i < s; ++i)
            for (j = 0; j < s; ++j) {
                double acc = 0.0;
                for (r = 0; r < s; ++r)
                    if (w_td[r] > 0.0) acc += w_td[r] * Q[r * s + i] * Q[r * s + j];
                out[a2 + i * s + j] = acc;
            }
        s_flops += 3.0 * (double)s * s * s;
    }
    return 1;
}

/* check (polish on): the certificate of the dual matrix Z into s_cert-compatible Wout; its
 * radius, or -1 when Z is not one. */
static double cert_check(int a, const lmi_t *L, const double *H0, const double *Z,
                         double *Wout)
{
    double rad, rad2, y[NV];
    int i, b, k, q;
    for (i = 0; i < T2N; ++i)
        if (!isfinite(Z[i])) return -1.0;
    if (!cert_clip(L, Z, k_W2)) return -1.0;
    rad = cert_evaluate(L, H0, k_W2, Wout);
    if (rad < 0.0) return rad;
    for (i = 0; i < NV; ++i) y[i] = k_g[i];      /* G Wn of the evaluation */
    cholsolve(camt_ipm_L0[a], y, NV);            /* the Gram matrix G G^T = L0 L0^T */
    memcpy(k_W, Wout, sizeof(k_W));
    for (b = 0; b < NB; ++b) {
        int s = L->bsz[b];
        double *Wb = k_W + L->o2[b];
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k)
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q)
                Wb[L->er[q] * s + L->ec[q]] -= L->ev[q] * y[L->kvar[k]];
    }
    if (!cert_clip(L, k_W, k_W2)) return rad;
    rad2 = cert_evaluate(L, H0, k_W2, k_W);
    if (rad2 > rad) {
        memcpy(Wout, k_W, sizeof(k_W));
        rad = rad2;
    }
    return rad;
}

/* InteriorPointSolver.solve: the previous sample's plain certificate re-checked first, the
 * kernel's infeasibility verdicts checked as in numpy (a rejected one is a stall: restart),
 * a warm give-up repeated cold, stalls restarted with the centring exponents 2 and 1. The
 * certificate of the data xs = 0 (global_certificate) is not used: the kernel finds the
 * verdict itself then. Returns a CAMT_IPM_* code; INFEASIBLE also for a within-radius one. */
static int ipm_solve(int a, const double *H0, double *z, int *iters);
int camt_ipm_solve(int a, const double *H0, double *z, int *iters)
{
    double f0 = s_flops;
    int code = ipm_solve(a, H0, z, iters);
    s_cnt[CAMT_CNT_FLOPS_IPM] += s_flops - f0;
    return code;
}

static int ipm_solve(int a, const double *H0, double *z, int *iters)
{
    static const int expons[2] = {2, 1};
    static double Wc[T2N], Wbest[T2N];
    int warm = CAMT_IPM_WARM && s_nkept[a] > 0, it, code, e, total;
    double rad = -1.0, r;
    lmi_t L;
    ipm_lmi(a, &L);
    for (it = 0; it < T2N; ++it)
        if (!isfinite(H0[it])) return CAMT_IPM_NONFINITE;
    if (s_have_cert[a]) {                /* _reuse_certificate */
        r = cert_evaluate(&L, H0, s_cert[a], Wc);
        if (r >= CAMT_IPM_PLAIN_RADIUS) {
            memcpy(s_cert[a], Wc, sizeof(Wc));
            return CAMT_IPM_INFEASIBLE;
        }
    }
    code = ipm_run(a, H0, warm, 0, &it);
    total = it;
    if (code == CAMT_IPM_INFEASIBLE) {
        rad = cert_check(a, &L, H0, w_Zm, Wbest);
        if (rad < 0.0) code = CAMT_IPM_STALL;
    }
    if (warm && !is_final(code)) {      /* a give-up: repeat cold */
        s_cnt[CAMT_CNT_COLD_REPEATS] += 1.0;
        code = ipm_run(a, H0, 0, 0, &it);
        total += it;
        if (code == CAMT_IPM_INFEASIBLE) {
            r = cert_check(a, &L, H0, w_Zm, Wc);
            if (r >= 0.0 && (rad < 0.0 || r > rad)) {
                rad = r;
                memcpy(Wbest, Wc, sizeof(Wc));
            }
            if (rad < 0.0) code = CAMT_IPM_STALL;
        }
    }
    for (e = 0; e < 2; ++e) {           /* restarts with another centring exponent */
        if (!is_restart(code)) break;
        s_cnt[CAMT_CNT_RESTARTS] += 1.0;
        code = ipm_run(a, H0, 0, expons[e], &it);
        total += it;
        if (code == CAMT_IPM_INFEASIBLE) {
            rad = cert_check(a, &L, H0, w_Zm, Wbest);
            if (rad < 0.0) code = CAMT_IPM_STALL;
        }
    }
    *iters += total;
    s_have_cert[a] = 0;
    if (code == CAMT_IPM_INFEASIBLE && rad >= CAMT_IPM_PLAIN_RADIUS) {
        memcpy(s_cert[a], Wbest, sizeof(Wbest));
        s_have_cert[a] = 1;
    }
    if (code == CAMT_IPM_BUDGET && total > 0 && isfinite(s_last_tau) && s_last_tau > 0.0) {
        /* MCU option: the interrupted iterate (x / tau, s / tau, z / tau, interior) is the
         * next sample's warm start, so a solve spread over several samples still converges
         * while the data change slowly; its point is not used (F(k-1) is kept) */
        ipm_prev_t *pv = keep_point(a, 0);
        for (it = 0; it < NV; ++it) pv->x[it] = w_x[it] / s_last_tau;
        memcpy(pv->S, w_Sm, sizeof(pv->S));
        memcpy(pv->Z, w_Zm, sizeof(pv->Z));
        memcpy(pv->H0, H0, sizeof(pv->H0));
        pv->iters = total;
    }
    if (code == CAMT_IPM_OPTIMAL || code == CAMT_IPM_OPTIMAL_INACCURATE) {
        ipm_prev_t *pv = keep_point(a, 1);
        memcpy(pv->x, w_xs, sizeof(pv->x));
        memcpy(pv->S, w_Sm, sizeof(pv->S));
        memcpy(pv->Z, w_Zm, sizeof(pv->Z));
        memcpy(pv->H0, H0, sizeof(pv->H0));
        pv->iters = total;
        memcpy(z, w_xs, sizeof(double) * NV);
    }
    return code;
}

/* ===================================================================== the tie-break */

static double c_S[CT2N], c_dS[CT2N], c_Wall[CT2N], c_Mall[CT2N], c_Uall[CT2N];
#define c_P w_Tt      /* the IPM and the centre never run at the same time */
#define c_Ft w_Ft
static double c_Hb[CKMAX * CKMAX];
static double c_A[SS], c_L[SS], c_R[SS], c_T1[SS], c_H[NV * NV], c_LH[NV * NV];
static double c_a[NV], c_dz[NV], c_z[NV], c_H0[CT2N];

static int slacks_pd(const lmi_t *L, double t)
{
    int b, i;
    for (b = 0; b < L->nb; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        for (i = 0; i < s * s; ++i) c_A[i] = c_S[a2 + i] + t * c_dS[a2 + i];
        if (!chol(c_A, c_L, s)) return 0;
    }
    return 1;
}

static int initial_slacks(const lmi_t *L, const double *H0, const double *z)
{
    int feasible = 1, b, i, it;
    for (b = 0; b < L->nb; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        double nrm = 0.0, shift = 0.0;
        assemble_block(L, H0, b, z, c_A);
        for (i = 0; i < s; ++i) nrm = fmax(nrm, fabs(c_A[i * s + i]));
        for (it = 0; it < 60; ++it) {
            for (i = 0; i < s * s; ++i) c_T1[i] = c_A[i];
            for (i = 0; i < s; ++i) c_T1[i * s + i] += shift;
            if (chol(c_T1, c_L, s)) break;
            shift = (shift == 0.0) ? 1e-6 * fmax(nrm, 1e-12) : 4.0 * shift;
        }
        if (shift > 0.0) feasible = 0;
        for (i = 0; i < s * s; ++i) c_S[a2 + i] = c_A[i];
        for (i = 0; i < s; ++i) c_S[a2 + i * s + i] += shift;
    }
    return feasible;
}

static int inverse_slacks(const lmi_t *L, const double *H0, const double *z, int feasible)
{
    int b, i, j, k, q;
    for (b = 0; b < L->nb; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        double *Ut = c_Uall + a2, *W = c_Wall + a2, *Mb = c_Mall + a2;
        for (i = 0; i < s * s; ++i) c_A[i] = c_S[a2 + i];
        if (!chol(c_A, c_L, s)) return 0;
        for (j = 0; j < s; ++j) {
            for (i = 0; i < j; ++i) Ut[j * s + i] = 0.0;
            Ut[j * s + j] = 1.0 / c_L[j * s + j];
            for (i = j + 1; i < s; ++i) {
                double acc = 0.0;
                for (k = j; k < i; ++k) acc += c_L[i * s + k] * Ut[j * s + k];
                Ut[j * s + i] = -acc / c_L[i * s + i];
            }
        }
        for (i = 0; i < s; ++i)
            for (j = i; j < s; ++j) {
                double acc = 0.0;
                for (k = j; k < s; ++k) acc += Ut[i * s + k] * Ut[j * s + k];
                W[i * s + j] = acc;
                W[j * s + i] = acc;
            }
        s_flops += 2.0 * (double)s * s * s / 3.0;
        for (i = 0; i < s * s; ++i) Mb[i] = W[i];
        if (feasible) continue;
        assemble_block(L, H0, b, z, c_A);
        for (i = 0; i < s * s; ++i) c_R[i] = c_S[a2 + i] - c_A[i];
        NN(W, c_R, c_T1, s);
        for (i = 0; i < s; ++i)
            for (j = 0; j < s; ++j) {
                double acc = 0.0;
                for (q = 0; q < s; ++q) acc += c_T1[i * s + q] * W[q * s + j];
                Mb[i * s + j] += acc;
            }
        s_flops += 2.0 * (double)s * s * s;
    }
    return 1;
}

static void hessian_block_dense(const lmi_t *L, int b)
{
    int s = L->bsz[b], k0 = L->kptr[b], kb = L->kptr[b + 1] - k0, i, j;
    congruence_stack(L, k0, kb, s, c_Uall + L->o2[b], c_P, c_Ft);
    gram(c_Ft, s * s, kb, s * (s + 1) / 2, c_Hb);      /* tr(F_i W F_j W) = <F~_i, F~_j> */
    for (i = 0; i < kb; ++i) {
        int vi = L->kvar[k0 + i];
        for (j = 0; j < kb; ++j) {
            int vj = L->kvar[k0 + j];
            if (vj >= vi) c_H[vi * NV + vj] += c_Hb[i * kb + j];
        }
    }
}

static void hessian_block_sparse(const lmi_t *L, int b)
{
    int s = L->bsz[b], a2 = L->o2[b], k, k2, q, q2;
    for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
        int vi = L->kvar[k];
        for (k2 = L->kptr[b]; k2 < L->kptr[b + 1]; ++k2) {
            int vj = L->kvar[k2];
            double acc = 0.0;
            if (vj < vi) continue;
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) {
                int p_ = L->er[q], q_ = L->ec[q];
                double fv = L->ev[q];
                for (q2 = L->eptr[k2]; q2 < L->eptr[k2 + 1]; ++q2)
                    acc += fv * L->ev[q2] * c_Wall[a2 + q_ * s + L->er[q2]]
                           * c_Wall[a2 + L->ec[q2] * s + p_];
                s_flops += 4.0 * (L->eptr[k2 + 1] - L->eptr[k2]);
            }
            c_H[vi * NV + vj] += acc;
        }
    }
}

static void newton_system(const lmi_t *L, const int *dense)
{
    int i, j, b, k, q;
    for (i = 0; i < NV; ++i) c_a[i] = 0.0;
    for (i = 0; i < NV * NV; ++i) c_H[i] = 0.0;
    for (b = 0; b < L->nb; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
            double acc = 0.0;
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q)
                acc += L->ev[q] * c_Mall[a2 + L->ec[q] * s + L->er[q]];
            c_a[L->kvar[k]] += acc;
        }
        if (L->kptr[b + 1] == L->kptr[b]) continue;
        if (dense[b]) hessian_block_dense(L, b); else hessian_block_sparse(L, b);
    }
    for (i = 0; i < NV; ++i)
        for (j = 0; j < i; ++j) c_H[i * NV + j] = c_H[j * NV + i];
}

static void slack_step(const lmi_t *L, const double *H0, const double *z)
{
    int b, i, k, q;
    for (b = 0; b < L->nb; ++b) {
        int s = L->bsz[b], a2 = L->o2[b];
        assemble_block(L, H0, b, z, c_A);
        for (k = L->kptr[b]; k < L->kptr[b + 1]; ++k) {
            double di = c_dz[L->kvar[k]];
            for (q = L->eptr[k]; q < L->eptr[k + 1]; ++q) c_A[L->er[q] * s + L->ec[q]] += di * L->ev[q];
        }
        for (i = 0; i < s * s; ++i) c_dS[a2 + i] = c_A[i] - c_S[a2 + i];
    }
}

static void set_slacks_to_blocks(const lmi_t *L, const double *H0, const double *z)
{
    int b;
    for (b = 0; b < L->nb; ++b) assemble_block(L, H0, b, z, c_S + L->o2[b]);
}

/* the early stops of a start (tiebreak._centre_kernel's min_step, max_infeasible,
 * decrement_ratio): the warm start's CAMT_CT_WARM_*, the blend's CAMT_CT_BLEND_INFEASIBLE,
 * none for the minimum-gamma start */
typedef struct { double min_step; int max_infeasible; double ratio; } centre_stops_t;

/* tiebreak._centre_kernel: 0 / 4 converged (decrement / self-concordance bound), 1 iteration
 * limit, 2 singular Newton system, 3 no admissible step, 5 the sample's budget is spent,
 * 6 given up early by the start's stops. */
static int centre_kernel(const lmi_t *L, const int *dense, const double *H0, const double *z0,
                         int max_iter, double tol, const centre_stops_t *stop, double *z,
                         int *iters)
{
    int feasible, it, code = 1, i, n;
    double lam = INFINITY, lam_prev = INFINITY;
    memcpy(z, z0, sizeof(double) * NV);
    feasible = initial_slacks(L, H0, z);
    *iters = 0;
    for (it = 0; it < max_iter; ++it) {
        double lam2 = 0.0, bound, t;
        int ok = 0;
        if (s_budget_ct > 0 && s_left_ct-- <= 0) {
            *iters = it;
            return 5;
        }
        if (!inverse_slacks(L, H0, z, feasible)) { *iters = it; return 3; }
        newton_system(L, dense);
        if (!chol(c_H, c_LH, NV)) {
            /* tiebreak.INFEASIBLE_DAMPING: H + mu diag(H) in the infeasible phase */
            if (feasible) { *iters = it; return 2; }
            for (i = 0; i < NV; ++i) c_H[i * NV + i] += CAMT_CT_DAMPING * c_H[i * NV + i];
            if (!chol(c_H, c_LH, NV)) { *iters = it; return 2; }
        }
        memcpy(c_dz, c_a, sizeof(c_dz));
        cholsolve(c_LH, c_dz, NV);
        for (i = 0; i < NV; ++i) lam2 += c_a[i] * c_dz[i];
        lam = sqrt(fmax(lam2, 0.0));
        if (feasible && lam <= tol) {
            code = 0;
            break;
        }
        if (feasible && lam > 0.25 && lam > stop->ratio * lam_prev) {
            *iters = it + 1;
            return 6;
        }
        lam_prev = feasible ? lam : INFINITY;
        slack_step(L, H0, z);
        bound = (lam < 1.0) ? (lam / (1.0 - lam)) * (lam / (1.0 - lam)) : INFINITY;
        if (feasible && bound <= tol && slacks_pd(L, 1.0)) {
            for (i = 0; i < NV; ++i) z[i] += c_dz[i];
            *iters = it + 1;
            return 4;
        }
        t = (feasible && lam > 0.25) ? 1.0 / (1.0 + lam) : 1.0;
        for (n = 0; n < 60; ++n) {
            if (slacks_pd(L, t)) { ok = 1; break; }
            t *= 0.5;
        }
        if (!ok) { *iters = it; return 3; }
        if (!feasible && t < stop->min_step) { *iters = it + 1; return 6; }
        for (i = 0; i < NV; ++i) z[i] += t * c_dz[i];
        if (feasible || t == 1.0) {
            feasible = 1;
            set_slacks_to_blocks(L, H0, z);
        } else {
            for (i = 0; i < CT2N; ++i) c_S[i] += t * c_dS[i];
            if (stop->max_infeasible >= 0 && stop->max_infeasible <= it + 1) {
                *iters = it + 1;
                return 6;
            }
        }
    }
    *iters = (it < max_iter) ? it + 1 : max_iter;
    return code;
}

typedef struct { double prev[NV], home[NV]; int have_prev, have_home; } centre_state_t;
static centre_state_t s_ct[CAMT_NA];

/* AnalyticCentre.solve: starts warm (the previous centre, else hint, else home; at most
 * CAMT_CT_WARM_NEWTON steps and the early stops CAMT_CT_WARM_MIN_STEP, _INFEASIBLE,
 * _DECREMENT_RATIO), blend (given up when still infeasible after CAMT_CT_BLEND_INFEASIBLE
 * steps), then the minimum-gamma point. */
static int centre_solve(int a, const double *H0, const double *z_star, const double *hint,
                        double *z, int *iters);
int camt_centre_solve(int a, const double *H0, const double *z_star, const double *hint,
                      double *z, int *iters)
{
    double f0 = s_flops;
    int ok = centre_solve(a, H0, z_star, hint, z, iters);
    s_cnt[CAMT_CNT_FLOPS_CENTRE] += s_flops - f0;
    return ok;
}

static int centre_solve(int a, const double *H0, const double *z_star, const double *hint,
                        double *z, int *iters)
{
    lmi_t L;
    centre_state_t *cs = &s_ct[a];
    const double *warm = cs->have_prev ? cs->prev : hint ? hint : cs->have_home ? cs->home : NULL;
    static const centre_stops_t warm_stops = {CAMT_CT_WARM_MIN_STEP, CAMT_CT_WARM_INFEASIBLE,
                                              CAMT_CT_WARM_DECREMENT_RATIO};
    static const centre_stops_t blend_stops = {0.0, CAMT_CT_BLEND_INFEASIBLE, INFINITY};
    static const centre_stops_t no_stops = {0.0, -1, INFINITY};
    double z0[NV];
    int kind, code = -1, i, it;
    if (s_budget_ct < 0) return 0;   /* MCU option: no tie-break (the minimum-gamma point) */
    ct_lmi(a, &L);
    memcpy(c_H0, H0, sizeof(double) * T2N);
    c_H0[CAMT_CT_LEVEL] = (1.0 + CAMT_TIE_BREAK) * z_star[NV - 2];
    for (kind = (warm != NULL) ? 0 : 2; kind < 3; ++kind) {
        int cap = (kind == 0) ? CAMT_CT_WARM_NEWTON : CAMT_CT_MAX_NEWTON;
        for (i = 0; i < NV; ++i)
            z0[i] = (kind == 0) ? warm[i] : (kind == 2) ? z_star[i]
                    : CAMT_CT_BLEND * warm[i] + (1.0 - CAMT_CT_BLEND) * z_star[i];
        code = centre_kernel(&L, camt_ct_dense[a], c_H0, z0, cap, CAMT_CT_TOL,
                             (kind == 0) ? &warm_stops : (kind == 1) ? &blend_stops
                             : &no_stops, c_z, &it);
        s_cnt[CAMT_CNT_CENTRE_RUNS] += 1.0;
        *iters += it;
        if (code == 0 || code == 4 || code == 5) break;
    }
    if (code == 5) {
        /* MCU budget spent: the interrupted iterate is the next sample's warm start, so that a
         * centring spreads over samples as an interrupted minimum-gamma solve does (without
         * it, a start from the minimum-gamma point that needs more steps than the budget
         * fails at every sample) */
        memcpy(cs->prev, c_z, sizeof(c_z));
        cs->have_prev = 1;
        return 0;
    }
    if (code != 0 && code != 4) {
        cs->have_prev = 0;
        return 0;
    }
    memcpy(z, c_z, sizeof(c_z));
    memcpy(cs->prev, c_z, sizeof(c_z));
    cs->have_prev = 1;
    return 1;
}

void camt_solver_reset(void)
{
    int a;
    for (a = 0; a < CAMT_NA; ++a) {
        s_nkept[a] = 0;
        s_have_cert[a] = 0;
        s_ct[a].have_prev = 0;
    }
}

void camt_solver_keep_home(void)
{
    int a;
    for (a = 0; a < CAMT_NA; ++a) {
        s_ct[a].have_home = s_ct[a].have_prev;
        if (s_ct[a].have_prev) memcpy(s_ct[a].home, s_ct[a].prev, sizeof(s_ct[a].home));
    }
}

/* ===================================================================== data, verification */

void camt_vertex_images(const double *xs, const double *Fs_prev, double *v)
{
    double bu[CAMT_N], fx[CAMT_M];
    int l, i, j;
    for (i = 0; i < CAMT_M; ++i) {
        fx[i] = 0.0;
        for (j = 0; j < CAMT_N; ++j) fx[i] += Fs_prev[i * CAMT_N + j] * xs[j];
    }
    for (i = 0; i < CAMT_N; ++i) {
        bu[i] = 0.0;
        for (j = 0; j < CAMT_M; ++j) bu[i] += camt_Bb[i][j] * fx[j];
    }
    for (l = 0; l < CAMT_P; ++l)
        for (i = 0; i < CAMT_N; ++i) {
            double acc = 0.0;
            for (j = 0; j < CAMT_N; ++j) acc += camt_Ab[l][i][j] * xs[j];
            v[l * CAMT_N + i] = acc + bu[i];
        }
}

/* DataSlots.fill: the base F0 of rung a with the vertex images in place. */
void camt_h0(int a, const double *v, double *H0)
{
    int k;
    memcpy(H0, camt_ipm_H0[a], sizeof(double) * T2N);
    for (k = 0; k < CAMT_IPM_NSLOT; ++k) {
        H0[camt_ipm_rows[a][k]] = v[k];
        H0[camt_ipm_cols[a][k]] = v[k];
    }
}

/* Eigenvalues of the symmetric s x s matrix A (cyclic Jacobi), ascending in ev. */
static void jacobi_eigs(const double *A, int s, double *ev)
{
    double a[SS];
    int i, j, p, q, sweep;
    memcpy(a, A, sizeof(double) * (size_t)(s * s));
    for (sweep = 0; sweep < 60; ++sweep) {
        double off = 0.0, tot = 0.0;
        for (i = 0; i < s; ++i)
            for (j = 0; j < s; ++j) {
                tot += a[i * s + j] * a[i * s + j];
                if (i != j) off += a[i * s + j] * a[i * s + j];
            }
        if (off <= 1e-32 * tot || off == 0.0 || !isfinite(tot)) break;
        s_cnt[CAMT_CNT_JACOBI_SWEEPS] += 1.0;
        for (p = 0; p < s - 1; ++p)
            for (q = p + 1; q < s; ++q) {
                double apq = a[p * s + q], th, t, c, sn;
                if (apq == 0.0) continue;
                th = (a[q * s + q] - a[p * s + p]) / (2.0 * apq);
                t = (th >= 0.0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1.0));
                c = 1.0 / sqrt(t * t + 1.0);
                sn = t * c;
                for (i = 0; i < s; ++i) {
                    double aip = a[i * s + p], aiq = a[i * s + q];
                    a[i * s + p] = c * aip - sn * aiq;
                    a[i * s + q] = sn * aip + c * aiq;
                }
                for (i = 0; i < s; ++i) {
                    double api = a[p * s + i], aqi = a[q * s + i];
                    a[p * s + i] = c * api - sn * aqi;
                    a[q * s + i] = sn * api + c * aqi;
                }
                a[p * s + q] = 0.0;
                a[q * s + p] = 0.0;
            }
        s_flops += 4.0 * (double)s * s * (s - 1);
    }
    for (i = 0; i < s; ++i) ev[i] = a[i * s + i];
    for (i = 1; i < s; ++i) {
        double x = ev[i];
        j = i - 1;
        while (j >= 0 && ev[j] > x) { ev[j + 1] = ev[j]; --j; }
        ev[j + 1] = x;
    }
}

/* The smallest and largest eigenvalues of the symmetric part of A (s x s): Householder
 * tridiagonalisation and implicit QL without vectors (the route of LAPACK's eigvalsh: dsytrd,
 * dsterf); cyclic Jacobi if QL does not converge. */
static void eig_range(const double *A, int s, double *lo, double *hi)
{
    double a[SS], d[SMAX], e[SMAX], v[SMAX], p[SMAX];
    int i, j;
    for (i = 0; i < s; ++i) {
        a[i * s + i] = A[i * s + i];
        for (j = i + 1; j < s; ++j)
            a[i * s + j] = a[j * s + i] = 0.5 * (A[i * s + j] + A[j * s + i]);
    }
    tridiag(a, s, d, e, v, p, a, 0);
    if (!tql(d, e, s, NULL)) jacobi_eigs(A, s, d);
    *lo = *hi = d[0];
    for (i = 1; i < s; ++i) {
        if (d[i] < *lo) *lo = d[i];
        if (d[i] > *hi) *hi = d[i];
    }
}

/* Verifier.check: every block's lambda_min >= -verify_rel_tol max(1, max |lambda|), Q > 0,
 * z finite. 1 if accepted; *viol the largest relative violation. */
static int verify(int a, const double *H0, const double *z, double *viol);
int camt_verify(int a, const double *H0, const double *z, double *viol)
{
    double f0 = s_flops;
    int ok = verify(a, H0, z, viol);
    s_cnt[CAMT_CNT_VERIFY] += 1.0;
    s_cnt[CAMT_CNT_FLOPS_VERIFY] += s_flops - f0;
    return ok;
}

static int verify(int a, const double *H0, const double *z, double *viol)
{
    lmi_t L;
    double lo, hi, worst = 0.0, Q[CAMT_N * CAMT_N], G[SS];
    int b, i;
    *viol = INFINITY;
    for (i = 0; i < NV; ++i)
        if (!isfinite(z[i])) return 0;
    ipm_lmi(a, &L);
    for (b = 0; b < NB; ++b) {
        int s = L.bsz[b];
        double sc, rel;
        assemble_block(&L, H0, b, z, G);
        eig_range(G, s, &lo, &hi);
        sc = fmax(1.0, fmax(fabs(lo), fabs(hi)));
        rel = fmax(0.0, -lo) / sc;
        if (!(rel <= worst)) worst = rel;
    }
    *viol = worst;
    camt_unpack_Q(z, Q);
    eig_range(Q, CAMT_N, &lo, &hi);
    if (!(lo > 0.0)) return 0;
    return worst <= CAMT_VERIFY_REL_TOL;
}

void camt_unpack_Q(const double *z, double *Q)
{
    int i, j, k = 0;
    for (i = 0; i < CAMT_N; ++i)
        for (j = i; j < CAMT_N; ++j) {
            Q[i * CAMT_N + j] = z[k];
            Q[j * CAMT_N + i] = z[k];
            ++k;
        }
}

/* Fs = Y Q^-1 (scaled) through the Cholesky factor of Q; 0 if Q is not PD. */
int camt_gain(const double *z, double *Fs)
{
    double Q[CAMT_N * CAMT_N], LQ[CAMT_N * CAMT_N], y[CAMT_N];
    int r, j, k = CAMT_N * (CAMT_N + 1) / 2;
    camt_unpack_Q(z, Q);
    if (!chol(Q, LQ, CAMT_N)) return 0;
    for (r = 0; r < CAMT_M; ++r) {
        for (j = 0; j < CAMT_N; ++j) y[j] = z[k + r * CAMT_N + j];
        cholsolve(LQ, y, CAMT_N);
        for (j = 0; j < CAMT_N; ++j) Fs[r * CAMT_N + j] = y[j];
    }
    return 1;
}

/* xs^T Q^-1 xs (gain hold), +inf if Q is not PD. */
double camt_ellipsoid(const double *z, const double *xs)
{
    double Q[CAMT_N * CAMT_N], LQ[CAMT_N * CAMT_N], y[CAMT_N], acc = 0.0;
    int j;
    camt_unpack_Q(z, Q);
    if (!chol(Q, LQ, CAMT_N)) return INFINITY;
    for (j = 0; j < CAMT_N; ++j) y[j] = xs[j];
    cholsolve(LQ, y, CAMT_N);
    for (j = 0; j < CAMT_N; ++j) acc += xs[j] * y[j];
    return acc;
}
