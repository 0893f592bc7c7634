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
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances


@dataclass
class RawSolution:
    """What a solver returns, before verification.

    Attributes
    ----------
    status : str
        ``"optimal"``, ``"infeasible"``, ``"time_limit"``, ``"max_iter"`` or ``"error: ..."``.
    z : ndarray or None
        Decision vector (layout of :meth:`OnlineProblem.unpack`), scaled.
    iterations : int
        Solver iterations (-1 when unknown).
    solve_time_s : float
        Wall time of the solve call (s), measured around it.
    """

    status: str
    z: np.ndarray | None
    iterations: int
    solve_time_s: float

    @property
    def solved(self) -> bool:
        """Whether the solver claims an optimal point."""
        return self.status == "optimal" and self.z is not None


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

    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray) -> RawSolution:
        """Solve the problem for scaled state ``xs`` and scaled previous gain ``Fs_prev``."""
        for par, v in zip(self._v, self.prob.vertex_images(xs, Fs_prev), strict=True):
            par.value = v
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                # the status (optimal_inaccurate) is recorded and the point verified anyway
                warnings.simplefilter("ignore", UserWarning)
                self._problem.solve(
                    solver=cp.CLARABEL, warm_start=False,
                    tol_gap_abs=self.tol.clarabel_tol_gap, tol_gap_rel=self.tol.clarabel_tol_gap,
                    tol_feas=self.tol.clarabel_tol_feas, max_iter=self.tol.clarabel_max_iter,
                    chordal_decomposition_enable=False,
                )
        except cp.SolverError as err:
            return RawSolution(f"error: {err}", None, -1, time.perf_counter() - t0)
        dt = time.perf_counter() - t0
        status = self._problem.status
        stats = self._problem.solver_stats
        iters = int(stats.num_iters) if stats is not None and stats.num_iters is not None else -1
        if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            Q, Y, Z, gamma, beta = (v.value for v in self._vars)
            z = self.prob.pack(Q, Y, Z, float(gamma), float(beta))
            return RawSolution("optimal" if status == cp.OPTIMAL else "optimal_inaccurate",
                               z, iters, dt)
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return RawSolution("infeasible", None, iters, dt)
        return RawSolution(f"error: {status}", None, iters, dt)
