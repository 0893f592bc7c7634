"""Convergence measures, the termination test and the in-kernel acceptance test (numba).

Definitions (CVXOPT's, ``docs/solver.md`` section 3): ``pres = ||rho_z|| / tau / max(1,
||h||)``, ``dres = ||rho_x|| / tau / max(1, ||c||)``, ``gap = <s, z> / tau^2``, ``relgap =
gap / |cost|``, ``pinfres = ||G'z|| / max(1, ||c||) / (-<h, z>)`` (Farkas certificate) and the
suboptimality bound ``subopt = (gap + ||rho_x||/tau ||x/tau||) / |c'x/tau|``.
"""

from __future__ import annotations

import math

import numpy as np

from camt_mpc.online.solvers.ipm.codes import (
    DUAL_INFEASIBLE,
    INFEASIBLE,
    MAX_ITER,
    NONFINITE,
    OPTIMAL,
    OPTIMAL_INACCURATE,
    RUNNING,
    STALL,
    TIME_LIMIT,
)
from camt_mpc.online.solvers.ipm.linalg import jit, jit_inline, m, sturm, tridiag

__all__ = ["CANDIDATE_TAU_KAPPA", "candidate_len", "certificate_candidates", "fallback", "progress",
           "residual_scales", "self_check", "termination"]

#: an iterate is a certificate candidate when tau <= CANDIDATE_TAU_KAPPA * kappa: in the
#: homogeneous embedding tau -> 0 < kappa on an infeasible problem, kappa -> 0 < tau on a
#: problem with an optimum (also at the feasibility edge, tau ~ 1e-5 with kappa smaller still)
CANDIDATE_TAU_KAPPA = 1e-3


@jit
def self_check(st, ws, xs, H0, vtol):
    """The acceptance test of verify(), with the safety factor already in ``vtol``.

    Every block G_b(xs) must have lambda_min >= -vtol * max(1, nrm_b), nrm_b a lower bound of
    ||G_b||_2, and Q (the first n(n+1)/2 entries of xs, upper triangle row by row) must have
    lambda_min(Q) > 1e-12 ||Q||_F.
    """
    bsz = st.bsz
    kptr = st.kptr
    kvar = st.kvar
    eptr = st.eptr
    er = st.er
    ec = st.ec
    ev = st.ev
    A = ws.A1
    td = ws.td
    te = ws.te
    tv = ws.tv
    tp = ws.tp
    for b in range(st.nb):
        s = bsz[b]
        Hb = m(H0, st.o2[b], s)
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
        tridiag(A, s, td, te, tv, tp, A, False)
        if sturm(td, te, s, -vtol * nrm) > 0:
            return False
    n = st.n_state
    k = 0
    nf = 0.0
    for i in range(n):
        for j in range(i, n):
            A[i, j] = xs[k]
            A[j, i] = xs[k]
            nf += xs[k] * xs[k] * (1.0 if i == j else 2.0)
            k += 1
    tridiag(A, n, td, te, tv, tp, A, False)
    if sturm(td, te, n, 1e-12 * math.sqrt(nf)) > 0:
        return False
    return True


@jit_inline
def progress(st, cfg, ws, it, cx, hz, nhrx, nrx, nrz, tau, kappa, resx0, resz0):
    """Convergence measures of the current iterate, written to ``ws.info[:7]``.

    Returns ``(pres, dres, gap, relgap, pinfres, pcost, mu, rt)`` with mu = (<s, z> + tau
    kappa) / (nu + 1) and rt = kappa + c'x + <h, z> (the tau-kappa residual).
    """
    info = ws.info
    lam = ws.lam
    rt = kappa + cx + hz
    gap = 0.0
    for i in range(st.n1):
        gap += lam[i] * lam[i]
    mu = (gap + tau * kappa) / (st.nu + 1)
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
    if cfg.verbose:
        print(it, pcost, dcost, gap, pres, dres, pinfres, tau, kappa)
    return pres, dres, gap, relgap, pinfres, pcost, mu, rt


@jit_inline
def termination(st, cfg, ws, H0, it, pres, dres, gap, relgap, pinfres, pcost, cx, nhrz, nrx,
                tau, resz0, have_best, best_meas, have_rel, rel_meas):
    """The termination test; returns ``(code, have_best, best_meas, have_rel, rel_meas)``,
    code :data:`RUNNING` to continue.

    optimal: full tolerances and the acceptance test (:func:`self_check`) of x/tau (in
    ``ws.xs``). The best iterate at reduced accuracy (pres <= redtol and dres, relgap <=
    redtol or subopt <= subtol) is kept in ``ws.xbest`` for the fallback; the iteration stops
    when it has lost accuracy (residuals > 100x the best), on a Farkas certificate of primal or
    dual infeasibility, or at the iteration limit. ``ws.info[8]`` receives subopt. The best
    iterate of the relaxed acceptance (pres <= feastol, dres <= rdfeastol, relgap <= rgaptol)
    is kept in ``ws.xrel`` for the last-resort fallback (:func:`fallback`).
    """
    N = st.N
    x = ws.x
    xs = ws.xs
    if not (math.isfinite(pres) and math.isfinite(dres) and math.isfinite(gap)
            and math.isfinite(tau)):
        return NONFINITE, have_best, best_meas, have_rel, rel_meas
    # bound on the relative suboptimality of x/tau from the approximate dual point z/tau:
    # c'x' >= -<h, z>/tau - ||rho_x||/tau ||x'|| for every feasible x'; evaluated with
    # ||x'|| = ||x/tau|| (meaningful when the dual is huge, e.g. near-infeasible problems)
    nxs = 0.0
    for i in range(N):
        nxs += x[i] * x[i]
    nxs = math.sqrt(nxs) / tau
    sub = (max(gap, 0.0) + nrx / tau * nxs) / max(abs(pcost), 1e-300)
    ws.info[8] = sub
    if cfg.verbose:
        print("   subopt", sub)
    redtol = cfg.redtol
    abstol = cfg.abstol
    if pres <= redtol and ((dres <= redtol and (gap <= abstol or relgap <= redtol))
                           or sub <= cfg.subtol):
        for i in range(N):
            xs[i] = x[i] / tau
        if (pres <= cfg.feastol and dres <= cfg.dfeastol
                and (gap <= abstol or relgap <= cfg.reltol)):
            if self_check(st, ws, xs, H0, cfg.vtol):
                return OPTIMAL, have_best, best_meas, have_rel, rel_meas
        meas = max(pres, min(max(dres, min(gap, relgap)), sub))
        if meas < best_meas:
            best_meas = meas
            have_best = True
            for i in range(N):
                ws.xbest[i] = xs[i]
    elif (not have_best and pres <= cfg.feastol and dres <= cfg.rdfeastol
          and (gap <= abstol or relgap <= cfg.rgaptol)):
        meas = max(dres, min(gap, relgap))
        if meas < rel_meas:
            rel_meas = meas
            have_rel = True
            for i in range(N):
                ws.xrel[i] = x[i] / tau
    if have_best and max(pres, dres) > 100.0 * best_meas:
        # lost accuracy: fall back to the best iterate
        return STALL, have_best, best_meas, have_rel, rel_meas
    if have_rel and max(pres, dres) > 100.0 * max(rel_meas, cfg.feastol):
        return STALL, have_best, best_meas, have_rel, rel_meas
    if pinfres <= cfg.feastol:
        return INFEASIBLE, have_best, best_meas, have_rel, rel_meas
    if cx < 0.0 and nhrz / resz0 / (-cx) <= cfg.feastol:
        return DUAL_INFEASIBLE, have_best, best_meas, have_rel, rel_meas
    if it == cfg.max_iter:
        return MAX_ITER, have_best, best_meas, have_rel, rel_meas
    return RUNNING, have_best, best_meas, have_rel, rel_meas


@jit_inline
def fallback(st, cfg, ws, H0, code, have_best, have_rel):
    """After a stop without a verdict: the best iterate at reduced accuracy (``optimal``,
    ``info[7] = 1``) or else the best relaxed iterate (``optimal_inaccurate``, ``info[7] =
    2``), each only if it passes the acceptance test; otherwise ``code`` unchanged."""
    if code == OPTIMAL or code == INFEASIBLE or code == TIME_LIMIT:
        return code
    if have_best and self_check(st, ws, ws.xbest, H0, cfg.vtol):
        ws.info[7] = 1.0
        for i in range(st.N):
            ws.xs[i] = ws.xbest[i]
        return OPTIMAL
    if have_rel and self_check(st, ws, ws.xrel, H0, cfg.vtol):
        ws.info[7] = 2.0
        for i in range(st.N):
            ws.xs[i] = ws.xrel[i]
        return OPTIMAL_INACCURATE
    return code


@jit_inline
def residual_scales(st, H0):
    """``(max(1, ||c||), max(1, ||h||))``, the scales of the relative residuals."""
    resx0 = 0.0
    for i in range(st.N):
        resx0 += st.c[i] * st.c[i]
    resx0 = max(1.0, math.sqrt(resx0))
    resz0 = 0.0
    for i in range(st.T2n):
        resz0 += H0[i] * H0[i]
    resz0 = max(1.0, math.sqrt(resz0))
    return resx0, resz0


@jit_inline
def candidate_len(st):
    """Length of the candidate record kept by :func:`certificate_candidates` (after the work
    buffer proper): the dual iterate z (T2n), the primal x (N) and four scalars."""
    return st.T2n + st.N + 4


@jit_inline
def certificate_candidates(st, ws, rec, it, tau, kappa, hz, nhrx, cx, nhrz):
    """Keep the best infeasibility certificate candidates seen so far (every iteration).

    A dual iterate z with ``<h, z> < 0`` is a Farkas candidate of primal infeasibility with the
    kernel radius ``-<h, z> / ||G'z||`` (no feasible x has ``||x|| <`` that; the numpy check
    of :class:`~camt_mpc.online.solvers.certificate.CertificateChecker` enlarges it); a primal
    x with ``c'x < 0`` is a candidate recession direction (dual infeasibility) with the ratio
    ``-c'x / ||s - sum x_i F_i||``. Only iterates with ``tau <= CANDIDATE_TAU_KAPPA * kappa``
    count (the embedding's sign that no finite optimum is approached). The best of each is copied to
    ``rec`` = [z (T2n), x (N), radius, iteration, ratio, iteration] for the front end, which
    verifies it in numpy when the run ends without a verdict. Read-only for the iteration:
    the iterates are not changed.
    """
    T2n = st.T2n
    N = st.N
    o = T2n + N
    if not tau <= CANDIDATE_TAU_KAPPA * kappa:
        return
    if hz < 0.0 and nhrx > 0.0:
        r = -hz / nhrx
        if r > rec[o]:
            rec[o] = r
            rec[o + 1] = it
            Z = ws.Zm
            for i in range(T2n):
                rec[i] = Z[i]
    if cx < 0.0 and nhrz > 0.0:
        r = -cx / nhrz
        if r > rec[o + 2]:
            rec[o + 2] = r
            rec[o + 3] = it
            x = ws.x
            for i in range(N):
                rec[T2n + i] = x[i]
