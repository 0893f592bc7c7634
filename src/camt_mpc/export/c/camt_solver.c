/*
 * camt_solver.c -- the online problem of camt-mpc (Theorem 1 + (50), scaled) solved by a
 * tailored primal barrier interior-point method, the tie-break (analytic centre of the
 * near-optimal set) and the a posteriori verification of the applied point.
 *
 * The problem data are the LMI form G_b(z) = F0_b + sum_i z_i F_bi of every block b (exported
 * from camt_mpc.online.problem.OnlineProblem.lmi_form, one set per alpha of the retry ladder),
 * with the (17) rows v_l = (Ab_l + Bb F(k-1)) x(k) added per sample. All memory is static.
 *
 *   phase I    min s  s.t. G_b(z) + s I > 0      (only when the start is not strictly feasible)
 *   phase II   min gamma  s.t. G_b(z) > 0         barrier t gamma - sum_b log det G_b(z)
 *   centre     min -sum_b log det G_b(z) - log((1 + delta) gamma* - gamma)
 *
 * Each is a sequence of Newton steps with a backtracking line search that keeps every block
 * positive definite (Cholesky). The centre is unique (the barrier is strictly convex), so it
 * is converged to rounding and does not depend on the iterate path.
 */
#include <math.h>
#include <string.h>
#include "camt_solver.h"

#define NVX (CAMT_NV + 1)       /* decision variables + the phase-I variable s */
#define IG (CAMT_NV - 2)        /* index of gamma in z */
#define IB (CAMT_NV - 1)        /* index of beta in z */
#define IS CAMT_NV              /* index of the phase-I variable */
#define MAX_PATH 64
#ifndef CAMT_MAX_NEWTON
#define CAMT_MAX_NEWTON 300   /* Newton steps of one centring (a bound, rarely near) */
#endif

static double s_G[CAMT_GLEN];           /* assembled blocks */
static double s_L[CAMT_GLEN];           /* Cholesky factors */
static double s_W[CAMT_GLEN];           /* inverses */
static double s_Mc[CAMT_NCOL_MAX * CAMT_SMAX]; /* columns of W_b F_bi */
static double s_H[NVX * NVX];
static double s_HL[NVX * NVX];
static double s_g[NVX];
static double s_dz[NVX];
static double s_zt[NVX];
static double s_path[MAX_PATH][NVX];    /* central-path points of phase II */
static double s_path_gap[MAX_PATH];
static double s_flops;

double camt_solver_flops(void) { return s_flops; }
void camt_solver_reset_flops(void) { s_flops = 0.0; }

/* ------------------------------------------------------------------ dense kernels */

/* Lower Cholesky factor of the s x s matrix A (row-major) into L; 0 if not positive definite.
 * *logdet (optional) receives log det A. */
static int chol(const double *A, double *L, int s, double *logdet)
{
    int i, j, k;
    double ld = 0.0;
    for (i = 0; i < s; ++i) {
        for (j = 0; j <= i; ++j) {
            double acc = A[i * s + j];
            for (k = 0; k < j; ++k) acc -= L[i * s + k] * L[j * s + k];
            if (i == j) {
                if (!(acc > 0.0) || !isfinite(acc)) return 0;
                L[i * s + i] = sqrt(acc);
                ld += log(L[i * s + i]);
            } else {
                L[i * s + j] = acc / L[j * s + j];
            }
        }
        for (j = i + 1; j < s; ++j) L[i * s + j] = 0.0;
    }
    s_flops += (double)s * s * s / 3.0;
    if (logdet) *logdet = 2.0 * ld;
    return 1;
}

/* Solve L L^T x = b in place (b of length s). */
static void cholsolve(const double *L, double *b, int s)
{
    int i, k;
    for (i = 0; i < s; ++i) {
        double acc = b[i];
        for (k = 0; k < i; ++k) acc -= L[i * s + k] * b[k];
        b[i] = acc / L[i * s + i];
    }
    for (i = s - 1; i >= 0; --i) {
        double acc = b[i];
        for (k = i + 1; k < s; ++k) acc -= L[k * s + i] * b[k];
        b[i] = acc / L[i * s + i];
    }
    s_flops += 2.0 * s * s;
}

/* W = (L L^T)^-1 (symmetric, full storage). */
static void cholinv(const double *L, double *W, int s)
{
    int i, j, k;
    double col[CAMT_SMAX];
    for (j = 0; j < s; ++j) {
        for (i = 0; i < s; ++i) col[i] = (i == j) ? 1.0 : 0.0;
        /* forward: only rows >= j are nonzero */
        for (i = j; i < s; ++i) {
            double acc = col[i];
            for (k = j; k < i; ++k) acc -= L[i * s + k] * col[k];
            col[i] = acc / L[i * s + i];
        }
        for (i = s - 1; i >= j; --i) {
            double acc = col[i];
            for (k = i + 1; k < s; ++k) acc -= L[k * s + i] * col[k];
            col[i] = acc / L[i * s + i];
        }
        for (i = j; i < s; ++i) {
            W[i * s + j] = col[i];
            W[j * s + i] = col[i];
        }
    }
    s_flops += 2.0 * (double)s * s * s / 3.0;
}

/* Eigenvalues of the symmetric s x s matrix A (cyclic Jacobi), ascending in ev. */
static void jacobi_eigs(const double *A, int s, double *ev)
{
    double a[CAMT_SMAX * CAMT_SMAX];
    int i, j, p, q, sweep;
    memcpy(a, A, sizeof(double) * (size_t)(s * s));
    for (sweep = 0; sweep < 60; ++sweep) {
        double off = 0.0, tot = 0.0;
        for (i = 0; i < s; ++i)
            for (j = 0; j < s; ++j) {
                tot += a[i * s + j] * a[i * s + j];
                if (i != j) off += a[i * s + j] * a[i * s + j];
            }
        if (off <= 1e-32 * tot || off == 0.0) break;
        for (p = 0; p < s - 1; ++p)
            for (q = p + 1; q < s; ++q) {
                double apq = a[p * s + q], th, t, c, sn;
                if (apq == 0.0) continue;
                th = (a[q * s + q] - a[p * s + p]) / (2.0 * apq);
                t = (th >= 0.0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1.0));
                c = 1.0 / sqrt(t * t + 1.0);
                sn = t * c;
                for (i = 0; i < s; ++i) {       /* columns p, q */
                    double aip = a[i * s + p], aiq = a[i * s + q];
                    a[i * s + p] = c * aip - sn * aiq;
                    a[i * s + q] = sn * aip + c * aiq;
                }
                for (i = 0; i < s; ++i) {       /* rows p, q */
                    double api = a[p * s + i], aqi = a[q * s + i];
                    a[p * s + i] = c * api - sn * aqi;
                    a[q * s + i] = sn * api + c * aqi;
                }
                a[p * s + q] = 0.0;
                a[q * s + p] = 0.0;
            }
        s_flops += 8.0 * (double)s * s * (s - 1) / 2.0;
    }
    for (i = 0; i < s; ++i) ev[i] = a[i * s + i];
    for (i = 1; i < s; ++i) {                   /* insertion sort */
        double x = ev[i];
        j = i - 1;
        while (j >= 0 && ev[j] > x) { ev[j + 1] = ev[j]; --j; }
        ev[j + 1] = x;
    }
}

/* ------------------------------------------------------------------ problem data */

/* v_l = (Ab_l + Bb F(k-1)) x(k), scaled, into v (P x N). */
void camt_vertex_images(const double *xs, const double *Fs_prev, double *v)
{
    double bu[CAMT_N];
    double fx[CAMT_M];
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
            double acc = bu[i];
            for (j = 0; j < CAMT_N; ++j) acc += camt_Ab[l][i][j] * xs[j];
            v[l * CAMT_N + i] = acc;
        }
}

/* G_b(z) of every block into G (variables 0 .. nv-1 of z). */
static void assemble(int a, const double *v, const double *z, int nv, double *G)
{
    int b, i, k, e, l, j;
    memcpy(G, camt_F0[a], sizeof(double) * CAMT_GLEN);
    for (l = 0; l < CAMT_P; ++l) {
        int bb = camt_v_block[l], s = camt_bsize[bb], o = camt_boff[bb];
        for (j = 0; j < CAMT_N; ++j) {
            G[o + 0 * s + (CAMT_V_COL + j)] += v[l * CAMT_N + j];
            G[o + (CAMT_V_COL + j) * s + 0] += v[l * CAMT_N + j];
        }
    }
    for (b = 0; b < CAMT_NB; ++b) {
        int s = camt_bsize[b], o = camt_boff[b];
        for (i = 0; i < nv; ++i) {
            double zi = z[i];
            int kb = camt_col_ptr[a][b * NVX + i], ke = camt_col_ptr[a][b * NVX + i + 1];
            if (zi == 0.0) continue;
            for (k = kb; k < ke; ++k) {
                int c = camt_col_idx[a][k];
                for (e = camt_ent_ptr[a][k]; e < camt_ent_ptr[a][k + 1]; ++e)
                    G[o + camt_ent_row[a][e] * s + c] += zi * camt_ent_val[a][e];
            }
        }
        (void)s;
    }
    s_flops += 2.0 * CAMT_NENT_MAX;
}

/* The barrier part phi(z) = - sum log det G_b - log(level - gamma) (level > 0) of the Newton
 * objective t z[obj] + phi(z), with the phase-I shift when nv = NVX. Returns 0 outside the
 * domain. (The linear term is added by the caller as a difference, free of rounding.) */
static int barrier_value(int a, const double *v, const double *z, int nv, double level,
                         double *f)
{
    int b;
    double acc = 0.0, ld;
    assemble(a, v, z, nv, s_G);
    for (b = 0; b < CAMT_NB; ++b) {
        if (!chol(s_G + camt_boff[b], s_L + camt_boff[b], camt_bsize[b], &ld)) return 0;
        acc -= ld;
    }
    if (level > 0.0) {
        if (!(level - z[IG] > 0.0)) return 0;
        acc -= log(level - z[IG]);
    }
    if (!isfinite(acc)) return 0;
    *f = acc;
    return 1;
}

/* Gradient and Hessian of the barrier at z (after barrier_value at the same z, which leaves
 * the Cholesky factors in s_L). */
static void newton_system(int a, const double *z, int nv, double t, int obj, double level)
{
    int b, i, j, k, kk, e;
    memset(s_H, 0, sizeof(s_H));
    memset(s_g, 0, sizeof(s_g));
    for (b = 0; b < CAMT_NB; ++b) {
        int s = camt_bsize[b], o = camt_boff[b];
        const double *W = s_W + o;
        cholinv(s_L + o, s_W + o, s);
        /* columns of M_i = W F_bi (only the columns where F_bi has entries) */
        for (i = 0; i < nv; ++i) {
            for (k = camt_col_ptr[a][b * NVX + i]; k < camt_col_ptr[a][b * NVX + i + 1]; ++k) {
                double *mc = s_Mc + (size_t)k * CAMT_SMAX;
                int x;
                for (x = 0; x < s; ++x) mc[x] = 0.0;
                for (e = camt_ent_ptr[a][k]; e < camt_ent_ptr[a][k + 1]; ++e) {
                    int r = camt_ent_row[a][e];
                    double f = camt_ent_val[a][e];
                    for (x = 0; x < s; ++x) mc[x] += f * W[x * s + r];
                }
                s_flops += 2.0 * s * (camt_ent_ptr[a][k + 1] - camt_ent_ptr[a][k]);
                s_g[i] -= mc[camt_col_idx[a][k]];
            }
        }
        /* H_ij += tr(M_i M_j) = sum_{c in C_i} sum_{c' in C_j} M_i[c', c] M_j[c, c'] */
        for (i = 0; i < nv; ++i)
            for (j = i; j < nv; ++j) {
                double acc = 0.0;
                int ki0 = camt_col_ptr[a][b * NVX + i], ki1 = camt_col_ptr[a][b * NVX + i + 1];
                int kj0 = camt_col_ptr[a][b * NVX + j], kj1 = camt_col_ptr[a][b * NVX + j + 1];
                if (ki0 == ki1 || kj0 == kj1) continue;
                for (k = ki0; k < ki1; ++k) {
                    const double *mi = s_Mc + (size_t)k * CAMT_SMAX;
                    int c = camt_col_idx[a][k];
                    for (kk = kj0; kk < kj1; ++kk)
                        acc += mi[camt_col_idx[a][kk]] * s_Mc[(size_t)kk * CAMT_SMAX + c];
                }
                s_flops += 2.0 * (ki1 - ki0) * (kj1 - kj0);
                s_H[i * NVX + j] += acc;
            }
    }
    if (level > 0.0) {
        double r = 1.0 / (level - z[IG]);
        s_g[IG] += r;
        s_H[IG * NVX + IG] += r * r;
    }
    if (obj >= 0) s_g[obj] += t;
    for (i = 0; i < nv; ++i)
        for (j = 0; j < i; ++j) s_H[i * NVX + j] = s_H[j * NVX + i];
}

/* dz = -H^-1 g (dimension nv); returns lambda^2 = -g^T dz, or -1 if H is not PD. */
static double newton_step(int nv)
{
    int i, j;
    double lam2 = 0.0;
    double Hc[NVX * NVX];
    for (i = 0; i < nv; ++i)
        for (j = 0; j < nv; ++j) Hc[i * nv + j] = s_H[i * NVX + j];
    if (!chol(Hc, s_HL, nv, NULL)) return -1.0;
    for (i = 0; i < nv; ++i) s_dz[i] = -s_g[i];
    cholsolve(s_HL, s_dz, nv);
    for (i = 0; i < nv; ++i) lam2 -= s_g[i] * s_dz[i];
    return lam2;
}

/* Minimise the barrier by Newton's method from z (in place, must be in the domain).
 * stop_below: in phase I, stop as soon as z[IS] < 0 after a step. Returns 1 when converged
 * (lambda^2 <= tol2), 2 when stopped by stop_below, 0 on failure. */
static int centre_newton(int a, const double *v, double *z, int nv, double t, int obj,
                         double level, double tol2, int max_it, int stop_below, int *iters)
{
    double f, fn, lam2_prev = INFINITY;
    int it;
    if (!barrier_value(a, v, z, nv, level, &f)) return 0;
    for (it = 0; it < max_it; ++it) {
        double lam2, step = 1.0;
        int ls, ok = 0, i;
        newton_system(a, z, nv, t, obj, level);
        lam2 = newton_step(nv);
        ++*iters;
        if (!(lam2 >= 0.0) || !isfinite(lam2)) return 0;
        if (lam2 <= tol2) return 1;
        /* the rounding floor of grad (t c + grad phi cancel at large t): lambda^2 small and no
         * longer decreasing quadratically */
        if (lam2 < 1e-6 && lam2 > 0.25 * lam2_prev) return 1;
        lam2_prev = lam2;
        for (ls = 0; ls < 60; ++ls) {
            for (i = 0; i < nv; ++i) s_zt[i] = z[i] + step * s_dz[i];
            for (i = nv; i < NVX; ++i) s_zt[i] = 0.0;
            if (barrier_value(a, v, s_zt, nv, level, &fn)) {
                /* the decrease, its linear part as a difference (no rounding of t z);
                 * in the quadratic region (lambda^2 < 0.05) the full step is taken */
                double dec = (fn - f) + (obj >= 0 ? t * step * s_dz[obj] : 0.0);
                if (lam2 < 0.05 || dec <= -0.01 * step * lam2) { ok = 1; break; }
            }
            step *= 0.5;
        }
        if (!ok) return 0;
        memcpy(z, s_zt, sizeof(double) * (size_t)nv);
        f = fn;
        if (stop_below && z[IS] < 0.0) return 2;
    }
    return 0;
}

static double total_nu(void)
{
    int b;
    double nu = 0.0;
    for (b = 0; b < CAMT_NB; ++b) nu += camt_bsize[b];
    return nu;
}

/* Whether every block of G(z) is positive definite (z without the phase-I variable). */
static int strictly_feasible(int a, const double *v, const double *z)
{
    double f;
    return barrier_value(a, v, z, CAMT_NV, 0.0, &f);
}

/* Phase I from z: a strictly feasible point (z in place). Returns 1 or 0 (infeasible/fail).
 * gamma alone makes the (16) blocks arbitrarily positive definite, so phase I bounds it:
 * gamma < PHASE1_GAMMA_MAX max(1, |gamma(z)|) (a barrier term). */
#define PHASE1_GAMMA_MAX 1e6
static int phase_one(int a, const double *v, double *z, int *iters)
{
    double zz[NVX], shift = 0.0, t = 1.0, nu = total_nu() + 1.0;
    double gmax = PHASE1_GAMMA_MAX * fmax(1.0, fabs(z[IG]));
    int b, i, j, r, outer;
    assemble(a, v, z, CAMT_NV, s_G);
    for (b = 0; b < CAMT_NB; ++b) {              /* Gershgorin bound of -lambda_min */
        int s = camt_bsize[b], o = camt_boff[b];
        for (i = 0; i < s; ++i) {
            double rad = -s_G[o + i * s + i];
            for (j = 0; j < s; ++j)
                if (j != i) rad += fabs(s_G[o + i * s + j]);
            if (rad > shift) shift = rad;
        }
    }
    for (i = 0; i < CAMT_NV; ++i) zz[i] = z[i];
    if (!(zz[IG] < gmax)) zz[IG] = 0.5 * gmax;
    zz[IS] = shift + 1.0;
    for (outer = 0; outer < 40; ++outer) {
        r = centre_newton(a, v, zz, NVX, t, IS, gmax, 1e-6, CAMT_MAX_NEWTON, 1, iters);
        if (r == 0) return 0;
        if (zz[IS] < 0.0) break;
        if (nu / t < 1e-9) return 0;             /* min s >= 0 to 1e-9: infeasible */
        t *= 10.0;
    }
    if (!(zz[IS] < 0.0)) return 0;
    for (i = 0; i < CAMT_NV; ++i) z[i] = zz[i];
    return strictly_feasible(a, v, z);
}

/* Phase II: minimum gamma from a strictly feasible z (in place). gamma* into *gstar.
 * The central-path points are kept in s_path for the centre's start. */
static int min_gamma(int a, const double *v, double *z, double *gstar, int *npath, int *iters)
{
    double nu = total_nu(), t, f, cHc, cHg;
    int outer, i, r;
    double tmp[NVX];
    *npath = 0;
    /* t0 = argmin_t || t c + grad phi ||_{H^-1} (Boyd & Vandenberghe 11.3.1) */
    if (!barrier_value(a, v, z, CAMT_NV, 0.0, &f)) return 0;
    newton_system(a, z, CAMT_NV, 0.0, -1, 0.0);
    {
        double Hc[NVX * NVX];
        int j;
        for (i = 0; i < CAMT_NV; ++i)
            for (j = 0; j < CAMT_NV; ++j) Hc[i * CAMT_NV + j] = s_H[i * NVX + j];
        if (!chol(Hc, s_HL, CAMT_NV, NULL)) return 0;
    }
    for (i = 0; i < CAMT_NV; ++i) tmp[i] = (i == IG) ? 1.0 : 0.0;
    cholsolve(s_HL, tmp, CAMT_NV);
    cHc = tmp[IG];
    cHg = 0.0;
    for (i = 0; i < CAMT_NV; ++i) cHg += tmp[i] * s_g[i];
    t = (cHc > 0.0) ? -cHg / cHc : 0.0;
    if (!(t > 0.0) || !isfinite(t)) t = nu / fmax(fabs(z[IG]), 1e-6);
    if (t < 1e-3 * nu / fmax(fabs(z[IG]), 1e-6)) t = 1e-3 * nu / fmax(fabs(z[IG]), 1e-6);
    for (outer = 0; outer < 60; ++outer) {
        {
            int last = nu / t <= CAMT_GAMMA_REL_TOL * fmax(fabs(z[IG]), 1e-12);
            r = centre_newton(a, v, z, CAMT_NV, t, IG, 0.0, last ? 1e-10 : CAMT_PATH_TOL2,
                              CAMT_MAX_NEWTON, 0, iters);
        }
        if (r != 1) return 0;
        if (*npath < MAX_PATH) {
            memcpy(s_path[*npath], z, sizeof(double) * CAMT_NV);
            s_path_gap[*npath] = nu / t;
            ++*npath;
        }
        if (nu / t <= CAMT_GAMMA_REL_TOL * fmax(fabs(z[IG]), 1e-12)) {
            *gstar = z[IG];
            return 1;
        }
        t *= CAMT_BARRIER_MU;
    }
    return 0;
}

/* ------------------------------------------------------------------ verification */

/* The verdict of camt_mpc.online.verify.Verifier: finite z, Q positive definite, every block's
 * minimum eigenvalue >= -tol max(1, max |eig|). *viol = the largest relative violation. */
int camt_verify(int a, const double *v, const double *z, double *viol)
{
    int b, i;
    double ev[CAMT_SMAX], worst = 0.0;
    double Q[CAMT_N * CAMT_N], LQ[CAMT_N * CAMT_N];
    *viol = INFINITY;
    for (i = 0; i < CAMT_NV; ++i)
        if (!isfinite(z[i])) return 0;
    assemble(a, v, z, CAMT_NV, s_G);
    for (b = 0; b < CAMT_NB; ++b) {
        int s = camt_bsize[b], o = camt_boff[b];
        double sc, rel;
        jacobi_eigs(s_G + o, s, ev);
        sc = fmax(1.0, fmax(fabs(ev[0]), fabs(ev[s - 1])));
        rel = fmax(0.0, -ev[0]) / sc;
        if (rel > worst) worst = rel;
    }
    *viol = worst;
    camt_unpack_Q(z, Q);
    jacobi_eigs(Q, CAMT_N, ev);
    if (!(ev[0] > 0.0)) return 0;
    if (!chol(Q, LQ, CAMT_N, NULL)) return 0;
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
    if (!chol(Q, LQ, CAMT_N, NULL)) return 0;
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
    if (!chol(Q, LQ, CAMT_N, NULL)) return INFINITY;
    for (j = 0; j < CAMT_N; ++j) y[j] = xs[j];
    cholsolve(LQ, y, CAMT_N);
    for (j = 0; j < CAMT_N; ++j) acc += xs[j] * y[j];
    return acc;
}

/* ------------------------------------------------------------------ one attempt */

/* Solve attempt a for data v from the start zs (any finite point; typically the previous
 * centre). On success z_min (minimum-gamma point), z_c (the centre, if centred) are written.
 * Returns a camt_solve_status_t. */
int camt_solve(int a, const double *v, const double *zs, double *z_min, double *z_c,
               double *gstar, camt_solve_stats_t *st)
{
    double z[NVX], level, f;
    int npath = 0, i, r, best;
    memset(st, 0, sizeof(*st));
    for (i = 0; i < NVX; ++i) z[i] = (i < CAMT_NV) ? zs[i] : 0.0;
    if (!strictly_feasible(a, v, z)) {
        int ok = phase_one(a, v, z, &st->newton_phase1);
        st->newton_min += st->newton_phase1;
        if (!ok) return CAMT_SOLVE_INFEASIBLE;
    }
    if (!min_gamma(a, v, z, gstar, &npath, &st->newton_min)) return CAMT_SOLVE_FAILED;
    memcpy(z_min, z, sizeof(double) * CAMT_NV);
    if (CAMT_TIE_BREAK <= 0.0) return CAMT_SOLVE_MIN_ONLY;
    level = (1.0 + CAMT_TIE_BREAK) * *gstar;
    /* start of the centre: the previous centre if it is inside the new set, else the
     * central-path point whose gap is closest below half the tie-break width */
    for (i = 0; i < NVX; ++i) z[i] = (i < CAMT_NV) ? zs[i] : 0.0;
    if (!barrier_value(a, v, z, CAMT_NV, level, &f)) {
        best = -1;
        for (i = 0; i < npath; ++i)
            if (s_path[i][IG] < level && s_path_gap[i] <= 0.5 * CAMT_TIE_BREAK * *gstar) {
                best = i;
                break;
            }
        if (best < 0) best = npath - 1;
        memcpy(z, s_path[best], sizeof(double) * CAMT_NV);
    }
    r = centre_newton(a, v, z, CAMT_NV, 0.0, -1, level, CAMT_CENTRE_TOL2, 200, 0,
                      &st->newton_centre);
    if (r != 1) return CAMT_SOLVE_CENTRE_FAILED;
    memcpy(z_c, z, sizeof(double) * CAMT_NV);
    return CAMT_SOLVE_OK;
}
