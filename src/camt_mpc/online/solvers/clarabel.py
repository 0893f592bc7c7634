"""The online problem through Clarabel's own Python API (no CVXPY), built from ``lmi_form``.

Clarabel solves ``min 1/2 x'Px + q'x  s.t.  A x + s = b, s in K``. Every LMI block
``G_b(z) = F0_b + sum_i z_i Fi_b >= 0`` becomes one ``PSDTriangleConeT(s_b)`` (scalar blocks a
``NonnegativeConeT(1)``) with ``s = svec(G_b(z))``, i.e. ``b = svec(F0_b)`` and the column i of
A equal to ``-svec(Fi_b)``. Clarabel's ``svec`` is the *scaled upper triangle, column by column*:
``[X11, sqrt2 X12, X22, sqrt2 X13, sqrt2 X23, X33, ...]`` (see the ``example_sdp.py`` of the
Clarabel distribution).

Only ``b`` changes between steps (F0 of the (17) blocks), so the solver object is built once
with presolve, chordal decomposition and structural-zero dropping off, and every step only
updates the changed entries of ``b`` (``solver.update(b=(index, values))``); if the installed
Clarabel refuses data updates, the solver is rebuilt each step.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from camt_mpc.errors import is_numerical_error
from camt_mpc.online.problem import OnlineProblem, real_array
from camt_mpc.online.solvers.base import Solution, SolverStatus
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

__all__ = ["STATUS_MAP", "ClarabelDirectSolver", "svec_upper"]

#: Clarabel status name -> :class:`SolverStatus` (anything else is a numerical error).
STATUS_MAP: dict[str, SolverStatus] = {
    "Solved": SolverStatus.OPTIMAL,
    "AlmostSolved": SolverStatus.OPTIMAL_INACCURATE,
    "PrimalInfeasible": SolverStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolverStatus.INFEASIBLE,
    "MaxTime": SolverStatus.TIME_LIMIT,
    "MaxIterations": SolverStatus.MAX_ITER,
}

_SQRT2 = float(np.sqrt(2.0))


def svec_upper(X: np.ndarray) -> np.ndarray:
    """Clarabel's scaled upper-triangular svec of a symmetric matrix (column-major order)."""
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    out = []
    for j in range(n):
        for i in range(j + 1):
            out.append(X[i, j] if i == j else _SQRT2 * 0.5 * (X[i, j] + X[j, i]))
    return np.asarray(out)


def _svec_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = [], []
    for j in range(n):
        for i in range(j + 1):
            rows.append(i)
            cols.append(j)
    return np.asarray(rows), np.asarray(cols)


def _is_clarabel_error(err: BaseException) -> bool:
    """Clarabel's own errors (a data-formatting or update error, raised from its Rust core as a
    plain ``Exception``), as opposed to a Python ``TypeError``/``AttributeError`` of a bug."""
    return type(err) is Exception


class ClarabelDirectSolver:
    """Clarabel (Python API) solver of :class:`OnlineProblem`; interchangeable with the others.

    Parameters
    ----------
    prob : OnlineProblem
    tol : Tolerances
        ``clarabel_tol_gap``, ``clarabel_tol_feas``, ``clarabel_max_iter`` as in the reference.
    time_budget_s : float or None
        Passed to Clarabel's ``time_limit``; an exceeded budget gives ``"time_limit"``.
    """

    name = "clarabel"

    def __init__(self, prob: OnlineProblem, tol: Tolerances = DEFAULT_TOLERANCES,
                 time_budget_s: float | None = None) -> None:
        import clarabel
        self._clarabel = clarabel
        self.prob = prob
        self.tol = tol
        self.time_budget_s = time_budget_s
        N = prob.n_vars
        F0, Fi = prob.lmi_form(np.zeros(prob.n), np.zeros((prob.m, prob.n)))
        self._names = prob.block_names()
        cones, brows, acols = [], [], []
        self._block_slices = []
        off = 0
        for Fb0, Fbi in zip(F0, Fi, strict=True):
            s = Fb0.shape[0]
            if s == 1:
                cones.append(clarabel.NonnegativeConeT(1))
                b = np.array([Fb0[0, 0]])
                A = -Fbi[:, 0, 0][None, :]
            else:
                cones.append(clarabel.PSDTriangleConeT(s))
                b = svec_upper(Fb0)
                A = -np.stack([svec_upper(F) for F in Fbi], axis=1)
            brows.append(b)
            acols.append(A)
            self._block_slices.append(slice(off, off + len(b)))
            off += len(b)
        self._b0 = np.concatenate(brows)
        A = np.vstack(acols)
        A[np.abs(A) < 1e-300] = 0.0
        self._A = sp.csc_matrix(A)
        self._P = sp.csc_matrix((N, N))
        self._q = prob.objective().astype(float)
        self._cones = cones
        # entries of b that depend on (xs, Fs_prev): the v_l of the (17) blocks
        self._var_idx = self._changing_entries()
        self._settings = self._make_settings()
        self._solver = None
        self._update_ok = True
        self.rebuilds = 0

    # ------------------------------------------------------------------ setup
    def _make_settings(self):
        st = self._clarabel.DefaultSettings()
        for key, value in self.tol.clarabel.api_options().items():
            setattr(st, key, value)
        if self.time_budget_s is not None:
            st.time_limit = float(self.time_budget_s)
        return st

    def _changing_entries(self) -> np.ndarray:
        rng = np.random.default_rng(7)
        b1 = self._b_vector(rng.normal(size=self.prob.n), rng.normal(size=(self.prob.m,
                                                                            self.prob.n)))
        return np.flatnonzero(b1 != self._b0)

    def _b_vector(self, xs: np.ndarray, Fs_prev: np.ndarray) -> np.ndarray:
        F0, _ = self.prob.lmi_form(xs, Fs_prev)
        return np.concatenate([np.array([f[0, 0]]) if f.shape[0] == 1 else svec_upper(f)
                               for f in F0])

    def _b_fast(self, xs: np.ndarray, Fs_prev: np.ndarray) -> np.ndarray:
        """b for new data: only the (17) blocks are re-evaluated."""
        b = self._b0.copy()
        V = self.prob.vertex_images(xs, Fs_prev)
        nw, n = self.prob.nw, self.prob.n
        for l in range(self.prob.p):
            blk = self._names.index(f"(17)_{l + 1}")
            sl = self._block_slices[blk]
            s = 1 + nw + n
            G = np.zeros((s, s))
            G[0, 1 + nw:] = V[l]
            G[1 + nw:, 0] = V[l]
            b[sl] += svec_upper(G)
        return b

    def _update_allowed(self) -> bool:
        """Whether the built solver takes data updates (Clarabel >= 0.7 says so itself)."""
        allowed = getattr(self._solver, "is_data_update_allowed", None)
        return bool(allowed()) if allowed is not None and hasattr(self._solver, "update") else False

    def _build(self, b: np.ndarray):
        self.rebuilds += 1
        return self._clarabel.DefaultSolver(self._P, self._q, self._A, b, self._cones,
                                            self._settings)

    # ------------------------------------------------------------------ solve
    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray) -> Solution:
        """Solve the problem for scaled state ``xs`` and scaled previous gain ``Fs_prev``."""
        t0 = time.perf_counter()
        xs, Fs_prev = real_array("xs", xs, 1), real_array("Fs_prev", Fs_prev, 2)
        try:
            b = self._b_fast(xs, Fs_prev)
            if self._solver is None or not self._update_ok:
                self._solver = self._build(b)
            elif not self._update_allowed():   # presolve active, or an older Clarabel
                self._update_ok = False
                self._solver = self._build(b)
            else:
                idx = self._var_idx
                self._solver.update(b=(idx, b[idx]))
            sol = self._solver.solve()
        except Exception as err:  # noqa: BLE001 - narrowed at once: re-raised unless numerical
            if not (is_numerical_error(err) or _is_clarabel_error(err)):
                raise                     # a programming error is never a numerical failure
            self._solver = None
            return Solution(SolverStatus.NUMERICAL_ERROR, None, -1, time.perf_counter() - t0,
                            f"{type(err).__name__}: {err}")
        dt = time.perf_counter() - t0
        raw_status = str(sol.status)
        status = STATUS_MAP.get(raw_status, SolverStatus.NUMERICAL_ERROR)
        iters = int(getattr(sol, "iterations", -1))
        z = np.asarray(sol.x, dtype=float).copy() if status.has_point else None
        return Solution(status, z, iters, dt, raw_status)

    def warmup(self) -> float:
        """One throw-away solve (builds the Clarabel solver object); returns its time (ms)."""
        t0 = time.perf_counter()
        self.solve(np.zeros(self.prob.n), np.zeros((self.prob.m, self.prob.n)))
        return 1e3 * (time.perf_counter() - t0)

    def reset(self) -> None:
        """Stateless between solves (Clarabel starts every solve cold)."""
