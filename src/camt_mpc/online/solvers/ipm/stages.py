"""Stages of one interior-point iteration (numba), in the order the kernel calls them.

``st`` is the :data:`~.structure.Structure`, ``ws`` the :data:`~.structure.Workspace` and
``cfg`` the :data:`~.structure.KernelSettings` record. In CVXOPT notation the problem is
``min c'x s.t. Gx + s = h, s >= 0`` with ``Gx = -sum x_i F_i`` and ``h = H0``; scaled
quantities carry a tilde (``F~_i = Rti^T F_i Rti``, ``h~ = Rti^T h Rti``), see
``docs/solver.md``.
"""

from __future__ import annotations

import math

import numpy as np

from camt_mpc.online.solvers.ipm.linalg import (
    chol,
    cholsolve,
    gemm,
    gemv,
    gevm,
    jit_inline,
    lmin_bisect,
    m,
    mv,
    neg_lmin,
    tridiag,
    vv,
)
from camt_mpc.online.solvers.ipm.structure import congruence_stack

__all__ = ["cold_start", "complementarity_rhs", "newton_direction", "predictor_corrector",
           "residuals", "scale_block", "scaled_data", "schur_complement", "start_point",
           "step_length", "tau_column"]


# =====================================================================================
# starting point
# =====================================================================================
@jit_inline
def cold_start(st, ws, H0):
    """CVXOPT's primal start: x0 = argmin ||H0 + sum x_i F_i|| into ``ws.rhs``, s0 into
    ``ws.Sm``; returns the shift (1 + t, with t = -lambda_min(s0)) that makes s0 interior,
    or 0 when s0 is already well inside."""
    N = st.N
    bsz = st.bsz
    o2 = st.o2
    kptr = st.kptr
    kvar = st.kvar
    eptr = st.eptr
    er = st.er
    ec = st.ec
    ev = st.ev
    rhs = ws.rhs
    # (G^T G) x0 = -[<F_i, H0>]
    for i in range(N):
        rhs[i] = 0.0
    for b in range(st.nb):
        Hb = m(H0, o2[b], bsz[b])
        for k in range(kptr[b], kptr[b + 1]):
            acc = 0.0
            for q in range(eptr[k], eptr[k + 1]):
                acc += ev[q] * Hb[er[q], ec[q]]
            rhs[kvar[k]] -= acc
    cholsolve(st.L0, rhs, N)
    ts = -np.inf
    nrms = 0.0
    for b in range(st.nb):
        s = bsz[b]
        Sb = m(ws.Sm, o2[b], s)
        Hb = m(H0, o2[b], s)
        for i in range(s):
            for j in range(s):
                Sb[i, j] = Hb[i, j]
        for k in range(kptr[b], kptr[b + 1]):
            xi = rhs[kvar[k]]
            for q in range(eptr[k], eptr[k + 1]):
                Sb[er[q], ec[q]] += xi * ev[q]
        Ab = m(ws.W, 0, s)
        for i in range(s):
            for j in range(s):
                Ab[i, j] = Sb[i, j]
                nrms += Sb[i, j] * Sb[i, j]
        lo = lmin_bisect(Ab, s, ws.td, ws.te, ws.tv, ws.tp, 1e-6)
        if -lo > ts:
            ts = -lo
    nrms = math.sqrt(nrms)
    # shift into the interior: s0 += (1 + ts) I when ts = -lambda_min(s0) >= -1e-8 ||s0||
    return 1.0 + ts if ts >= -1e-8 * max(nrms, 1.0) else 0.0


@jit_inline
def start_point(st, ws, H0, omega):
    """The primal start (x0 in ``ws.rhs``, s0 in ``ws.Sm``) and its shift: the cold start of
    the data H0 (omega = 0), or, for a warm start (omega > 0), the constant cold start (x0c,
    S0c) of the base data that is blended with the previous solution."""
    if omega > 0.0:
        for i in range(st.N):
            ws.rhs[i] = st.x0c[i]
        for i in range(st.T2n):
            ws.Sm[i] = st.S0c[i]
        return 0.0
    return cold_start(st, ws, H0)


# =====================================================================================
# residuals and scaled data
# =====================================================================================
@jit_inline
def scale_block(st, ws, b, B1, Hb):
    """Scaled data of block b: rzt = Rti^T rho_z Rti (rho_z in B1), Ht = Rti^T H0 Rti, and the
    scaled F~_i = Rti^T F_i Rti of the variables of the block (stacked in ``ws.Ft``)."""
    s = st.bsz[b]
    a2 = st.o2[b]
    fo = st.fo
    Rti = ws.Rti
    Rtib = m(Rti, a2, s)
    B2 = m(ws.W, st.smax * st.smax, s)
    gemm(B1, Rtib, B2)                     # B1 may be rzt_b itself: read before written
    gemm(Rtib.T, B2, m(ws.rzt, a2, s))
    gemm(Hb, Rtib, B2)
    gemm(Rtib.T, B2, m(ws.Ht, a2, s))
    k0 = st.kptr[b]
    kb = st.kptr[b + 1] - k0
    if kb > 0:      # the F~_i, scattered through Tt
        congruence_stack(k0, kb, s, st.eptr, st.er, st.ec, st.ev, Rti, a2, ws.Tt, fo[k0],
                         ws.Ft, fo[k0])


@jit_inline
def residuals(st, ws, H0, tau):
    """Unscaled residuals rho_x = c tau - [<F_i, z>] (``ws.rx``; [<F_i, z>] in ``ws.hrx``) and
    rho_z = s - sum x_i F_i - tau H0 (in ``ws.rzt``, scaled in place by :func:`scaled_data`
    once the termination test has decided to go on).

    Returns ``(cx, hz, ||hrx||, ||rho_x||, ||s - sum x_i F_i||, ||rho_z||)`` with cx = c'x and
    hz = <H0, z>.
    """
    N = st.N
    bsz = st.bsz
    o2 = st.o2
    kptr = st.kptr
    kvar = st.kvar
    eptr = st.eptr
    er = st.er
    ec = st.ec
    ev = st.ev
    c = st.c
    x = ws.x
    rx = ws.rx
    hrx = ws.hrx
    for i in range(N):
        hrx[i] = 0.0
    for b in range(st.nb):
        Zb = m(ws.Zm, o2[b], bsz[b])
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
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        Sb = m(ws.Sm, a2, s)
        Zb = m(ws.Zm, a2, s)
        Hb = m(H0, a2, s)
        B1 = m(ws.rzt, a2, s)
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
    nhrz = math.sqrt(nhrz)
    nrz = math.sqrt(nrz)
    return cx, hz, nhrx, nrx, nhrz, nrz


@jit_inline
def scaled_data(st, ws, H0):
    """The scaled data of every block (:func:`scale_block`): rho_z~ (from the unscaled rho_z
    that :func:`residuals` left in ``ws.rzt``, in place), h~ and the F~_i."""
    for b in range(st.nb):
        s = st.bsz[b]
        a2 = st.o2[b]
        scale_block(st, ws, b, m(ws.rzt, a2, s), m(H0, a2, s))


# =====================================================================================
# Schur complement and the tau column
# =====================================================================================
@jit_inline
def schur_complement(st, ws):
    """M = G~^T G~ (M_ij = sum_b <F~_i,b, F~_j,b>, block by block over the variables of the
    block) and its Cholesky factor ``ws.LM``; one retry with the diagonal regularisation
    1e-13 max M_ii. False if both factorisations fail."""
    N = st.N
    bsz = st.bsz
    kptr = st.kptr
    kvar = st.kvar
    M = ws.M
    LM = ws.LM
    for i in range(N):
        for j in range(N):
            M[i, j] = 0.0
    for b in range(st.nb):
        s = bsz[b]
        k0 = kptr[b]
        kb = kptr[b + 1] - k0
        if kb == 0:
            continue
        F2 = mv(ws.Ft, st.fo[k0], kb, s * s)
        Mv = mv(ws.Mb, 0, kb, kb)
        gemm(F2, F2.T, Mv)
        for i in range(kb):
            ii = kvar[k0 + i]
            for j in range(kb):
                M[ii, kvar[k0 + j]] += Mv[i, j]
    for i in range(N):
        for j in range(i + 1, N):
            a = 0.5 * (M[i, j] + M[j, i])
            M[i, j] = a
            M[j, i] = a
    if not chol(M, LM, N):
        dmax = 0.0
        for i in range(N):
            dmax = max(dmax, M[i, i])
        for i in range(N):
            M[i, i] += 1e-13 * dmax + 1e-300
        if not chol(M, LM, N):
            return False
    return True


@jit_inline
def tau_column(st, ws):
    """CVXOPT's x1, z1: M x1 = G~^T h~ - c = -[<F~_i, h~>] - c and z1 = G~ x1 - h~ = -h~ - sum
    x1_i F~_i (``ws.x1``, ``ws.z1``); returns ||z1||^2."""
    N = st.N
    bsz = st.bsz
    o2 = st.o2
    kptr = st.kptr
    kvar = st.kvar
    fo = st.fo
    Ft = ws.Ft
    Ht = ws.Ht
    vb = ws.vb
    vf = ws.vf
    x1 = ws.x1
    for i in range(N):
        x1[i] = -st.c[i]
    for b in range(st.nb):
        s = bsz[b]
        k0 = kptr[b]
        kb = kptr[b + 1] - k0
        if kb == 0:
            continue
        F2 = mv(Ft, fo[k0], kb, s * s)
        gemv(F2, vv(Ht, o2[b], s * s), vv(vb, 0, kb))
        for i in range(kb):
            x1[kvar[k0 + i]] -= vb[i]
    cholsolve(ws.LM, x1, N)
    nz1 = 0.0
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        k0 = kptr[b]
        kb = kptr[b + 1] - k0
        if kb > 0:
            F2 = mv(Ft, fo[k0], kb, s * s)
            for i in range(kb):
                vb[i] = x1[kvar[k0 + i]]
            gevm(vv(vb, 0, kb), F2, vv(vf, 0, s * s))
        else:
            for i in range(s * s):
                vf[i] = 0.0
        for i in range(s * s):
            t = -Ht[a2 + i] - vf[i]
            ws.z1[a2 + i] = t
            nz1 += t * t
    return nz1


# =====================================================================================
# search direction
# =====================================================================================
@jit_inline
def complementarity_rhs(st, ws, corrector, sigma, mu):
    """U = lambda o\\ r_s with r_s = -lambda o lambda + sigma mu I, minus the second-order term
    ds_a~ o dz_a~ of the affine direction for the corrector (o: Jordan product, solved
    elementwise: U_rq = 2 r_rq / (lambda_r + lambda_q))."""
    bsz = st.bsz
    o1 = st.o1
    o2 = st.o2
    lam = ws.lam
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        a1 = o1[b]
        B1 = m(ws.W, 0, s)
        if corrector:
            gemm(m(ws.dsa, a2, s), m(ws.dza, a2, s), B1)
        Ub = m(ws.U, a2, s)
        for r in range(s):
            for q in range(s):
                rs = 0.0
                if r == q:
                    rs = -lam[a1 + r] * lam[a1 + r] + sigma * mu
                if corrector:
                    rs -= 0.5 * (B1[r, q] + B1[q, r])
                Ub[r, q] = 2.0 * rs / (lam[a1 + r] + lam[a1 + q])


@jit_inline
def newton_direction(st, ws, om, rk, rt, tau, kappa, nz1):
    """Solve the scaled Newton system for the right-hand side ``ws.U`` (complementarity), the
    linear residuals times ``om`` = 1 - sigma, and ``rk`` (the tau-kappa complementarity).

    dx0: M dx0 = -om rho_x + [<F~_i, U + om rzt>], dz0~ = U + om rzt - sum dx0_i F~_i, then
    dtau from the tau column, dx = dx0 + dtau x1, dz~ = dz0~ + dtau z1 (symmetrised, in
    ``ws.dzt``) and ds~ = U - dz~ (``ws.dst``). Returns ``(dtau, dkappa)``.
    """
    N = st.N
    bsz = st.bsz
    o2 = st.o2
    kptr = st.kptr
    kvar = st.kvar
    fo = st.fo
    c = st.c
    Ft = ws.Ft
    dst = ws.dst
    dzt = ws.dzt
    dx = ws.dx
    vb = ws.vb
    vf = ws.vf
    for i in range(N):
        dx[i] = -om * ws.rx[i]
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        for i in range(s * s):
            dst[a2 + i] = ws.U[a2 + i] + om * ws.rzt[a2 + i]
        k0 = kptr[b]
        kb = kptr[b + 1] - k0
        if kb == 0:
            continue
        F2 = mv(Ft, fo[k0], kb, s * s)
        gemv(F2, vv(dst, a2, s * s), vv(vb, 0, kb))
        for i in range(kb):
            dx[kvar[k0 + i]] += vb[i]
    cholsolve(ws.LM, dx, N)
    hdz = 0.0
    cdx = 0.0
    for i in range(N):
        cdx += c[i] * dx[i]
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        k0 = kptr[b]
        kb = kptr[b + 1] - k0
        if kb > 0:
            F2 = mv(Ft, fo[k0], kb, s * s)
            for i in range(kb):
                vb[i] = dx[kvar[k0 + i]]
            gevm(vv(vb, 0, kb), F2, vv(vf, 0, s * s))
        else:
            for i in range(s * s):
                vf[i] = 0.0
        for i in range(s * s):
            t = dst[a2 + i] - vf[i]
            dzt[a2 + i] = t
            hdz += ws.Ht[a2 + i] * t
    bt = -om * rt
    dtau = -(bt - rk / tau - cdx - hdz) / (kappa / tau + nz1)
    dkap = (rk - kappa * dtau) / tau
    for i in range(N):
        dx[i] += dtau * ws.x1[i]
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        Dz = m(dzt, a2, s)
        Ds = m(dst, a2, s)
        Z1 = m(ws.z1, a2, s)
        Ub = m(ws.U, a2, s)
        for r in range(s):
            for q in range(r, s):
                a = 0.5 * (Dz[r, q] + Dz[q, r]) + dtau * 0.5 * (Z1[r, q] + Z1[q, r])
                Dz[r, q] = a
                Dz[q, r] = a
                a3 = 0.5 * (Ub[r, q] + Ub[q, r]) - a
                Ds[r, q] = a3
                Ds[q, r] = a3
    return dtau, dkap


@jit_inline
def step_length(st, ws, t, rtol):
    """max(t, max over blocks of -lambda_min(Lambda^-1/2 D Lambda^-1/2), D = ds~, dz~).

    ``t`` starts at the cap (a step longer than 1 is never taken), so a block matters only if
    lambda_min < -t: a Gershgorin test and a Cholesky factorisation of B + t I skip the blocks
    that cannot bind; for the others Laguerre's iteration on the tridiagonal form
    (:func:`~.linalg.neg_lmin`, relative accuracy ``rtol``, never too short a bound).
    """
    bsz = st.bsz
    o1 = st.o1
    o2 = st.o2
    lam = ws.lam
    tq = ws.tq
    ss = st.smax * st.smax
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        a1 = o1[b]
        for r in range(s):
            tq[r] = 1.0 / math.sqrt(lam[a1 + r])
        B1 = m(ws.W, 0, s)
        B4 = m(ws.W, 3 * ss, s)
        for kk in range(2):
            D = m(ws.dst, a2, s) if kk == 0 else m(ws.dzt, a2, s)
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
            ok = chol(B1, B4, s)
            for r in range(s):
                B1[r, r] -= t
            if ok:
                continue
            tridiag(B1, s, ws.td, ws.te, ws.tv, ws.tp, B1, False)
            t = neg_lmin(ws.td, ws.te, s, t, rtol)
    return t


@jit_inline
def predictor_corrector(st, cfg, ws, mu, rt, tau, kappa, nz1):
    """Mehrotra predictor-corrector: the affine direction (sigma = 0) and its step alpha_a,
    sigma = (1 - alpha_a)^expon, then the combined direction with the second-order terms.

    The direction is left in ``ws.dx``, ``ws.dst``, ``ws.dzt``. Returns ``(step, sigma, dtau,
    dkappa)``; step = min(1, alpha) for the predictor and min(1, cfg.step alpha) for the
    corrector.
    """
    T2n = st.T2n
    sigma = 0.0
    step = 0.0
    dtau = 0.0
    dkap = 0.0
    dtau_a = 0.0
    dkap_a = 0.0
    for ipass in range(2):
        om = 1.0 - sigma
        complementarity_rhs(st, ws, ipass == 1, sigma, mu)
        rk = -tau * kappa + sigma * mu
        if ipass == 1:
            rk -= dtau_a * dkap_a
        dtau, dkap = newton_direction(st, ws, om, rk, rt, tau, kappa, nz1)
        t = step_length(st, ws, 1.0 if ipass == 0 else cfg.step, 3e-2 if ipass == 0 else 1e-3)
        if -dtau / tau > t:
            t = -dtau / tau
        if -dkap / kappa > t:
            t = -dkap / kappa
        if ipass == 0:
            step = 1.0 if t <= 1.0 else 1.0 / t
            sigma = (1.0 - step) ** cfg.expon
            for i in range(T2n):
                ws.dsa[i] = ws.dst[i]
                ws.dza[i] = ws.dzt[i]
            dtau_a = dtau
            dkap_a = dkap
        else:
            step = 1.0 if t <= cfg.step else cfg.step / t
    return step, sigma, dtau, dkap
