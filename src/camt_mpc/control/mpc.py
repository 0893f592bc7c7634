"""The online LPV-MPC controller: one-step-ahead law (14), solve, verify, retry, hold, fall back.

At sample k the controller receives the observer's estimate ``xhat(kT)`` and

1. applies ``u(k) = sat(F(k-1) xhat(k))`` (the i = 0 input of (14), not covered by (18), so it
   is saturated);
2. computes ``F(k)`` for use from sample k + 1 on (the "computation < T" assumption of the paper):

   * **held** -- if gain hold is on and ``xhat^T Q(k-1)^-1 xhat <= 1``, ``F(k) = F(k-1)`` without
     a solve (the previous (Q, Y) stays feasible for (16), (18), (50), and for (17) by
     invariance);
   * **solved** -- the problem of :mod:`camt_mpc.online.problem` is solved and the solution is
     verified in numpy (:func:`~camt_mpc.online.problem.verify`); only a verified, finite gain
     is accepted;
   * **retry** -- if the solve fails, is infeasible or does not verify, it is retried with
     alpha/2, alpha/4, ... (``alpha_retries`` times); a solve that runs out of its time budget
     is not retried (the sample's time is spent);
   * **fallback** -- if every attempt fails, ``F(k) = F(k-1)`` and the step is counted.

Every step is recorded (:class:`MPCStepRecord`). Nothing unverified and nothing non-finite ever
reaches the actuator: a non-finite estimate gives ``u = 0`` and is counted as well.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, replace

import numpy as np

from camt_mpc.model.lpv import PolytopicErrorModel
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings
from camt_mpc.online.solvers import DEFAULT_SOLVER, OnlineSolver, SolverStatus, make_solver
from camt_mpc.online.verify import gain_from_solution, verify
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances


class Branch(enum.StrEnum):
    """What the controller did at a sample."""

    SOLVED = "solved"
    """A verified solution gave F(k)."""
    HELD = "held"
    """Gain hold: the estimate was inside the previous terminal ellipsoid, F(k) = F(k-1)."""
    FALLBACK = "fallback"
    """Every attempt failed; F(k) = F(k-1)."""
    NAN_GUARD = "nan_guard"
    """A non-finite estimate: u = 0, F kept."""


@dataclass(frozen=True)
class MPCStepRecord:
    """What happened at one sample of the online MPC.

    Attributes
    ----------
    k : int
        Sample index.
    t : float
        Time (s).
    branch : Branch
        What the controller did.
    status : str
        :class:`~camt_mpc.online.solvers.SolverStatus` of the last solve attempt, or
        ``"unverified: <reason>"`` when its point failed the verification (``""`` when held).
    attempts : int
        Solve attempts made (0 when held).
    alpha : float
        alpha of the accepted solve (nan otherwise).
    iterations : int
        Solver iterations of the last attempt.
    solve_time_ms : float
        Wall time of all attempts (ms).
    gamma : float
        Physical cost bound of the accepted solve (nan otherwise).
    beta : float
        beta of the accepted solve (nan otherwise).
    max_violation : float
        Relative LMI violation of the last verified candidate (nan when none).
    coupling_active : bool
        Whether (50) was active (min eig < 1e-6 relative) at the accepted solution.
    u_unsat : float
        ``F(k-1) xhat(k)`` before saturation (N m), first input.
    u : float
        Applied input (N m), first input.
    F : tuple of float
        Gain F(k) (physical, u = +F x) used from the next sample on, first row.
    """

    k: int
    t: float
    branch: Branch
    status: str
    attempts: int
    alpha: float
    iterations: int
    solve_time_ms: float
    gamma: float
    beta: float
    max_violation: float
    coupling_active: bool
    u_unsat: float
    u: float
    F: tuple[float, ...]


class LPVMPCController:
    """Observer-based one-step-ahead robust LPV-MPC (Theorem 1 + (50)), the proposed controller.

    Parameters
    ----------
    model : PolytopicErrorModel
        Continuous-time polytopic error model (for (50) and, via Euler, (16)-(17)).
    settings : OnlineProblemSettings
        Problem tuning (alpha here is the first attempt's alpha).
    solver : str
        Online solver name (see :func:`make_solver`).
    alpha_retries : int
        Retries with halved alpha before falling back.
    gain_hold : bool
        Hold F while the estimate is inside the previous terminal ellipsoid.
    time_budget_s : float, optional
        Per-solve time budget (s).
    tol : Tolerances
    F_init : ndarray, optional
        F(-1) (physical), default 0.
    """

    name = "proposed"
    estimator = "lpv-observer (28)"

    def __init__(self, model: PolytopicErrorModel, settings: OnlineProblemSettings,
                 solver: str = DEFAULT_SOLVER, alpha_retries: int = 2, gain_hold: bool = True,
                 time_budget_s: float | None = None, tol: Tolerances = DEFAULT_TOLERANCES,
                 F_init: np.ndarray | None = None) -> None:
        self.model = model
        self.settings = settings
        self.tol = tol
        self.gain_hold = gain_hold
        self.solver_name = solver
        self.period_s = settings.T
        self.u_max = np.asarray(settings.u_max, dtype=float)
        self._attempts: list[tuple[float, OnlineProblem, OnlineSolver]] = []
        alpha = settings.alpha
        t0 = time.perf_counter()
        for _ in range(alpha_retries + 1):
            prob = OnlineProblem.from_model(model, replace(settings, alpha=alpha))
            slv = make_solver(solver, prob, tol, time_budget_s)
            slv.warmup()
            slv.reset()
            self._attempts.append((alpha, prob, slv))
            alpha = alpha / 2
        self.setup_time_s = time.perf_counter() - t0
        """Wall time (s) of building and warming up the solvers (compile/cache load, CVXPY
        canonicalisation), spent before the loop starts and not counted as solve time."""
        self.scaling = self._attempts[0][1].scaling
        self._F0 = (np.zeros((model.m, model.n)) if F_init is None
                    else np.atleast_2d(np.asarray(F_init, dtype=float)))
        self.reset()

    @property
    def problem(self) -> OnlineProblem:
        """The first-attempt (nominal alpha) problem."""
        return self._attempts[0][1]

    def reset(self) -> None:
        """Forget the gain history (F(-1) = F_init, no previous ellipsoid)."""
        self.F = self._F0.copy()
        self._Qs_prev_inv: np.ndarray | None = None
        self.records: list[MPCStepRecord] = []
        self.problem_log: list[tuple[np.ndarray, np.ndarray]] = []

    def shift_reference(self, dx: np.ndarray) -> None:
        """Hook for a reference change (the error coordinates jump); the gain is kept."""

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Simulator interface: the MPC sees only the estimate (``x`` is ignored)."""
        return self.step(k, t, xhat)

    def step(self, k: int, t: float, xhat: np.ndarray) -> np.ndarray:
        """One sample: return the saturated input u(k) (N m) and compute F(k).

        Parameters
        ----------
        k : int
            Sample index.
        t : float
            Time (s).
        xhat : ndarray (n,)
            Estimated error state at ``t`` (physical units).
        """
        xhat = np.asarray(xhat, dtype=float).reshape(-1)
        if not np.all(np.isfinite(xhat)):
            u = np.zeros(self.model.m)
            self.records.append(MPCStepRecord(k, t, Branch.NAN_GUARD, "", 0, np.nan, 0, 0.0, np.nan,
                                              np.nan, np.nan, False, np.nan, 0.0,
                                              tuple(self.F[0])))
            return u
        u_unsat = self.F @ xhat
        u = np.clip(u_unsat, -self.u_max, self.u_max)
        xs = self.scaling.x_to_scaled(xhat)
        Fs_prev = self.scaling.F_to_scaled(self.F)

        if self.gain_hold and self._Qs_prev_inv is not None:
            if float(xs @ self._Qs_prev_inv @ xs) <= 1.0:
                self.records.append(MPCStepRecord(k, t, Branch.HELD, "", 0, np.nan, 0, 0.0, np.nan,
                                                  np.nan, np.nan, False, float(u_unsat[0]),
                                                  float(u[0]), tuple(self.F[0])))
                return u

        self.problem_log.append((xs.copy(), Fs_prev.copy()))
        total = 0.0
        status, iters, viol = "", 0, np.nan
        for attempt, (alpha, prob, solver) in enumerate(self._attempts, start=1):
            raw = solver.solve(xs, Fs_prev)
            total += raw.solve_time_s
            status, iters = str(raw.status), raw.iterations
            if raw.status is SolverStatus.TIME_LIMIT:
                break  # the step's time budget is spent: keep F(k-1), no retry
            if not raw.solved:
                continue
            check = verify(prob, xs, Fs_prev, raw.z, self.tol)
            viol = check.max_violation
            if not check.ok:
                status = f"unverified: {check.reason}"
                continue
            Fs = gain_from_solution(prob, raw.z)
            F_new = self.scaling.F_to_physical(Fs)
            if not np.all(np.isfinite(F_new)):
                status = "unverified: non-finite gain"
                continue
            Qs, _, _, gamma_s, beta = prob.unpack(raw.z)
            self.F = F_new
            self._Qs_prev_inv = np.linalg.inv(Qs)
            self.records.append(MPCStepRecord(
                k, t, Branch.SOLVED, status, attempt, alpha, iters, 1e3 * total,
                prob.scaling.gamma_to_physical(gamma_s), beta, viol,
                check.active("(50)"), float(u_unsat[0]), float(u[0]),
                tuple(self.F[0])))
            return u
        self.records.append(MPCStepRecord(k, t, Branch.FALLBACK, status, attempt, np.nan,
                                          iters, 1e3 * total, np.nan, np.nan, viol, False,
                                          float(u_unsat[0]), float(u[0]), tuple(self.F[0])))
        return u
