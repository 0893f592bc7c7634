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
reaches the actuator: a non-finite estimate gives ``u = 0`` and is counted as well. The solvers
report only numerical failures as statuses; any other exception in the computation of F(k) is a
bug: it is caught once, in :meth:`LPVMPCController.step` (the car keeps F(k-1)), recorded as
``internal_error``, counted (``mpc_internal_error_steps``) and warned about at the end of the
run, and re-raised in strict mode (``CAMT_MPC_STRICT=1``, set by the test suite).
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, replace

import numpy as np

from camt_mpc.errors import strict_mode
from camt_mpc.model.lpv import PolytopicErrorModel
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings, real_array
from camt_mpc.online.radius import RadiusBound
from camt_mpc.online.solvers import DEFAULT_SOLVER, OnlineSolver, SolverStatus, make_solver
from camt_mpc.online.tiebreak import DEFAULT_REL_GAP, AnalyticCentre, minimum_tolerances
from camt_mpc.online.verify import Verifier, gain_from_solution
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
    INITIAL = "initial"
    """k = 0 with the estimate still at the origin: no information yet, F(0) = F(-1)."""
    INTERNAL_ERROR = "internal_error"
    """An unexpected exception (a bug, not a numerical failure) in the sample's computation:
    F(k) = F(k-1), counted apart from the fallbacks and warned about at the end of the run;
    re-raised in strict mode (:func:`camt_mpc.errors.strict_mode`, on in the test suite)."""


@dataclass
class Attempt:
    """One rung of the retry ladder: the problem at one alpha and what solves and checks it."""

    alpha: float
    prob: OnlineProblem
    solver: OnlineSolver
    centre: object | None
    """The tie-break (:class:`~camt_mpc.online.tiebreak.AnalyticCentre` or the CVXPY one)."""
    verifier: Verifier
    radius: RadiusBound | None = None
    """The perturbation-radius bound (R) of :mod:`camt_mpc.online.radius` for ``prob``."""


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
        :class:`~camt_mpc.online.solvers.SolverStatus` of the last minimum-gamma attempt, or
        ``"unverified: <reason>"`` when its point failed the verification (``""`` without a solve).
    attempts : int
        Solve attempts made (0 without a solve).
    alpha : float
        alpha of the accepted solve (nan otherwise).
    iterations : int
        Solver iterations of the last minimum-gamma attempt.
    solve_time_ms : float
        Wall time of all attempts and of the tie-break (ms): the online computation of the sample.
    gamma : float
        Physical cost bound of the applied point (the tie-break's, within ``(1 + delta)`` of
        ``gamma_min``; nan without an accepted solve).
    gamma_min : float
        Minimum gamma of the accepted attempt (physical).
    beta : float
        beta of the applied point (nan otherwise).
    max_violation : float
        Relative LMI violation of the applied point (nan when none).
    coupling_active : bool
        Whether (50) was active (min eig < 1e-6 relative) at the applied point.
    tie_break : str
        ``"centre"`` (the analytic centre was applied), ``"failed: <why>"`` (the minimum-gamma
        point was applied instead, counted), ``"off"`` or ``""`` without a solve.
    tie_break_iterations : int
        Newton (or Clarabel) iterations of the tie-break.
    ipm_iterations_total : int
        Interior-point iterations of every minimum-gamma attempt of the sample (warm, cold
        retries, restarts, alpha retries): with ``tie_break_iterations`` the load-independent
        measure of the sample's work (:mod:`camt_mpc.study.compute_cost`, claim S1-8).
    cpu_time_ms : float
        Thread CPU time of the sample's online computation (ms; information: less sensitive
        to other processes than ``solve_time_ms`` but not independent of them).
    lmi_margin : float
        Relative margin of the applied point: ``min_b lambda_min(G_b) / max(1, ||G_b||)`` over
        the blocks of (15)-(18)+(50) (:attr:`Verification.min_margin`; nan without a point).
    lmi_radius : float
        Guaranteed lower bound (R) of :mod:`camt_mpc.online.radius` on the relative change of
        the vertex matrices (A_l, B) for which the applied (Q, Y, ...) stays feasible (nan
        without a point).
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
    gamma_min: float = float("nan")
    tie_break: str = ""
    tie_break_iterations: int = 0
    ipm_iterations_total: int = 0
    cpu_time_ms: float = float("nan")
    lmi_margin: float = float("nan")
    lmi_radius: float = float("nan")


class LPVMPCController:
    """Observer-based one-step-ahead robust LPV-MPC (Theorem 1 + (50)), the proposed controller.

    At every sample: minimum gamma of (15)-(18)+(50) (retried with alpha/2, alpha/4), then the
    tie-break (the analytic centre of the points within ``(1 + tie_break)`` of the minimum,
    :mod:`camt_mpc.online.tiebreak`), each point verified in numpy before its gain is used.

    Parameters
    ----------
    model : PolytopicErrorModel
        Continuous-time polytopic error model (for (50) and, via Euler, (16)-(17)).
    settings : OnlineProblemSettings
        Problem tuning (alpha here is the first attempt's alpha).
    solver : str
        Online solver name (:data:`camt_mpc.online.solvers.SOLVER_NAMES`). The tie-break is solved
        by CVXPY for ``"reference"`` and by the numba Newton method otherwise.
    alpha_retries : int
        Retries with halved alpha before falling back.
    gain_hold : bool
        Shortcut, off by default: hold F while the estimate is inside the previous terminal
        ellipsoid (the previous point stays feasible), which turns the MPC into a
        piecewise-constant gain.
    time_budget_s : float, optional
        Per-solve time budget (s).
    tol : Tolerances
    F_init : ndarray, optional
        F(-1) (physical). Default: the controller's own tie-broken gain at the state-scale point
        ``x = S 1`` (the error magnitudes the scaling is built for, about x~(0) of the paper's
        scenarios) with F_prev = 0: moderate, and stabilising at every vertex by (16)
        (:meth:`initial_gain`); 0 if that problem has no verified solution.
    tie_break : float or None
        delta of the tie-break (> 0); ``None`` applies the minimum-gamma point as returned.
    """

    name = "proposed"
    estimator = "lpv-observer (28)"

    def __init__(self, model: PolytopicErrorModel, settings: OnlineProblemSettings,
                 solver: str = DEFAULT_SOLVER, alpha_retries: int = 2, gain_hold: bool = False,
                 time_budget_s: float | None = None, tol: Tolerances = DEFAULT_TOLERANCES,
                 F_init: np.ndarray | None = None,
                 tie_break: float | None = DEFAULT_REL_GAP) -> None:
        self.model = model
        self.settings = settings
        self.tol = tol
        self.gain_hold = gain_hold
        self.solver_name = solver
        self.tie_break = tie_break
        self.period_s = settings.T
        self.u_max = np.asarray(settings.u_max, dtype=float)
        self._attempts: list[Attempt] = []
        alpha = settings.alpha
        t0 = time.perf_counter()
        # gamma* only sets the tie-break level: computed to tol.gamma_star_rel_tol; a
        # within-radius certificate is never strengthened (both verdicts mean "next rung")
        tol_min = tol if tie_break is None else minimum_tolerances(tol)
        tol_min = replace(tol_min, ipm=replace(tol_min.ipm, strengthen_certificates=False))
        #: first-call times (ms) measured by the warmups of every kernel the loop uses (the
        #: solver of each alpha rung, its tie-break, its verifier), before the loop starts
        self.warmup_ms = {"solver": 0.0, "tie_break": 0.0, "verifier": 0.0}
        for _ in range(alpha_retries + 1):
            prob = OnlineProblem.from_model(model, replace(settings, alpha=alpha))
            slv = make_solver(solver, prob, tol_min, time_budget_s)
            self.warmup_ms["solver"] += float(slv.warmup())
            slv.reset()
            t_c = time.perf_counter()
            centre = self._make_centre(prob)
            self.warmup_ms["tie_break"] += 1e3 * (time.perf_counter() - t_c)
            ver = Verifier(prob, tol)
            self.warmup_ms["verifier"] += ver.first_call_ms
            self._attempts.append(Attempt(alpha, prob, slv, centre, ver, RadiusBound(prob)))
            alpha = alpha / 2
        self.setup_time_s = time.perf_counter() - t0
        """Wall time (s) of building and warming up the solvers (compile/cache load, CVXPY
        canonicalisation), spent before the loop starts and not counted as solve time."""
        self.scaling = self._attempts[0].prob.scaling
        self._F0 = np.zeros((model.m, model.n))
        self.reset()
        if F_init is None:
            self._F0 = self.initial_gain()
        else:
            self._F0 = np.atleast_2d(np.asarray(F_init, dtype=float))
        self.reset()

    def initial_gain(self) -> np.ndarray:
        """F(-1): the tie-broken gain of the problem at ``xs = (1, ..., 1)`` (``x = S 1``),
        ``F_prev = 0`` (see ``F_init``); 0 when it has no verified solution."""
        self.reset()
        xs = np.ones(self.model.n)
        self._solve(0, 0.0, xs, np.zeros((self.model.m, self.model.n)), np.zeros(1), np.zeros(1))
        ok = self.records and self.records[-1].branch == Branch.SOLVED
        for att in self._attempts:      # its centre: the tie-break's warm start after reset()
            if att.centre is not None:
                att.centre.keep_as_home()
        return self.F.copy() if ok else np.zeros((self.model.m, self.model.n))

    def _make_centre(self, prob: OnlineProblem):
        if self.tie_break is None:
            return None
        if self.solver_name == "reference":
            from camt_mpc.online.solvers.reference import CvxpyAnalyticCentre

            return CvxpyAnalyticCentre(prob, self.tie_break, self.tol)
        centre = AnalyticCentre(prob, self.tie_break, tol=self.tol)
        centre.warmup()
        return centre

    @property
    def F_init(self) -> np.ndarray:
        """F(-1) (physical, u = +F x): the gain applied until the first solve."""
        return self._F0.copy()

    @property
    def problem(self) -> OnlineProblem:
        """The first-attempt (nominal alpha) problem."""
        return self._attempts[0].prob

    def reset(self) -> None:
        """Forget the gain history (F(-1) = F_init, no previous ellipsoid, cold solvers)."""
        self.F = self._F0.copy()
        self._Qs_prev_inv: np.ndarray | None = None
        self._last_centre: np.ndarray | None = None
        self.records: list[MPCStepRecord] = []
        self.problem_log: list[tuple[np.ndarray, np.ndarray]] = []
        for att in self._attempts:
            att.solver.reset()
            if att.centre is not None:
                att.centre.reset()

    def shift_reference(self, dx: np.ndarray) -> None:
        """Hook for a reference change (the error coordinates jump); the gain is kept."""

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Simulator interface: the MPC sees only the estimate (``x`` is ignored)."""
        return self.step(k, t, xhat)

    def _record(self, k: int, t: float, branch: Branch, u_unsat: np.ndarray, u: np.ndarray,
                **kw) -> None:
        fields = {"status": "", "attempts": 0, "alpha": np.nan, "iterations": 0,
                  "solve_time_ms": 0.0, "gamma": np.nan, "gamma_min": np.nan, "beta": np.nan,
                  "max_violation": np.nan, "coupling_active": False, "tie_break": "",
                  "tie_break_iterations": 0, "ipm_iterations_total": 0,
                  "cpu_time_ms": np.nan, "lmi_margin": np.nan, "lmi_radius": np.nan}
        fields.update(kw)
        self.records.append(MPCStepRecord(k=k, t=t, branch=branch, u_unsat=float(u_unsat[0]),
                                          u=float(u[0]), F=tuple(self.F[0]), **fields))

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
        xhat = real_array("xhat", xhat, 1)
        if not np.isfinite(xhat).all():
            u = np.zeros(self.model.m)
            self._record(k, t, Branch.NAN_GUARD, np.array([np.nan]), u)
            return u
        u_unsat = self.F @ xhat
        u = np.minimum(np.maximum(u_unsat, -self.u_max), self.u_max)   # np.clip, cheaper
        if k == 0 and not np.any(xhat):
            self._record(k, t, Branch.INITIAL, u_unsat, u)
            return u
        xs = self.scaling.x_to_scaled(xhat)
        Fs_prev = self.scaling.F_to_scaled(self.F)
        if self.gain_hold and self._Qs_prev_inv is not None:
            if float(xs @ self._Qs_prev_inv @ xs) <= 1.0:
                self._record(k, t, Branch.HELD, u_unsat, u)
                return u
        self.problem_log.append((xs.copy(), Fs_prev.copy()))
        try:
            self._solve(k, t, xs, Fs_prev, u_unsat, u)
        except Exception as err:  # noqa: BLE001 - the one last-resort catch of the loop
            if strict_mode():
                raise
            # the applied u came from the verified F(k-1); keep it, count the bug apart
            self._record(k, t, Branch.INTERNAL_ERROR, u_unsat, u,
                         status=f"internal_error: {type(err).__name__}: {err}"[:200])
        return u

    def _solve(self, k: int, t: float, xs: np.ndarray, Fs_prev: np.ndarray,
               u_unsat: np.ndarray, u: np.ndarray) -> None:
        total = 0.0
        status, iters, viol = "", 0, np.nan
        attempt = 0
        cpu0 = time.thread_time()
        n_ipm = 0
        for attempt, att in enumerate(self._attempts, start=1):
            alpha, prob = att.alpha, att.prob
            raw = att.solver.solve(xs, Fs_prev)
            total += raw.solve_time_s
            status, iters = str(raw.status), raw.iterations
            n_ipm += max(int(raw.iterations), 0)
            if raw.status is SolverStatus.TIME_LIMIT:
                break  # the step's time budget is spent: keep F(k-1), no retry
            if not raw.solved:
                continue
            z, check, tb, tb_iters, dt = self._applied_point(att, xs, Fs_prev, raw.z)
            total += dt
            viol = check.max_violation
            if z is None:
                status = f"unverified: {check.reason}"
                continue
            F_new = self.scaling.F_to_physical(gain_from_solution(prob, z))
            if not np.isfinite(F_new).all():
                status = "unverified: non-finite gain"
                continue
            self.F = F_new
            if self.gain_hold:
                self._Qs_prev_inv = np.linalg.inv(prob.unpack(z)[0])
            self._record(k, t, Branch.SOLVED, u_unsat, u, status=status, attempts=attempt,
                         alpha=alpha, iterations=iters, solve_time_ms=1e3 * total,
                         gamma=prob.scaling.gamma_to_physical(z[-2]),
                         gamma_min=prob.scaling.gamma_to_physical(raw.z[-2]),
                         beta=float(z[-1]), max_violation=check.max_violation,
                         coupling_active=check.active("(50)"), tie_break=tb,
                         tie_break_iterations=tb_iters, ipm_iterations_total=n_ipm,
                         cpu_time_ms=1e3 * (time.thread_time() - cpu0),
                         lmi_margin=check.min_margin,
                         lmi_radius=np.nan if att.radius is None else
                         att.radius.bound(xs, Fs_prev, z, check.min_eigs))
            return
        self._record(k, t, Branch.FALLBACK, u_unsat, u, status=status, attempts=attempt,
                     iterations=iters, solve_time_ms=1e3 * total, max_violation=viol,
                     ipm_iterations_total=n_ipm, cpu_time_ms=1e3 * (time.thread_time() - cpu0))

    def _applied_point(self, att: Attempt, xs, Fs_prev, z_star):
        """The point whose gain is applied, and its verification.

        The analytic centre of the near-optimal set when it converges, verifies and lies below
        the level ``(1 + delta) gamma*``; otherwise the minimum-gamma point if it verifies
        (a failed tie-break, counted); otherwise ``None``. Only the applied point's gain is used,
        so only the applied point must pass the check (the minimum-gamma point is checked when
        it is the one applied).
        """
        centre, why, iters, dt = att.centre, "off", 0, 0.0
        if centre is not None:
            sol = centre.solve(xs, Fs_prev, z_star, hint=self._last_centre)
            iters, dt = max(sol.iterations, 0), sol.solve_time_s
            if sol.solved:
                check = att.verifier.check(xs, Fs_prev, sol.z)
                level = (1.0 + centre.rel_gap) * z_star[-2]
                if check.ok and sol.z[-2] <= level * (1.0 + 1e-9):
                    self._last_centre = sol.z
                    return sol.z, check, "centre", iters, dt
                why = f"failed: {check.reason or 'gamma above the tie-break level'}"
            else:
                why = f"failed: {sol.detail or sol.status}"
        check = att.verifier.check(xs, Fs_prev, z_star)
        return (z_star if check.ok else None), check, why, iters, dt
