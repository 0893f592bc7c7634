"""Farkas certificates of primal infeasibility of the online problem, checked in numpy.

For the LMI form ``G_b(z) = F0_b + sum_i z_i F_b[i] >= 0`` (:meth:`OnlineProblem.lmi_form`) a
certificate is a set of matrices ``W_b >= 0`` with ``h = sum_b <F0_b, W_b> = -1``. With
``g_i = sum_b <F_b[i], W_b>`` every feasible z satisfies

    0 <= sum_b <G_b(z), W_b> = -1 + g'z,   so   ||z||_2 >= 1 / ||g||_2:

the certificate excludes every point inside the *radius* ``1 / ||g||`` (an exact certificate
has g = 0 and excludes everything; a numerical one never has). :class:`CertificateChecker`
recomputes all of this in numpy from the solver's dual matrix (eigenvalue clipping makes W
PSD; a least-squares correction ``W - sum_i y_i F_i`` removes most of g, then W is clipped
again; the better of the two is kept), with a rounding allowance, and reports the radius.

A certificate whose entries coupling row/column 0 of each (17) block to the rest are zero does
not depend on the state estimate or the previous gain (only those entries of F0 do): it holds
for every sample (``state_independent``). :meth:`CertificateChecker.decouple` makes any
certificate of the data ``xs = 0`` of that form: with ``D = diag(-1, I)``, ``(W + D W D) / 2``
is PSD, has the same ``<F_i, W>`` (no F_i has entries there) and the same ``<F0(0), W>``. The
feasible set at ``xs = 0`` contains the feasible set at every state, so an infeasible ``xs = 0``
problem means infeasible for every state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camt_mpc.online.problem import OnlineProblem

__all__ = ["CertificateChecker", "FarkasCertificate", "RecessionDirection"]

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class FarkasCertificate:
    """A numpy-checked certificate of primal infeasibility.

    Attributes
    ----------
    W : ndarray
        The PSD matrices ``W_b``, flat (block-major, row-major, the layout of
        :func:`~camt_mpc.online.solvers.ipm.structure.sparse_structure`), ``sum <F0_b, W_b> =
        -1``.
    radius : float
        No feasible point has ``||z||_2 < radius`` (scaled decision vector).
    residual : float
        ``||g||_2``, the certificate's residual (including the rounding allowance).
    state_independent : bool
        The certificate holds for every state estimate and previous gain.
    """

    W: np.ndarray
    radius: float
    residual: float
    state_independent: bool


@dataclass(frozen=True)
class RecessionDirection:
    """A numpy-checked certificate of dual infeasibility: a direction d of the decision vector
    with ``c'd < 0`` and ``sum_i d_i F_b[i] >= 0`` in every block (up to ``rel_tol`` of the
    block's norm), along which the objective decreases without bound from any feasible point.

    Attributes
    ----------
    d : ndarray
        The direction, normalised to ``c'd = -1``.
    min_rel_eig : float
        The smallest ``lambda_min(sum_i d_i F_b[i]) / max(1, ||.||)`` over the blocks.
    """

    d: np.ndarray
    min_rel_eig: float


class CertificateChecker:
    """Check and polish Farkas certificates of one :class:`OnlineProblem` (numpy).

    Parameters
    ----------
    prob : OnlineProblem
    """

    def __init__(self, prob: OnlineProblem) -> None:
        from camt_mpc.online.solvers.ipm.structure import DataSlots, sparse_structure

        self.prob = prob
        n, m = prob.n, prob.m
        F0, Fi = prob.lmi_form(np.zeros(n), np.zeros((m, n)))
        ints, _ev, self._H0_base = sparse_structure(F0, Fi)
        self._o2 = ints[2]
        self._sizes = [int(s) for s in ints[0]]
        self._slots = DataSlots(prob, self._o2)
        N = prob.n_vars
        self._G = np.concatenate([(0.5 * (fb + fb.transpose(0, 2, 1))).reshape(N, -1)
                                  for fb in Fi], axis=1)      # (N, T2n): row i = vec(F_i)
        self._gram = self._G @ self._G.T
        self._absG = np.abs(self._G)
        self._coupling = np.unique(np.concatenate([self._slots.rows, self._slots.cols]))

    def _clip(self, W: np.ndarray) -> np.ndarray:
        out = np.empty_like(W)
        for s, a in zip(self._sizes, self._o2[:-1], strict=True):
            B = W[a:a + s * s].reshape(s, s)
            w, V = np.linalg.eigh(0.5 * (B + B.T))
            out[a:a + s * s] = ((V * np.clip(w, 0.0, None)) @ V.T).ravel()
        return out

    def _evaluate(self, H0: np.ndarray, W: np.ndarray) -> FarkasCertificate | None:
        h = float(H0 @ W)
        if not (np.isfinite(h) and h < 0.0):
            return None
        W = W / -h
        g = self._G @ W
        # rounding allowance of h (relative to -1) and of each g_i
        eh = 4.0 * len(W) * _EPS * float(np.abs(H0) @ np.abs(W))
        eg = 4.0 * len(W) * _EPS * (self._absG @ np.abs(W))
        res = float(np.linalg.norm(np.abs(g) + eg))
        if not (np.isfinite(res) and eh < 0.5):
            return None
        radius = (1.0 - eh) / res if res > 0.0 else float("inf")
        indep = bool(np.all(W[self._coupling] == 0.0))
        return FarkasCertificate(W, radius, res, indep)

    def check(self, xs: np.ndarray, Fs_prev: np.ndarray, Z: np.ndarray,
              polish: bool = True, decouple: bool = False) -> FarkasCertificate | None:
        """The certificate made of the dual matrix ``Z`` (flat) for the data ``(xs, Fs_prev)``,
        or None when it is not one (``<F0, W> >= 0`` after clipping, non-finite).
        ``decouple``: apply :meth:`decouple` after every clipping (for a certificate of the
        data ``xs = 0``, which then holds for every state)."""
        Z = np.asarray(Z, dtype=float)
        if Z.shape != self._H0_base.shape or not np.all(np.isfinite(Z)):
            return None
        H0 = self._slots.fill(self._H0_base, xs, Fs_prev)

        def clip(W):
            W = self._clip(W)
            return self.decouple(W) if decouple else W

        best = self._evaluate(H0, clip(Z))
        if polish and best is not None:
            Wn = best.W
            y = np.linalg.solve(self._gram, self._G @ Wn)
            W2 = clip(Wn - self._G.T @ y)
            cand = self._evaluate(H0, W2)
            if cand is not None and cand.radius > best.radius:
                best = cand
        return best

    def recheck(self, xs: np.ndarray, Fs_prev: np.ndarray,
                cert: FarkasCertificate) -> FarkasCertificate | None:
        """``cert`` (already PSD) re-evaluated for the data ``(xs, Fs_prev)``: the certificate
        of another sample holds here when ``<F0(xs, Fs_prev), W> < 0``; its radius is recomputed
        (the ``F_i`` do not depend on the data, so ``g`` only changes by the normalisation).
        None when it is not a certificate for these data."""
        H0 = self._slots.fill(self._H0_base, xs, Fs_prev)
        return self._evaluate(H0, cert.W)

    def decouple(self, Z: np.ndarray) -> np.ndarray:
        """``(W + D W D) / 2`` of every (17) block: the entries that couple row/column 0 to
        the state-dependent positions (and the rest of row/column 0) set to zero."""
        W = np.array(Z, dtype=float)
        names = self.prob.block_names()
        for b, name in enumerate(names):
            if name.startswith("(17)_"):
                s, a = self._sizes[b], self._o2[b]
                B = W[a:a + s * s].reshape(s, s)
                B[0, 1:] = 0.0
                B[1:, 0] = 0.0
        return W

    def check_recession(self, d: np.ndarray, c: np.ndarray,
                        rel_tol: float = 1e-9) -> RecessionDirection | None:
        """``d`` as a certificate of dual infeasibility (a recession direction of the primal
        with a decreasing objective ``c``), or None when it is not one: ``c'd < 0`` and every
        block of ``sum_i d_i F_i`` has ``lambda_min >= -rel_tol * max(1, ||block||_2)`` after
        the normalisation ``c'd = -1``. For the online problem none exists (gamma >= 0 is
        implied by the blocks), so a None here is the expected answer."""
        d = np.asarray(d, dtype=float)
        c = np.asarray(c, dtype=float)
        if d.shape != c.shape or not np.all(np.isfinite(d)):
            return None
        cd = float(c @ d)
        if not cd < 0.0:
            return None
        d = d / -cd
        D = self._G.T @ d
        worst = np.inf
        for s, a in zip(self._sizes, self._o2[:-1], strict=True):
            B = D[a:a + s * s].reshape(s, s)
            w = np.linalg.eigvalsh(0.5 * (B + B.T))
            worst = min(worst, float(w[0]) / max(1.0, float(np.max(np.abs(w)))))
        if not worst >= -rel_tol:
            return None
        return RecessionDirection(d, worst)
