/* camt_solver.h -- internal interface of the online solver (see camt_solver.c). */
#ifndef CAMT_SOLVER_H
#define CAMT_SOLVER_H

#include "camt_data.h"

/* Return codes of the interior-point kernel (camt_mpc.online.solvers.ipm.codes). */
#define CAMT_IPM_OPTIMAL 0
#define CAMT_IPM_INFEASIBLE 1
#define CAMT_IPM_MAX_ITER 2
#define CAMT_IPM_TIME_LIMIT 3
#define CAMT_IPM_SINGULAR_SCHUR 4
#define CAMT_IPM_STALL 5
#define CAMT_IPM_DUAL_INFEASIBLE 6
#define CAMT_IPM_NONFINITE 7
#define CAMT_IPM_SCALING_FAILED 8
#define CAMT_IPM_BUDGET 11          /* the per-sample iteration budget is spent (MCU option) */
#define CAMT_IPM_OPTIMAL_INACCURATE 10
#define CAMT_IPM_RUNNING (-1)

/* The flat F0 data H0 of rung a for the vertex images v (CAMT_P x CAMT_N). */
void camt_h0(int a, const double *v, double *H0);
/* Minimum gamma (InteriorPointSolver.solve, warm start of rung a); the point into z; the
 * kernel iterations of all runs added to *iters. Returns a CAMT_IPM_* code. */
int camt_ipm_solve(int a, const double *H0, double *z, int *iters);
/* The analytic centre (AnalyticCentre.solve of rung a) at the level (1 + delta) z_star[gamma],
 * hint = the last applied centre or NULL; 1 on success (z), 0 on failure. */
int camt_centre_solve(int a, const double *H0, const double *z_star, const double *hint,
                      double *z, int *iters);
/* Forget the warm starts (solver.reset(), centre.reset()); keep_home: the centre of the last
 * solve of each rung becomes its warm start of last resort (AnalyticCentre.keep_as_home). */
void camt_solver_reset(void);
void camt_solver_keep_home(void);
/* The MCU option: at most ipm interior-point iterations (all rungs) and centre Newton steps
 * per sample from the next camt_solver_new_sample() on (0: no limit; centre < 0: no
 * tie-break, the verified minimum-gamma point is applied). A solve that reaches
 * the budget ends with CAMT_IPM_BUDGET (the controller keeps F(k-1)); a centring that reaches
 * it fails (the verified minimum-gamma point is applied). */
void camt_solver_set_budget(int ipm, int centre);
void camt_solver_new_sample(void);

void camt_vertex_images(const double *xs, const double *Fs_prev, double *v);
int camt_verify(int a, const double *H0, const double *z, double *viol);
int camt_gain(const double *z, double *Fs);
void camt_unpack_Q(const double *z, double *Q);
double camt_ellipsoid(const double *z, const double *xs);
double camt_solver_flops(void);
void camt_solver_reset_flops(void);     /* also the counters */
/* The work of the sample since camt_solver_reset_flops (benchmarks/bench_export.py): */
#define CAMT_CNT_KERNEL_RUNS 0      /* interior-point kernel runs (warm, cold, restarts) */
#define CAMT_CNT_COLD_REPEATS 1     /* cold repetitions after a warm give-up */
#define CAMT_CNT_RESTARTS 2         /* restarts with another centring exponent */
#define CAMT_CNT_CENTRE_RUNS 3      /* tie-break Newton runs (warm, blend, minimum-gamma starts) */
#define CAMT_CNT_VERIFY 4           /* a posteriori verifications */
#define CAMT_CNT_JACOBI_SWEEPS 5    /* Jacobi sweeps of the verifications (QL failed) */
#define CAMT_CNT_FLOPS_IPM 6        /* flops of camt_ipm_solve, camt_centre_solve, camt_verify */
#define CAMT_CNT_FLOPS_CENTRE 7
#define CAMT_CNT_FLOPS_VERIFY 8
#define CAMT_NCOUNT 9
const double *camt_solver_counters(void);
/* Warm starts from an older kept point than the last (InteriorPointSolver.n_history_starts,
 * IPMSettings.warm_history) since the library was loaded. */
double camt_solver_history_starts(void);

#endif /* CAMT_SOLVER_H */
