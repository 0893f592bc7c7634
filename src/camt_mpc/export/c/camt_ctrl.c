/*
 * camt_ctrl.c -- the controller around the solver: the one-step law (14) with saturation, the
 * retry ladder (alpha, alpha/2, ...), the tie-break's acceptance rule, the a posteriori
 * verification of the applied point, the fallback to the last verified gain, the optional
 * gain hold; and the ECU step: reference (steady state (5)), LPV observer (28) integrated by
 * RK4 with the hybrid loop's step, bad-input handling. Mirrors
 * camt_mpc.control.mpc.LPVMPCController and camt_mpc.sim.engine.
 */
#include <math.h>
#include <string.h>
#include "camt_mpc.h"
#include "camt_solver.h"

static double g_F[CAMT_M * CAMT_N];     /* F(k-1), physical */
static double g_F0[CAMT_M * CAMT_N];    /* F(-1) */
static double g_last_centre[CAMT_NV];   /* last applied centre (the tie-break's hint) */
static int g_have_last_centre;
static double g_zhold[CAMT_NV];         /* applied point of the last solve (gain hold) */
static int g_have_hold;
static long g_k;
static int g_init;

/* ECU state */
static double g_xhat[CAMT_N];
static double g_u_hold[CAMT_M];
static double g_ref_w, g_ref_a, g_y_prev;
static int g_have_ref, g_have_y, g_ecu_k;
static double g_ss_z[3], g_ss_Tm;

static void info_clear(camt_info_t *info)
{
    memset(info, 0, sizeof(*info));
    info->gamma_min = NAN;
    info->gamma = NAN;
    info->beta = NAN;
    info->max_violation = NAN;
}

/* The ladder of attempts on scaled data (xs, Fs_prev); F (physical) updated on success.
 * LPVMPCController._solve and _applied_point: minimum gamma (the rung's warm-started IPM), the
 * tie-break's centre if it converges, verifies and lies below the level, else the verified
 * minimum-gamma point; an unverified point goes to the next rung; a spent iteration budget
 * (the MCU option, as the Python time budget) keeps F(k-1) without a retry. */
static int solve_ladder(const double *xs, const double *Fs_prev, camt_info_t *info)
{
    double v[CAMT_P * CAMT_N], H0[CAMT_IPM_T2N], zmin[CAMT_NV], zc[CAMT_NV];
    double Fs[CAMT_M * CAMT_N], viol;
    int a, i, j;
    camt_vertex_images(xs, Fs_prev, v);
    camt_solver_new_sample();
    for (a = 0; a < CAMT_NA; ++a) {
        const double *zap = NULL;
        int tb_failed = 0, code, its = 0;
        camt_h0(a, v, H0);
        code = camt_ipm_solve(a, H0, zmin, &its);
        info->newton_min += its;
        info->ipm_last = its;
        info->attempts = a + 1;
        if (code == CAMT_IPM_BUDGET || code == CAMT_IPM_TIME_LIMIT) break;
        if (code != CAMT_IPM_OPTIMAL && code != CAMT_IPM_OPTIMAL_INACCURATE) continue;
        if (CAMT_TIE_BREAK > 0.0) {
            if (camt_centre_solve(a, H0, zmin, g_have_last_centre ? g_last_centre : NULL, zc,
                                  &info->newton_centre)) {
                double level = (1.0 + CAMT_TIE_BREAK) * zmin[CAMT_NV - 2];
                if (camt_verify(a, H0, zc, &viol) && zc[CAMT_NV - 2] <= level * (1.0 + 1e-9)) {
                    memcpy(g_last_centre, zc, sizeof(g_last_centre));
                    g_have_last_centre = 1;
                    zap = zc;
                }
            }
            if (zap == NULL) tb_failed = 1;
        }
        if (zap == NULL) {
            if (!camt_verify(a, H0, zmin, &viol)) continue;
            zap = zmin;
        }
        if (!camt_gain(zap, Fs)) continue;
        for (i = 0; i < CAMT_M * CAMT_N; ++i)
            if (!isfinite(Fs[i] * camt_U[i / CAMT_N] / camt_S[i % CAMT_N])) break;
        if (i < CAMT_M * CAMT_N) continue;
        for (i = 0; i < CAMT_M; ++i)
            for (j = 0; j < CAMT_N; ++j)
                g_F[i * CAMT_N + j] = Fs[i * CAMT_N + j] * camt_U[i] / camt_S[j];
        if (CAMT_GAIN_HOLD) {
            memcpy(g_zhold, zap, sizeof(g_zhold));
            g_have_hold = 1;
        }
        info->branch = CAMT_BRANCH_SOLVED;
        info->gamma_min = zmin[CAMT_NV - 2] / camt_cost_scale;
        info->gamma = zap[CAMT_NV - 2] / camt_cost_scale;
        info->beta = zap[CAMT_NV - 1];
        info->max_violation = viol;
        return (a > 0 ? CAMT_RETRIED : 0) | (tb_failed ? CAMT_TIE_BREAK_FAILED : 0);
    }
    info->branch = CAMT_BRANCH_FALLBACK;
    return CAMT_FALLBACK;
}

void camt_set_budget(int ipm_iterations, int centre_iterations)
{
    camt_solver_set_budget(ipm_iterations, centre_iterations);
}

void camt_reset(void)
{
    memcpy(g_F, g_F0, sizeof(g_F));
    camt_solver_reset();
    g_have_last_centre = 0;
    g_have_hold = 0;
    g_k = 0;
    memcpy(g_xhat, camt_xhat0, sizeof(g_xhat));
    memset(g_u_hold, 0, sizeof(g_u_hold));
    g_have_ref = 0;
    g_have_y = 0;
    g_ecu_k = 0;
}

int camt_init(void)
{
    double xs[CAMT_N], Fs0[CAMT_M * CAMT_N];
    camt_info_t info;
    int i, r;
    memset(g_F0, 0, sizeof(g_F0));
    camt_reset();
    camt_solver_keep_home();                /* no home yet */
    for (i = 0; i < CAMT_N; ++i) xs[i] = 1.0;
    memset(Fs0, 0, sizeof(Fs0));
    info_clear(&info);
    r = solve_ladder(xs, Fs0, &info);
    if (info.branch == CAMT_BRANCH_SOLVED) memcpy(g_F0, g_F, sizeof(g_F0));
    camt_solver_keep_home();                /* its centres: the warm starts after a reset */
    g_init = 1;
    camt_reset();
    return (info.branch == CAMT_BRANCH_SOLVED) ? CAMT_OK : (r | CAMT_FALLBACK);
}

int camt_mpc_step(const double *xhat, double *u, camt_info_t *info)
{
    camt_info_t local;
    double xs[CAMT_N], Fs_prev[CAMT_M * CAMT_N];
    int i, j, status = CAMT_OK, allzero = 1, finite = 1;
    if (info == NULL) info = &local;
    info_clear(info);
    camt_solver_reset_flops();
    for (i = 0; i < CAMT_M; ++i) u[i] = 0.0;
    if (!g_init) {
        info->branch = CAMT_BRANCH_NAN_GUARD;
        return CAMT_NOT_INITIALISED;
    }
    if (xhat == NULL) finite = 0;
    for (i = 0; finite && i < CAMT_N; ++i) {
        if (!isfinite(xhat[i])) finite = 0;
        if (xhat[i] != 0.0) allzero = 0;
    }
    for (i = 0; finite && i < CAMT_M; ++i) {
        double acc = 0.0;
        for (j = 0; j < CAMT_N; ++j) acc += g_F[i * CAMT_N + j] * xhat[j];
        if (!isfinite(acc)) finite = 0;
        if (i == 0) info->u_unsat = acc;
        u[i] = fmin(fmax(acc, -camt_u_max[i]), camt_u_max[i]);
    }
    if (!finite) {                         /* the Python NAN_GUARD: u = 0, F kept */
        for (i = 0; i < CAMT_M; ++i) u[i] = 0.0;
        info->branch = CAMT_BRANCH_NAN_GUARD;
        info->u_unsat = NAN;
        memcpy(info->F, g_F, sizeof(info->F));
        ++g_k;
        return CAMT_BAD_MEASUREMENT;
    }
    if (g_k == 0 && allzero) {
        info->branch = CAMT_BRANCH_INITIAL;
        status = CAMT_INITIAL;
    } else {
        for (j = 0; j < CAMT_N; ++j) xs[j] = xhat[j] / camt_S[j];
        for (i = 0; i < CAMT_M; ++i)
            for (j = 0; j < CAMT_N; ++j)
                Fs_prev[i * CAMT_N + j] = g_F[i * CAMT_N + j] * camt_S[j] / camt_U[i];
        if (CAMT_GAIN_HOLD && g_have_hold && camt_ellipsoid(g_zhold, xs) <= 1.0) {
            info->branch = CAMT_BRANCH_HELD;
            status = CAMT_HELD;
        } else {
            status = solve_ladder(xs, Fs_prev, info);
        }
    }
    memcpy(info->F, g_F, sizeof(info->F));
    info->flops = camt_solver_flops();
    ++g_k;
    return status;
}

/* One recorded problem (scaled data, as in LPVMPCController.problem_log): the ladder with the
 * warm start of the previous call; the scaled gain into Fs (F(k-1) is not used). For
 * benchmarks and the open-loop comparison with the Python solver. */
int camt_solve_problem(const double *xs, const double *Fs_prev, double *Fs, camt_info_t *info)
{
    camt_info_t local;
    int st, i, j;
    if (info == NULL) info = &local;
    info_clear(info);
    camt_solver_reset_flops();
    st = solve_ladder(xs, Fs_prev, info);
    for (i = 0; i < CAMT_M; ++i)
        for (j = 0; j < CAMT_N; ++j)
            Fs[i * CAMT_N + j] = g_F[i * CAMT_N + j] * camt_S[j] / camt_U[i];
    memcpy(info->F, g_F, sizeof(info->F));
    info->flops = camt_solver_flops();
    return st;
}

/* ------------------------------------------------------------------ ECU step */

/* Steady state (5) of the reference (omega_w*, d omega_w* / dt) with the nominal road:
 * z* = (omega_m*, omega_w*, phi*) and T_m*. */
static void steady_state(double w, double acc)
{
    double drag = camt_ss_k_a * w * fabs(w), inertial = camt_ss_J_v * acc;
    g_ss_z[0] = camt_ss_i * w;
    g_ss_z[1] = w;
    g_ss_z[2] = (drag + inertial + camt_ss_w) / camt_ss_k_f;
    g_ss_Tm = camt_ss_c_m * camt_ss_i * w + (drag + inertial) / camt_ss_i
              + camt_ss_w / camt_ss_i + camt_ss_J_mg * camt_ss_i * acc;
}

/* Observer right-hand side (28) (camt_mpc.control.observer.observer_rhs). */
static void observer_rhs(const double *xh, const double *u, double y, double w_ref,
                         double *out)
{
    double th = camt_obs_ka_nom * (2.0 * w_ref + y), s;
    int i, j, r;
    th = fmin(fmax(th, camt_obs_theta_lo), camt_obs_theta_hi);
    s = (th - camt_obs_theta_lo) / (camt_obs_theta_hi - camt_obs_theta_lo);
    for (i = 0; i < CAMT_N; ++i) {
        double acc = 0.0;
        for (j = 0; j < CAMT_N; ++j) acc += (camt_obs_A0[i][j] + th * camt_obs_Ath[i][j]) * xh[j];
        for (j = 0; j < CAMT_M; ++j) acc += camt_obs_B[i][j] * u[j];
        for (r = 0; r < CAMT_NY; ++r) {
            double innov = y;
            for (j = 0; j < CAMT_N; ++j) innov -= camt_obs_C[r][j] * xh[j];
            acc += ((1.0 - s) * camt_obs_L[0][i][r] + s * camt_obs_L[1][i][r]) * innov;
        }
        out[i] = acc;
    }
}

/* RK4 over nsub steps of CAMT_DT_S with u held and the measurement y interpolated linearly
 * from y0 (start) to y1 (end of the interval) at the stage times. */
void camt_observer_advance(double y0, double y1, int nsub)
{
    double k1[CAMT_N], k2[CAMT_N], k3[CAMT_N], k4[CAMT_N], tmp[CAMT_N];
    const double h = CAMT_DT_S;
    int n, j;
    for (n = 0; n < nsub; ++n) {
        double ya = y0 + (y1 - y0) * ((double)n / nsub);
        double ym = y0 + (y1 - y0) * ((n + 0.5) / nsub);
        double yb = y0 + (y1 - y0) * ((double)(n + 1) / nsub);
        observer_rhs(g_xhat, g_u_hold, ya, g_ref_w, k1);
        for (j = 0; j < CAMT_N; ++j) tmp[j] = g_xhat[j] + 0.5 * h * k1[j];
        observer_rhs(tmp, g_u_hold, ym, g_ref_w, k2);
        for (j = 0; j < CAMT_N; ++j) tmp[j] = g_xhat[j] + 0.5 * h * k2[j];
        observer_rhs(tmp, g_u_hold, ym, g_ref_w, k3);
        for (j = 0; j < CAMT_N; ++j) tmp[j] = g_xhat[j] + h * k3[j];
        observer_rhs(tmp, g_u_hold, yb, g_ref_w, k4);
        for (j = 0; j < CAMT_N; ++j)
            g_xhat[j] += (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
}

int camt_set_estimate(const double *xhat)
{
    int i;
    for (i = 0; i < CAMT_N; ++i)
        if (!isfinite(xhat[i])) return CAMT_BAD_MEASUREMENT;
    memcpy(g_xhat, xhat, sizeof(g_xhat));
    return CAMT_OK;
}

int camt_step(const camt_input_t *in, camt_output_t *out, camt_info_t *info)
{
    int status = 0, i, ref_ok, meas_ok;
    double u[CAMT_M], xh[CAMT_N];
    if (out == NULL) return CAMT_BAD_MEASUREMENT;
    memset(out, 0, sizeof(*out));
    if (!g_init) return CAMT_NOT_INITIALISED;
    ref_ok = in != NULL && isfinite(in->omega_w_ref) && isfinite(in->accel_ref)
             && in->omega_w_ref >= CAMT_REF_MIN && in->omega_w_ref <= CAMT_REF_MAX
             && fabs(in->accel_ref) <= CAMT_ACCEL_MAX;
    meas_ok = in != NULL && isfinite(in->omega_w);
    if (!g_have_ref) {                      /* the first reference: no shift */
        steady_state(ref_ok ? in->omega_w_ref : camt_ref0, ref_ok ? in->accel_ref : 0.0);
        g_ref_w = ref_ok ? in->omega_w_ref : camt_ref0;
        g_ref_a = ref_ok ? in->accel_ref : 0.0;
        g_have_ref = 1;
    }
    /* 1. the observer over the past period (u(k-1) held, measurement of the period's
     *    reference interpolated between the samples) */
    if (meas_ok) {
        double y1 = in->omega_w - g_ref_w;
        if (g_ecu_k > 0) camt_observer_advance(g_have_y ? g_y_prev : y1, y1, CAMT_SUBSTEPS);
        g_y_prev = y1;
        g_have_y = 1;
    } else {
        g_have_y = 0;
        status |= CAMT_BAD_MEASUREMENT;
    }
    /* 2. a reference change shifts the error coordinates: xhat -= z*_new - z*_old */
    if (!ref_ok) {
        status |= CAMT_BAD_REFERENCE;
    } else if (in->omega_w_ref != g_ref_w || in->accel_ref != g_ref_a) {
        double z_old[3];
        memcpy(z_old, g_ss_z, sizeof(z_old));
        steady_state(in->omega_w_ref, in->accel_ref);
        for (i = 0; i < 3 && i < CAMT_N; ++i) g_xhat[i] -= g_ss_z[i] - z_old[i];
        if (g_have_y) g_y_prev -= in->omega_w_ref - g_ref_w;
        g_ref_w = in->omega_w_ref;
        g_ref_a = in->accel_ref;
    }
    /* 3. the MPC on the estimate */
    memcpy(xh, g_xhat, sizeof(xh));
    if (meas_ok) {
        status |= camt_mpc_step(xh, u, info);
    } else {
        for (i = 0; i < CAMT_M; ++i) u[i] = 0.0;   /* safe: the feed-forward alone */
        if (info != NULL) {
            memset(info, 0, sizeof(*info));
            info->branch = CAMT_BRANCH_NAN_GUARD;
        }
    }
    for (i = 0; i < CAMT_M; ++i) g_u_hold[i] = u[i];
    ++g_ecu_k;
    out->u = u[0];
    out->T_m_ref = g_ss_Tm;
    out->T_m = g_ss_Tm + u[0];
    memcpy(out->xhat, g_xhat, sizeof(out->xhat));
    return status;
}
