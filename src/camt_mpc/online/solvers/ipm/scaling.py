"""Nesterov-Todd scaling stages of the interior-point kernel.

Per block a matrix R with ``R^-1 s R^-T = R^T z R = diag(lambda)`` (and ``Rti = R^-T``) is
kept; :func:`nt_update` composes the scaling of a new scaled pair into (R, Rti, lambda),
:func:`initial_scaling` builds it at the (blended) starting point, :func:`scaling_update` after
a step, and :func:`unscale` recovers the unscaled ``s = R L R^T``, ``z = Rti L Rti^T``.
"""

from __future__ import annotations

import math

from camt_mpc.online.solvers.ipm.linalg import (
    chol,
    gemm,
    jit,
    jit_inline,
    m,
    tql,
    transpose,
    tridiag,
    vv,
)

__all__ = ["centred_kappa", "initial_scaling", "nt_update", "scaling_update", "unscale"]


@jit
def nt_update(Sp, Zp, s, R, Rti, lam, W, d, e, v):
    """NT scaling of the pair (Sp, Zp) (both PD), composed into R and Rti = R^-T.

    With Sp = Ls Ls^T and Ls^T Zp Ls = V diag(w) V^T: lambda = sqrt(w),
    R~ = Ls V diag(lambda^-1/2) and R~^-T = Zp Ls V diag(lambda^-3/2); then R <- R R~,
    Rti <- Rti R~^-T and lam <- lambda. ``W`` is a flat work buffer of >= 6 s^2. False if a
    factorisation fails.
    """
    Ls = m(W, 0, s)
    T1 = m(W, s * s, s)
    T2 = m(W, 2 * s * s, s)
    T3 = m(W, 3 * s * s, s)
    T4 = m(W, 4 * s * s, s)
    if not chol(Sp, Ls, s):
        return False
    gemm(Zp, Ls, T1)
    gemm(Ls.T, T1, T2)
    for i in range(s):
        for j in range(i + 1, s):
            a = 0.5 * (T2[i, j] + T2[j, i])
            T2[i, j] = a
            T2[j, i] = a
    # lam is free until the eigenvalues are known: work vector of the tridiagonalisation
    tridiag(T2, s, d, e, v, lam, T3, True)
    if not tql(d, e, s, T3):
        return False
    for j in range(s):
        if not d[j] > 0.0:
            return False
        lam[j] = math.sqrt(d[j])
    T5 = m(W, 5 * s * s, s)
    transpose(T3, T5, s)   # explicit V (BLAS NN is ~2x faster than NT at these sizes)
    gemm(Ls, T5, T2)
    gemm(T1, T5, T4)
    for j in range(s):
        v[j] = math.sqrt(lam[j])       # v is free again: sqrt(lambda), hoisted
    for i in range(s):
        for j in range(s):
            sl = v[j]
            T2[i, j] /= sl
            T4[i, j] /= sl * lam[j]
    gemm(R, T2, Ls)
    gemm(Rti, T4, T1)
    for i in range(s):
        for j in range(s):
            R[i, j] = Ls[i, j]
            Rti[i, j] = T1[i, j]
    return True


@jit_inline
def initial_scaling(st, ws, omega, shift, x_prev, S_prev, Z_prev):
    """Starting iterate and its NT scaling; False if a block's scaling fails.

    x = omega x_prev + (1 - omega) x0, s = omega S_prev + (1 - omega) (s0 + shift I),
    z = omega Z_prev + (1 - omega) Z0c, with (x0, s0) from :func:`~.stages.start_point` in
    ``ws.rhs`` and ``ws.Sm``; R = Rti = I before the update.
    """
    N = st.N
    bsz = st.bsz
    o2 = st.o2
    Sm = ws.Sm
    Zm = ws.Zm
    R = ws.R
    Rti = ws.Rti
    W = ws.W
    om0 = 1.0 - omega
    for i in range(N):
        ws.x[i] = omega * x_prev[i] + om0 * ws.rhs[i]
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        for i in range(s):
            Sm[a2 + i * s + i] += shift
        for i in range(s * s):
            Sm[a2 + i] = omega * S_prev[a2 + i] + om0 * Sm[a2 + i]
            Zm[a2 + i] = omega * Z_prev[a2 + i] + om0 * st.Z0c[a2 + i]
        Rb = m(R, a2, s)
        Rtib = m(Rti, a2, s)
        for i in range(s):
            for j in range(s):
                Rb[i, j] = 1.0 if i == j else 0.0
                Rtib[i, j] = Rb[i, j]
        Ab = m(W, 0, s)
        Sb = m(Sm, a2, s)
        for i in range(s):
            for j in range(s):
                Ab[i, j] = Sb[i, j]
        if not nt_update(Ab, m(Zm, a2, s), s, Rb, Rtib, vv(ws.lam, st.o1[b], s), ws.WN, ws.td,
                         ws.te, ws.tv):
            return False
    return True


@jit_inline
def centred_kappa(st, ws):
    """kappa of a warm start (tau = 1): the mean complementarity ``<s, z> / nu = |lambda|^2 /
    nu`` of the blended cone point, so that tau kappa is as centred as the cone blocks.

    CVXOPT's kappa = 1 suits a cold start, whose complementarity is of order one; next to a
    near-optimal warm point (<s, z> / nu ~ 1e-4 for the light blend) it is far off the central
    path, and the first steps of such a start were cut short (docs/solver.md section 2).
    """
    g = 0.0
    for i in range(st.n1):
        g += ws.lam[i] * ws.lam[i]
    return max(g / st.nu, 1e-300)


@jit_inline
def scaling_update(st, ws, step):
    """NT scaling at lambda + step (ds~, dz~) (the scaled iterates after the step); False if a
    block's update fails."""
    bsz = st.bsz
    o1 = st.o1
    o2 = st.o2
    lam = ws.lam
    W = ws.W
    ss = st.smax * st.smax
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        a1 = o1[b]
        Ds = m(ws.dst, a2, s)
        Dz = m(ws.dzt, a2, s)
        B2 = m(W, ss, s)
        B3 = m(W, 2 * ss, s)
        for r in range(s):
            for q in range(s):
                base = lam[a1 + r] if r == q else 0.0
                B2[r, q] = base + step * Ds[r, q]
                B3[r, q] = base + step * Dz[r, q]
        if not nt_update(B2, B3, s, m(ws.R, a2, s), m(ws.Rti, a2, s), vv(lam, a1, s), ws.WN,
                         ws.td, ws.te, ws.tv):
            return False
    return True


@jit_inline
def unscale(st, ws, tau):
    """Unscaled iterates s = R (L/tau) R^T into ``ws.Sm`` and z = Rti (L/tau) Rti^T into
    ``ws.Zm`` (tau = 1 inside the iteration, the final tau for the normalised output)."""
    bsz = st.bsz
    o1 = st.o1
    o2 = st.o2
    lam = ws.lam
    W = ws.W
    tq = ws.tq
    ss = st.smax * st.smax
    for b in range(st.nb):
        s = bsz[b]
        a2 = o2[b]
        a1 = o1[b]
        Rb = m(ws.R, a2, s)
        Rtib = m(ws.Rti, a2, s)
        B1 = m(W, 0, s)
        B2 = m(W, ss, s)
        for j in range(s):
            tq[j] = math.sqrt(lam[a1 + j] / tau)
        for i in range(s):
            for j in range(s):
                sl = tq[j]
                B1[i, j] = Rb[i, j] * sl
                B2[i, j] = Rtib[i, j] * sl
        B3 = m(W, 2 * ss, s)
        transpose(B1, B3, s)
        gemm(B1, B3, m(ws.Sm, a2, s))
        transpose(B2, B3, s)
        gemm(B2, B3, m(ws.Zm, a2, s))
