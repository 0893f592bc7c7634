/*
 * camt_mpc.h -- the exported observer-based LPV-MPC of camt-mpc (Akbari et al., IEEE Access
 * 2021, Theorem 1 + (50)), C99, static memory only, libm only.
 *
 * Two entry points:
 *
 *   camt_step()      the ECU step, called once per controller period T (CAMT_T_S): takes the
 *                    measured wheel speed and the reference, updates the reference (steady
 *                    state (5)), integrates the LPV observer (28) over the period and returns
 *                    the motor torque T_m = T_m* + u.
 *   camt_mpc_step()  the MPC alone on a given estimate xhat (error coordinates): the one-step
 *                    law (14) u(k) = sat(F(k-1) xhat(k)) and the computation of F(k) (minimum
 *                    gamma, tie-break at the analytic centre, a posteriori verification, alpha
 *                    retries, fallback to the last verified gain). Used by the software-in-the
 *                    loop test against the Python controller.
 *
 * Every call returns a status (camt_status_t, bit flags); the returned torque is always finite
 * and within the bounds (saturated), whatever the input.
 */
#ifndef CAMT_MPC_H
#define CAMT_MPC_H

#include "camt_data.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Status bits returned by camt_step / camt_mpc_step (0 = a verified new gain was computed). */
#define CAMT_OK                 0     /* a new gain was computed and verified */
#define CAMT_HELD               1     /* gain hold: F(k) = F(k-1) without a solve */
#define CAMT_FALLBACK           2     /* every attempt failed: F(k) = F(k-1) (last verified) */
#define CAMT_INITIAL            4     /* k = 0 with a zero estimate: no solve */
#define CAMT_BAD_MEASUREMENT    8     /* NaN/Inf measurement or estimate: u = 0, observer held */
#define CAMT_BAD_REFERENCE      16    /* NaN/Inf or out-of-range reference: previous one kept */
#define CAMT_TIE_BREAK_FAILED   32    /* centre failed: the verified minimum-gamma point used */
#define CAMT_RETRIED            64    /* the gain came from a retry with alpha/2 or alpha/4 */
#define CAMT_NOT_INITIALISED    128   /* camt_init() was not called: u = 0 */

/* What the controller did at a sample (the Branch of the Python controller). */
typedef enum {
    CAMT_BRANCH_SOLVED = 0,
    CAMT_BRANCH_HELD = 1,
    CAMT_BRANCH_FALLBACK = 2,
    CAMT_BRANCH_NAN_GUARD = 3,
    CAMT_BRANCH_INITIAL = 4
} camt_branch_t;

/* Per-sample diagnostics (all in scaled units unless stated). */
typedef struct {
    int branch;             /* camt_branch_t */
    int attempts;           /* solve attempts (alpha, alpha/2, ...) made */
    int newton_min;         /* interior-point iterations of the minimum-gamma solves (all
                               rungs, cold retries and restarts) */
    int newton_centre;      /* Newton steps of the tie-break (analytic centre), all starts */
    int ipm_last;           /* interior-point iterations of the last attempt's solve (the
                               Python record's iterations) */
    double gamma_min;       /* minimum gamma (physical cost bound) */
    double gamma;           /* gamma of the applied point (physical) */
    double beta;            /* beta of the applied point */
    double max_violation;   /* relative LMI violation of the applied point (verification) */
    double u_unsat;         /* F(k-1) xhat(k) before saturation (N m), first input */
    double flops;           /* floating-point operations of the sample (counted, approx.) */
    double F[CAMT_M * CAMT_N]; /* gain F(k) (physical, u = +F x), row-major */
} camt_info_t;

/* Inputs of the ECU step. */
typedef struct {
    double omega_w;         /* measured wheel speed (rad/s) */
    double omega_w_ref;     /* wheel-speed reference omega_w* (rad/s) */
    double accel_ref;       /* reference acceleration d omega_w* / dt (rad/s^2), 0 for cruise */
} camt_input_t;

/* Outputs of the ECU step. */
typedef struct {
    double T_m;             /* motor torque command T_m* + u (N m) */
    double u;               /* MPC input u = T_m - T_m* (N m), saturated */
    double T_m_ref;         /* feed-forward T_m* of the reference (N m) */
    double xhat[CAMT_N];    /* observer estimate after the update (error coordinates) */
} camt_output_t;

/* Initialise: reset the state and compute F(-1), the tie-broken gain at x = S 1 (the Python
 * controller's F_init). Returns CAMT_OK or CAMT_FALLBACK (then F(-1) = 0). */
int camt_init(void);

/* Forget the gain history (F(-1) as computed by camt_init, cold solver), keep F(-1). */
void camt_reset(void);

/* The MPC on an estimate xhat (physical error coordinates, CAMT_N values): writes the
 * saturated input u (CAMT_M values, N m) and computes F(k). info may be NULL. */
int camt_mpc_step(const double *xhat, double *u, camt_info_t *info);

/* The ECU step: one controller period. out must not be NULL; info may be NULL. */
int camt_step(const camt_input_t *in, camt_output_t *out, camt_info_t *info);

/* One recorded problem on scaled data (xs, Fs_prev): the scaled gain Fs (benchmarks). */
int camt_solve_problem(const double *xs, const double *Fs_prev, double *Fs, camt_info_t *info);

/* The MCU option: at most ipm_iterations interior-point iterations and centre_iterations
 * tie-break Newton steps per sample (0: no limit; centre_iterations < 0: no tie-break, the
 * verified minimum-gamma point is applied; default CAMT_BUDGET_IPM and
 * CAMT_BUDGET_CENTRE, 0 unless defined at compile time). A sample whose minimum-gamma solve
 * reaches the budget keeps the last verified gain (status CAMT_FALLBACK); a centring that
 * reaches it applies the verified minimum-gamma point (CAMT_TIE_BREAK_FAILED). */
void camt_set_budget(int ipm_iterations, int centre_iterations);

/* Set the observer's estimate (error coordinates) and the reference (for tests/FMU start). */
int camt_set_estimate(const double *xhat);

#ifdef __cplusplus
}
#endif

#endif /* CAMT_MPC_H */
