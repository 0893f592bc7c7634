/* camt_solver.h -- internal interface of the online solver (see camt_solver.c). */
#ifndef CAMT_SOLVER_H
#define CAMT_SOLVER_H

#include "camt_data.h"

typedef enum {
    CAMT_SOLVE_OK = 0,            /* minimum gamma and the centre */
    CAMT_SOLVE_MIN_ONLY = 1,      /* minimum gamma (tie-break off) */
    CAMT_SOLVE_CENTRE_FAILED = 2, /* minimum gamma, the centre's Newton method failed */
    CAMT_SOLVE_INFEASIBLE = 3,    /* phase I found no strictly feasible point */
    CAMT_SOLVE_FAILED = 4         /* the barrier method failed */
} camt_solve_status_t;

typedef struct {
    int newton_min;       /* Newton steps of phase I and II */
    int newton_centre;    /* Newton steps of the centre */
    int newton_phase1;    /* Newton steps of phase I (included in newton_min) */
} camt_solve_stats_t;

void camt_vertex_images(const double *xs, const double *Fs_prev, double *v);
int camt_solve(int a, const double *v, const double *zs, double *z_min, double *z_c,
               double *gstar, camt_solve_stats_t *st);
int camt_verify(int a, const double *v, const double *z, double *viol);
int camt_gain(const double *z, double *Fs);
void camt_unpack_Q(const double *z, double *Q);
double camt_ellipsoid(const double *z, const double *xs);
double camt_solver_flops(void);
void camt_solver_reset_flops(void);

#endif /* CAMT_SOLVER_H */
