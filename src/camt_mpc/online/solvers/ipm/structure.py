"""Records of the interior-point kernel: problem structure, settings, workspace.

numba passes ``collections.namedtuple`` records of arrays and scalars to compiled functions, so
the kernel and its stages take three records instead of dozens of positional arguments:

* :class:`Structure` -- the constant problem data, built once per solver from
  ``OnlineProblem.lmi_form`` (:func:`build_structure`): block orders and offsets, the sparse
  F_i, the objective, the starting-point data;
* :class:`KernelSettings` -- tolerances and limits, from :class:`camt_mpc.settings.IPMSettings`
  (:func:`kernel_settings`);
* :class:`Workspace` -- the work arrays, non-owning views into one flat buffer that the solver
  object allocates once (:func:`workspace`, built inside the kernel; length :func:`work_len`).

Storage convention: block b (order ``bsz[b]``) lives row-major at offset ``o2[b]`` of the flat
s^2-buffers (H0, S, Z, R, ...) and at ``o1[b]`` of the flat s-buffers (lambda).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from camt_mpc.online.solvers.ipm.linalg import gemm, jit, jit_inline, m, mv, vv
from camt_mpc.settings import IPMSettings, Tolerances

__all__ = ["KernelSettings", "Structure", "Workspace", "build_structure", "congruence_stack",
           "kernel_settings",
           "structure_views", "work_len", "workspace"]

#: Constant problem data. Scalars: N variables, n_state (order of Q, whose upper triangle
#: is x[:n(n+1)/2]), nb blocks, nu = sum of the orders, smax / kmax the largest block order and
#: number of variables of a block, T2n / n1 the lengths of the flat s^2 / s buffers, nft the
#: length of the buffer of scaled F_i. For every block the pairs k in [kptr[b], kptr[b+1])
#: list the variables kvar[k] that enter it (ascending), with the nonzero entries
#: eptr[k]..eptr[k+1] of the symmetrised F_i (both triangles) in (er, ec, ev); fo[k] is the
#: offset of pair k in the buffer of scaled F_i (blocks contiguous). c: objective; L0: Cholesky
#: factor of G^T G; Z0c: cold dual start; x0c, S0c: cold start of the base data (warm blends).
Structure = namedtuple("Structure", [
    "N", "n_state", "nb", "nu", "smax", "kmax", "T2n", "n1", "nft",
    "bsz", "o1", "o2", "kptr", "kvar", "fo", "eptr", "er", "ec", "ev",
    "c", "L0", "Z0c", "x0c", "S0c"])

#: Tolerances and limits of the kernel (:func:`kernel_settings`). vtol is the acceptance
#: tolerance ``verify_safety * verify_rel_tol``; verbose prints the iteration log;
#: centred_kappa starts warm solves with the centred kappa of :func:`~.scaling.centred_kappa`.
KernelSettings = namedtuple("KernelSettings", [
    "feastol", "dfeastol", "abstol", "reltol", "redtol", "subtol", "vtol", "max_iter", "step",
    "expon", "verbose", "rdfeastol", "rgaptol", "centred_kappa"])

#: Work arrays (views into the flat work buffer, plus the output arrays xs, S, Z, info).
#: Flat s^2-buffers: R, Rti (NT scaling and its inverse transpose), Ht, rzt (scaled h and
#: primal residual), U (complementarity right-hand side), dzt, dst (scaled direction), dza, dsa
#: (affine direction), z1 (the tau column). lam: the scaled point lambda. Ft: the scaled F_i;
#: Tt: scatter buffer. W (8 smax^2; A1 its leading smax x smax matrix) and WN (6 smax^2):
#: scratch of the block loops and of the NT update. td, te, tv, tp, tq: smax-vectors; vb, Mb:
#: kmax-vector and kmax^2 block Gram; vf: smax^2 vector. M, LM: Schur complement and its
#: factor; x, rx, hrx, rhs, dx, x1, xbest, xrel: N-vectors.
Workspace = namedtuple("Workspace", [
    "R", "Rti", "Ht", "rzt", "U", "dzt", "dst", "dza", "dsa", "z1", "lam", "Ft", "Tt", "W", "A1",
    "WN", "td", "te", "tv", "tp", "tq", "vb", "vf", "Mb", "M", "LM", "x", "rx", "hrx", "rhs", "dx",
    "x1", "xbest", "xrel", "xs", "Sm", "Zm", "info"])


def sparse_structure(F0: list[np.ndarray], Fi: list[np.ndarray]):
    """Block offsets and the sparse F_i of the LMI data (see :data:`Structure`).

    Returns
    -------
    ints : tuple of int64 arrays
        ``(bsz, o1, o2, kptr, kvar, fo, eptr, er, ec)``.
    ev : ndarray
        The nonzero values.
    H0 : ndarray
        The symmetrised F0 blocks, flattened (block-major, row-major).
    """
    nb = len(F0)
    N = Fi[0].shape[0]
    bsz = np.array([f.shape[0] for f in F0], dtype=np.int64)
    o1 = np.concatenate([[0], np.cumsum(bsz)]).astype(np.int64)
    o2 = np.concatenate([[0], np.cumsum(bsz ** 2)]).astype(np.int64)
    kptr = [0]
    kvar, eptr, fo, rows, cols, vals = [], [0], [0], [], [], []
    for b in range(nb):
        for i in range(N):
            Fb = 0.5 * (Fi[b][i] + Fi[b][i].T)
            r, cc = np.nonzero(Fb)
            if len(r) == 0:
                continue
            kvar.append(i)
            rows.append(r)
            cols.append(cc)
            vals.append(Fb[r, cc])
            eptr.append(eptr[-1] + len(r))
            fo.append(fo[-1] + int(bsz[b]) ** 2)
        kptr.append(len(kvar))
    H0 = np.concatenate([(0.5 * (f + f.T)).ravel() for f in F0])
    ints = (bsz, o1, o2, np.array(kptr), np.array(kvar), np.array(fo), np.array(eptr),
            np.concatenate(rows), np.concatenate(cols))
    ints = tuple(np.ascontiguousarray(a, dtype=np.int64) for a in ints)
    return ints, np.concatenate(vals).astype(float), H0


def build_structure(ints: tuple, ev: np.ndarray, n_state: int, c: np.ndarray, L0: np.ndarray,
                    Z0c: np.ndarray, x0c: np.ndarray, S0c: np.ndarray) -> Structure:
    """The :data:`Structure` record from :func:`sparse_structure` and the constant data."""
    bsz, o1, o2, kptr, kvar, fo, eptr, er, ec = ints
    nb = int(bsz.shape[0])
    f = np.ascontiguousarray
    return Structure(
        N=int(c.shape[0]), n_state=int(n_state), nb=nb, nu=int(bsz.sum()),
        smax=max(1, int(bsz.max())), kmax=max(1, int(np.max(np.diff(kptr)))),
        T2n=int(o2[nb]), n1=int(o1[nb]), nft=int(fo[-1]),
        bsz=bsz, o1=o1, o2=o2, kptr=kptr, kvar=kvar, fo=fo, eptr=eptr, er=er, ec=ec,
        ev=f(ev, dtype=float), c=f(c, dtype=float), L0=f(L0, dtype=float),
        Z0c=f(Z0c, dtype=float), x0c=f(x0c, dtype=float), S0c=f(S0c, dtype=float))


def kernel_settings(tol: Tolerances, verbose: int = 0) -> KernelSettings:
    """The :data:`KernelSettings` record of ``tol.ipm`` (and ``tol.verify_rel_tol``)."""
    s: IPMSettings = tol.ipm
    return KernelSettings(
        feastol=float(s.feas_tol), dfeastol=float(s.dfeas_tol), abstol=float(s.gap_tol_abs),
        reltol=float(s.gap_tol), redtol=float(s.reduced_tol), subtol=float(s.subopt_tol),
        vtol=float(s.verify_safety * tol.verify_rel_tol), max_iter=int(s.max_iter),
        step=float(s.step), expon=int(s.expon), verbose=int(verbose),
        rdfeastol=float(s.relaxed_dfeas_tol), rgaptol=float(s.relaxed_gap_tol),
        centred_kappa=bool(s.warm_centred_kappa))


@jit
def work_len(st):
    """Length of the flat work buffer of the kernel for the structure ``st``."""
    ss = st.smax * st.smax
    return (10 * st.T2n + st.n1 + 2 * st.nft + 15 * ss + 5 * st.smax + st.kmax
            + st.kmax * st.kmax + 2 * st.N * st.N + 8 * st.N)


@jit_inline
def workspace_fits(st, work, xs, S_out, Z_out, info):
    """True if the work and output buffers are long enough for ``st``."""
    return not (work.shape[0] < work_len(st) or xs.shape[0] < st.N
                or S_out.shape[0] < st.T2n or Z_out.shape[0] < st.T2n or info.shape[0] < 9)


@jit_inline
def workspace(st, work, xs, S_out, Z_out, info):
    """The :data:`Workspace` views into ``work`` (checked by :func:`workspace_fits`)."""
    T2n = st.T2n
    N = st.N
    ss = st.smax * st.smax
    kmax = st.kmax
    smax = st.smax
    n1 = st.n1
    nft = st.nft
    W = vv(work, 10 * T2n + n1 + 2 * nft, 8 * ss)
    wo = 10 * T2n + n1 + 2 * nft + 8 * ss
    wn = wo
    wo += 6 * ss
    t0 = wo
    wo += 5 * smax
    wb = wo
    wo += kmax + ss + kmax * kmax
    wm = wo
    wx = wm + 2 * N * N
    return Workspace(
        R=vv(work, 0, T2n), Rti=vv(work, T2n, T2n), Ht=vv(work, 2 * T2n, T2n),
        rzt=vv(work, 3 * T2n, T2n), U=vv(work, 4 * T2n, T2n), dzt=vv(work, 5 * T2n, T2n),
        dst=vv(work, 6 * T2n, T2n), dza=vv(work, 7 * T2n, T2n), dsa=vv(work, 8 * T2n, T2n),
        z1=vv(work, 9 * T2n, T2n), lam=vv(work, 10 * T2n, n1),
        Ft=vv(work, 10 * T2n + n1, nft), Tt=vv(work, 10 * T2n + n1 + nft, nft),
        W=W, A1=m(W, 0, smax), WN=vv(work, wn, 6 * ss),
        td=vv(work, t0, smax), te=vv(work, t0 + smax, smax), tv=vv(work, t0 + 2 * smax, smax),
        tp=vv(work, t0 + 3 * smax, smax), tq=vv(work, t0 + 4 * smax, smax),
        vb=vv(work, wb, kmax), vf=vv(work, wb + kmax, ss), Mb=vv(work, wb + kmax + ss, kmax * kmax),
        M=m(work, wm, N), LM=m(work, wm + N * N, N),
        x=vv(work, wx, N), rx=vv(work, wx + N, N), hrx=vv(work, wx + 2 * N, N),
        rhs=vv(work, wx + 3 * N, N), dx=vv(work, wx + 4 * N, N), x1=vv(work, wx + 5 * N, N),
        xbest=vv(work, wx + 6 * N, N), xrel=vv(work, wx + 7 * N, N), xs=vv(xs, 0, xs.shape[0]),
        Sm=vv(S_out, 0, S_out.shape[0]), Zm=vv(Z_out, 0, Z_out.shape[0]),
        info=vv(info, 0, info.shape[0]))


@jit_inline
def _view(a):
    """A non-owning view of the 1-d array ``a`` (see :func:`~.linalg.mv`)."""
    return vv(a, 0, a.shape[0])


@jit_inline
def structure_views(st):
    """``st`` with every array replaced by a non-owning view (the kernel's arrays then carry
    no reference count: reading them from the record costs nothing)."""
    N = st.N
    return Structure(
        N=N, n_state=st.n_state, nb=st.nb, nu=st.nu, smax=st.smax, kmax=st.kmax, T2n=st.T2n,
        n1=st.n1, nft=st.nft, bsz=_view(st.bsz), o1=_view(st.o1), o2=_view(st.o2),
        kptr=_view(st.kptr), kvar=_view(st.kvar), fo=_view(st.fo), eptr=_view(st.eptr),
        er=_view(st.er), ec=_view(st.ec), ev=_view(st.ev), c=_view(st.c), L0=m(st.L0, 0, N),
        Z0c=_view(st.Z0c), x0c=_view(st.x0c), S0c=_view(st.S0c))


@jit
def assemble_block(H0, o2, s, b, kptr, kvar, eptr, er, ec, ev, z, out):
    """``out[:s, :s] = G_b(z) = F0_b + sum_k z_kvar[k] F_k`` from the sparse structure of
    :func:`sparse_structure` (entries of both triangles); used by the verification and the
    tie-break."""
    a2 = o2[b]
    for i in range(s):
        for j in range(s):
            out[i, j] = H0[a2 + i * s + j]
    for k in range(kptr[b], kptr[b + 1]):
        zi = z[kvar[k]]
        for q in range(eptr[k], eptr[k + 1]):
            out[er[q], ec[q]] += zi * ev[q]


@jit_inline
def congruence_stack(k0, kb, s, eptr, er, ec, ev, R, a2, P, p0, Ft, f0):
    """The congruences ``R^T F_i R`` of the kb variables ``k0 .. k0 + kb - 1`` of one block of
    order s, stacked (kb s x s, row-major) at ``Ft[f0:]``; R is the s x s matrix at ``R[a2:]``.

    The sparse F_i (entries of both triangles, :func:`sparse_structure`) are scattered into
    ``P[p0:]`` as ``[F_1 R | ... | F_kb R]`` (s x kb s, contiguous rows), whose transpose is the
    stacked ``R^T F_i`` (F_i symmetric), then one product ``P^T R``. Used by the interior-point
    kernel (R = Rti, its scaled F~_i) and by the tie-break's dense Newton route (R = L^-T).
    """
    ws_ = kb * s
    Pw = mv(P, p0, s, ws_)
    for i in range(kb * s * s):
        P[p0 + i] = 0.0
    for kk in range(kb):
        k = k0 + kk
        for q in range(eptr[k], eptr[k + 1]):
            val = ev[q]
            prow = vv(P, p0 + er[q] * ws_ + kk * s, s)
            rrow = vv(R, a2 + ec[q] * s, s)
            for j in range(s):
                prow[j] += val * rrow[j]
    gemm(Pw.T, m(R, a2, s), mv(Ft, f0, ws_, s))


@jit
def _place_vertex_images(H0_base, V, rows, cols, out):
    """``out = H0_base`` with the flat vertex images ``V`` at ``rows`` and at ``cols``."""
    for i in range(H0_base.shape[0]):
        out[i] = H0_base[i]
    for k in range(V.shape[0]):
        out[rows[k]] = V[k]
        out[cols[k]] = V[k]
    return out


class DataSlots:
    """Where the per-sample data enter the flat F0 buffer of :func:`sparse_structure`.

    Only the vertex images ``v_l = (Ab_l + Bb F(k-1)) x(k)`` of (17) change between samples;
    ``v_l`` fills row 0 and column 0 of block ``(17)_l`` at positions ``1 + nw ... nw + n``.
    :meth:`fill` writes them into a copy of the constant buffer (used by the IPM, the
    verification and the tie-break, so the placement is defined once); the images come from
    :meth:`OnlineProblem.vertex_images`, which keeps those of the last data, so the three users
    of one sample compute them once.

    Parameters
    ----------
    prob : OnlineProblem
    o2 : ndarray of int
        Block offsets of the flat buffer (``ints[2]`` of :func:`sparse_structure`).
    """

    def __init__(self, prob, o2: np.ndarray) -> None:
        n, nw = prob.n, prob.nw
        names = prob.block_names()
        j0, s17 = 1 + nw, 1 + nw + n
        b17 = [names.index(f"(17)_{l + 1}") for l in range(prob.p)]
        self.prob = prob
        self.rows = np.concatenate([o2[b] + j0 + np.arange(n) for b in b17])
        self.cols = np.concatenate([o2[b] + (j0 + np.arange(n)) * s17 for b in b17])

    def fill(self, H0_base: np.ndarray, xs: np.ndarray, Fs_prev: np.ndarray) -> np.ndarray:
        """A copy of ``H0_base`` with the vertex images of ``(xs, Fs_prev)`` in place."""
        V = self.prob.vertex_images(xs, Fs_prev).ravel()
        return _place_vertex_images(H0_base, V, self.rows, self.cols, np.empty_like(H0_base))

