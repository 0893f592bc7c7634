"""Reference solver of the online problem: CVXPY, parametrised once, solved by Clarabel.

The problem is built a single time with CVXPY ``Parameter`` objects for the per-step data (the
vertex images ``v_l`` of (17)); each step only assigns parameter values and re-solves, so CVXPY's
canonicalisation is cached. Clarabel's chordal decomposition is switched off: with it on, a
sizeable share of these small, dense problems fail or return points that violate the LMIs.

This path is kept as the readable reference implementation; the fast solvers are checked
against it.
"""

from __future__ import annotations

import time
import warnings

import cvxpy as cp
import numpy as np

from camt_mpc.online.problem import OnlineProblem, real_array
from camt_mpc.online.solvers.base import Solution, SolverStatus
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

#: CVXPY status -> :class:`SolverStatus` (anything else is a numerical error).
STATUS_MAP: dict[str, SolverStatus] = {
    cp.OPTIMAL: SolverStatus.OPTIMAL,
    cp.OPTIMAL_INACCURATE: SolverStatus.OPTIMAL_INACCURATE,
    cp.INFEASIBLE: SolverStatus.INFEASIBLE,
    cp.INFEASIBLE_INACCURATE: SolverStatus.INFEASIBLE,
    cp.USER_LIMIT: SolverStatus.MAX_ITER,
}


class CvxpyClarabelSolver:
    """CVXPY + Clarabel solver of :class:`OnlineProblem` (the reference path).

    Parameters
    ----------
    prob : OnlineProblem
    tol : Tolerances
        Clarabel accuracies ``clarabel_tol_gap``, ``clarabel_tol_feas``, ``clarabel_max_iter``.
    """

    name = "reference"

    def __init__(self, prob: OnlineProblem, tol: Tolerances = DEFAULT_TOLERANCES) -> None:
        self.prob = prob
        self.tol = tol
        n, m, nw, p = prob.n, prob.m, prob.nw, prob.p
        Q = cp.Variable((n, n), symmetric=True, name="Q")
        Y = cp.Variable((m, n), name="Y")
        Z = cp.Variable((m, m), symmetric=True, name="Z")
        gamma = cp.Variable(name="gamma")
        beta = cp.Variable(name="beta")
        self._v = [cp.Parameter(n, name=f"v{l}") for l in range(p)]
        Eb = prob.Eb
        cons = []
        for Ab in prob.Ab:
            AQBY = Ab @ Q + prob.Bb @ Y
            LQ = prob.Lh @ Q
            RY = prob.Rh @ Y
            M = cp.bmat([
                [(1 - prob.alpha) * Q, np.zeros((n, nw)), AQBY.T, LQ.T, RY.T],
                [np.zeros((nw, n)), prob.alpha * np.eye(nw), Eb.T, np.zeros((nw, n)),
                 np.zeros((nw, m))],
                [AQBY, Eb, Q, np.zeros((n, n)), np.zeros((n, m))],
                [LQ, np.zeros((n, nw)), np.zeros((n, n)), gamma * np.eye(n), np.zeros((n, m))],
                [RY, np.zeros((m, nw)), np.zeros((m, n)), np.zeros((m, n)), gamma * np.eye(m)],
            ])
            cons.append(0.5 * (M + M.T) >> 0)
        for v in self._v:
            vcol = cp.reshape(v, (n, 1), order="F")
            M = cp.bmat([
                [cp.reshape(1 - beta, (1, 1), order="F"), np.zeros((1, nw)), vcol.T],
                [np.zeros((nw, 1)), beta * np.eye(nw), Eb.T],
                [vcol, Eb, Q],
            ])
            cons.append(0.5 * (M + M.T) >> 0)
        M = cp.bmat([[Q, Y.T], [Y, Z]])
        cons.append(0.5 * (M + M.T) >> 0)
        cons.append(cp.diag(Z) <= 1.0)
        if prob.has_coupling:
            for Ac in prob.Ac:
                G = Ac @ Q + prob.Bc @ Y
                cons.append(-(G + G.T - 2.0 * prob.eps * Q) >> 0)
        if prob.q_min > 0:
            cons.append(Q - prob.q_min * np.eye(n) >> 0)
        self._vars = (Q, Y, Z, gamma, beta)
        self._problem = cp.Problem(cp.Minimize(gamma), cons)

    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray) -> Solution:
        """Solve the problem for scaled state ``xs`` and scaled previous gain ``Fs_prev``."""
        xs, Fs_prev = real_array("xs", xs, 1), real_array("Fs_prev", Fs_prev, 2)
        for par, v in zip(self._v, self.prob.vertex_images(xs, Fs_prev), strict=True):
            par.value = v
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                # the status (optimal_inaccurate) is recorded and the point verified anyway
                warnings.simplefilter("ignore", UserWarning)
                self._problem.solve(solver=cp.CLARABEL, warm_start=False,
                                    **self.tol.clarabel.cvxpy_options())
        except cp.SolverError as err:
            return Solution(SolverStatus.NUMERICAL_ERROR, None, -1, time.perf_counter() - t0,
                            str(err))
        dt = time.perf_counter() - t0
        raw_status = str(self._problem.status)
        status = STATUS_MAP.get(raw_status, SolverStatus.NUMERICAL_ERROR)
        stats = self._problem.solver_stats
        iters = int(stats.num_iters) if stats is not None and stats.num_iters is not None else -1
        if status.has_point:
            Q, Y, Z, gamma, beta = (v.value for v in self._vars)
            z = self.prob.pack(Q, Y, Z, float(gamma), float(beta))
            return Solution(status, z, iters, dt, raw_status)
        return Solution(status, None, iters, dt, raw_status)

    def warmup(self) -> float:
        """One throw-away solve (CVXPY canonicalisation is cached); returns its time (ms)."""
        t0 = time.perf_counter()
        self.solve(np.zeros(self.prob.n), np.zeros((self.prob.m, self.prob.n)))
        return 1e3 * (time.perf_counter() - t0)

    def reset(self) -> None:
        """Stateless between solves (every solve starts cold)."""


class CvxpyAnalyticCentre:
    """Analytic centre of the near-optimal set (the tie-break, :mod:`camt_mpc.online.tiebreak`)
    by CVXPY: maximise ``sum_b log det G_b(z) + log((1 + delta) gamma* - gamma)``, solved by
    Clarabel (exponential and semidefinite cones), then polished by a dense numpy Newton method
    on the same barrier: Clarabel's exponential-cone solution is accurate to about 1e-4 in the
    gain, Newton's quadratic convergence takes it to the centre itself. The independent check of
    :class:`camt_mpc.online.tiebreak.AnalyticCentre` (CVXPY + numpy on the dense blocks of
    :func:`~camt_mpc.online.problem.lmi_blocks`, against numba on the sparse LMI form).

    If Clarabel fails, the polish starts from the previous centre when that point is strictly
    inside the new set; otherwise the solve fails (the controller then applies the verified
    minimum-gamma point and counts it).

    Parameters
    ----------
    prob : OnlineProblem
    rel_gap : float
        delta (> 0).
    tol : Tolerances
    """

    name = "reference-centre"

    def __init__(self, prob: OnlineProblem, rel_gap: float,
                 tol: Tolerances = DEFAULT_TOLERANCES) -> None:
        from camt_mpc.online.problem import lmi_blocks_expr

        self.prob = prob
        self.rel_gap = float(rel_gap)
        self.tol = tol
        n = prob.n
        self._v = [cp.Parameter(n, name=f"v{l}") for l in range(prob.p)]
        self._gmax = cp.Parameter(nonneg=True, name="gamma_max")
        self._z = cp.Variable(prob.n_vars, name="z")
        terms = []
        for G in lmi_blocks_expr(prob, self._z, self._v):
            if G.shape == (1, 1):
                terms.append(cp.log(G[0, 0]))
            else:
                terms.append(cp.log_det(0.5 * (G + G.T)))
        terms.append(cp.log(self._gmax - self._z[prob.n_vars - 2]))
        self._problem = cp.Problem(cp.Maximize(sum(terms)))
        _, Fi = prob.lmi_form(np.zeros(n), np.zeros((prob.m, n)))
        self._Fi = [0.5 * (F + F.transpose(0, 2, 1)) for F in Fi]
        self._prev: np.ndarray | None = None

    def _clarabel(self) -> np.ndarray | None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                self._problem.solve(solver=cp.CLARABEL, **self.tol.clarabel.cvxpy_options())
        except cp.SolverError:
            return None
        status = STATUS_MAP.get(str(self._problem.status), SolverStatus.NUMERICAL_ERROR)
        if status.has_point and self._z.value is not None:
            return np.asarray(self._z.value, dtype=float).copy()
        return None

    def _barrier_blocks(self, xs, Fs_prev, z, gamma_max):
        from camt_mpc.online.problem import lmi_blocks

        blocks = [0.5 * (G + G.T) for G in lmi_blocks(self.prob, xs, Fs_prev, z)]
        blocks.append(np.array([[gamma_max - z[-2]]]))
        return blocks

    def _polish(self, xs, Fs_prev, z, gamma_max, max_iter: int = 50) -> np.ndarray | None:
        """Damped Newton on the barrier from a strictly feasible ``z`` (dense numpy)."""
        N = self.prob.n_vars
        lvl = np.zeros((N, 1, 1))
        lvl[N - 2, 0, 0] = -1.0
        Fi = [*self._Fi, lvl]
        for _ in range(max_iter):
            try:
                W = [np.linalg.inv(np.linalg.cholesky(G)) for G in
                     self._barrier_blocks(xs, Fs_prev, z, gamma_max)]
            except np.linalg.LinAlgError:
                return None
            g = np.zeros(N)
            H = np.zeros((N, N))
            for Li, F in zip(W, Fi, strict=True):
                Ft = Li @ F @ Li.T                     # L^-1 F_i L^-T, (N, s, s)
                g -= np.trace(Ft, axis1=1, axis2=2)
                flat = Ft.reshape(N, -1)
                H += flat @ flat.T
            dz = np.linalg.solve(H, -g)
            lam = float(np.sqrt(max(-g @ dz, 0.0)))
            if lam <= 1e-10:
                return z
            step = 1.0 / (1.0 + lam) if lam > 0.25 else 1.0
            for _ in range(60):
                zn = z + step * dz
                try:
                    for G in self._barrier_blocks(xs, Fs_prev, zn, gamma_max):
                        np.linalg.cholesky(G)
                    break
                except np.linalg.LinAlgError:
                    step *= 0.5
            else:
                return None
            z = zn
        return None

    def keep_as_home(self) -> None:
        """No-op: CVXPY needs no warm start (the interface of the numba tie-break)."""

    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray, z_star: np.ndarray,
              hint: np.ndarray | None = None) -> Solution:
        """The centre for data ``(xs, Fs_prev)`` given the minimum-gamma point ``z_star``
        (``hint`` is accepted for the interface of the numba tie-break and not used: the polish
        starts from Clarabel's answer or the previous centre)."""
        xs, Fs_prev = real_array("xs", xs, 1), real_array("Fs_prev", Fs_prev, 2)
        for par, v in zip(self._v, self.prob.vertex_images(xs, Fs_prev), strict=True):
            par.value = v
        gamma_max = (1.0 + self.rel_gap) * float(np.asarray(z_star)[-2])
        self._gmax.value = gamma_max
        t0 = time.perf_counter()
        starts = [self._clarabel(), self._prev]
        for z0 in starts:
            if z0 is None:
                continue
            z = self._polish(xs, Fs_prev, z0, gamma_max)
            if z is not None:
                self._prev = z.copy()
                return Solution(SolverStatus.OPTIMAL, z, -1, time.perf_counter() - t0,
                                str(self._problem.status))
        self._prev = None
        return Solution(SolverStatus.NUMERICAL_ERROR, None, -1, time.perf_counter() - t0,
                        f"no strictly feasible start ({self._problem.status})")

    def reset(self) -> None:
        """Forget the previous centre."""
        self._prev = None
