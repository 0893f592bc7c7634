/*
 * replay_main.c -- replays recorded online problems through the exported C solver without
 * Python in between (benchmarks/c_replay.py writes problems.bin and builds this file with the
 * package). Usage: ./replay problems.bin [passes] [--per-sample]
 *
 * problems.bin: the problems of a Python closed loop in order, each CAMT_N scaled state values
 * xs followed by CAMT_M * CAMT_N scaled previous-gain values Fs_prev (little-endian doubles).
 * Every pass starts from camt_reset(); the per-problem time is the minimum over the passes of
 * the thread CPU time of camt_solve_problem. Prints the median / p90 / p99 / max (ms), the mean
 * counted kflop and the mean interior-point iterations (all rungs) and Newton steps per problem,
 * and the counted kflop per interior-point iteration (camt_ipm_solve's, CAMT_CNT_FLOPS_IPM) and
 * per tie-break Newton step (CAMT_CNT_FLOPS_CENTRE);
 * with --per-sample one line per problem of the first pass instead (k, ms, status, rungs,
 * IPM iterations, Newton steps, kflop); with --times FILE the per-problem times (ms, the
 * minimum over the passes, in problem order) are also written to FILE, one per line.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "camt_mpc.h"
#include "camt_solver.h"

#define REC (CAMT_N + CAMT_M * CAMT_N)
#define MAXP 20000

static double s_buf[REC * MAXP], s_t[MAXP];

static double cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    FILE *f;
    size_t n, k;
    int passes = 1, per = 0, r, i;
    const char *times = NULL;
    double Fs[CAMT_M * CAMT_N], kflop = 0.0, ipm = 0.0, newton = 0.0, kf_ipm = 0.0, kf_ct = 0.0;
    camt_info_t info;
    if (argc < 2) {
        fprintf(stderr, "usage: %s problems.bin [passes] [--per-sample]\n", argv[0]);
        return 2;
    }
    for (i = 2; i < argc; ++i) {
        if (strcmp(argv[i], "--per-sample") == 0) per = 1;
        else if (strcmp(argv[i], "--times") == 0 && i + 1 < argc) times = argv[++i];
        else passes = atoi(argv[i]);
    }
    if (passes < 1) passes = 1;
    f = fopen(argv[1], "rb");
    if (!f) {
        fprintf(stderr, "cannot open %s\n", argv[1]);
        return 2;
    }
    n = fread(s_buf, sizeof(double), REC * MAXP, f) / REC;
    fclose(f);
    for (k = 0; k < n; ++k) s_t[k] = 1e300;
    camt_init();
    for (r = 0; r < passes; ++r) {
        camt_reset();
        for (k = 0; k < n; ++k) {
            double t0 = cpu_now(), dt;
            int st = camt_solve_problem(s_buf + REC * k, s_buf + REC * k + CAMT_N, Fs, &info);
            dt = cpu_now() - t0;
            if (dt < s_t[k]) s_t[k] = dt;
            if (r == 0) {
                kflop += info.flops / 1e3;
                kf_ipm += camt_solver_counters()[CAMT_CNT_FLOPS_IPM] / 1e3;
                kf_ct += camt_solver_counters()[CAMT_CNT_FLOPS_CENTRE] / 1e3;
                ipm += info.newton_min;
                newton += info.newton_centre;
                if (per)
                    printf("%lu %.4f %d %d %d %d %.1f\n", (unsigned long)k, 1e3 * dt, st,
                           info.attempts, info.newton_min, info.newton_centre, info.flops / 1e3);
            }
        }
    }
    if (times) {
        FILE *g = fopen(times, "w");
        if (!g) {
            fprintf(stderr, "cannot write %s\n", times);
            return 2;
        }
        for (k = 0; k < n; ++k) fprintf(g, "%.6f\n", 1e3 * s_t[k]);
        fclose(g);
    }
    if (per) return 0;
    qsort(s_t, n, sizeof(double), by_value);
    printf("%lu problems, %d passes: CPU ms median %.3f p90 %.3f p99 %.3f max %.3f; mean kflop "
           "%.0f, IPM iterations %.2f, Newton steps %.2f; kflop per IPM iteration %.1f, per "
           "Newton step %.1f\n", (unsigned long)n, passes,
           1e3 * s_t[n / 2], 1e3 * s_t[(size_t)(0.9 * n)], 1e3 * s_t[(size_t)(0.99 * n)],
           1e3 * s_t[n - 1], kflop / n, ipm / n, newton / n, kf_ipm / (ipm > 0.0 ? ipm : 1.0),
           kf_ct / (newton > 0.0 ? newton : 1.0));
    return 0;
}
