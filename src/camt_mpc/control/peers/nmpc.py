"""Nonlinear MPC on the nonlinear drivetrain (2)-(3), multiple shooting, IPOPT, on an EKF.

At sample k the controller measures ``y = omega_w`` (it reads only ``x[1] + omega_w*``), runs
its :class:`~.ekf.ExtendedKalmanFilter` (predict with the torque it applied, update with y) and
solves, in Bryson-scaled error coordinates around the target ``(z_t, T_t)``
(``z = z_t + S xs``, ``T_m = T_t + u_max us``, ``S = diag(state_scale)``):

    min  sum_{j=1}^{N-1} rho^-2j xs_j' Ls xs_j + sum_{j<N} rho^-2j Rs us_j^2 + rho^-2N xs_N' Ps xs_N
    s.t. z_{j+1} = RK4_T(z_j, T_m,j, d),  z_0 = EKF estimate,
         |T_m,j - T_m*| <= u_max,   optionally |phi_j - phi_t| <= twist_bound (j >= 1)

* **Model**: the plant equations (2) with the nominal vehicle and the nominal road (first
  segment: nominal k_a and w*), plus the EKF's road-torque estimate d held over the horizon;
  one RK4 step per sample (``T = 0.01 s``: ``omega T = 0.43`` for the 43 rad/s torsional mode,
  well inside RK4's accuracy region).
* **Target**: the steady state (5) of the reference shifted by d (offset-free):
  ``phi_t = phi* + d/k_f``, ``T_t = T_m* + d/i``. ``offset_free=False`` uses ``d = 0``
  (targets ``z*``, ``T_m*`` exactly as the other controllers).
* **Weights**: the proposed MPC's L and R with the prescribed decay rate sigma of :mod:`.lqr`
  (the plain weights make the optimal rigid-body pole -0.22 1/s); the terminal weight is the
  weighted DARE solution of the exact (ZOH) linearisation at the box centre, the cost-to-go of
  the LQR peer, so the horizon only has to cover the nonlinear/saturated part.
* **Horizon**: N = 25 (0.25 s) by default: 1.7 periods of the torsional mode and longer than the
  saturated phase of scenario 1 (~0.13 s); the NLP has 100 variables. Measured on scenario 1
  (2 s): 5-7 ms CPU per sample for the whole law (EKF + NLP), 13-20 ms wall median on the
  shared, loaded 2-core machine (load average ~9).
* **Solver**: ``nlpsol("ipopt")`` built once in the constructor, with parameters
  ``[z_0, d, z_t, T_t]``; warm started from the previous solution shifted by one sample and
  its multipliers (``warm_start_init_point``, bound pushes 1e-6, ``mu_init = 1e-4``, adaptive
  mu: 1-3 iterations per sample after the first, against 8-9 cold; ``mumps_mem_percent = 5``
  avoids MUMPS' large default work-space allocation on every call). A
  solve is accepted only when ``stats()["success"]`` is true and ``return_status`` is
  ``Solve_Succeeded`` or ``Solved_To_Acceptable_Level`` and the point is finite; otherwise the
  previous plan shifted by one sample (or, when used up, the LQR gain on the EKF error
  estimate) is applied, saturated, and the step is counted (``fallback_count``,
  ``status_counts`` with IPOPT's own status strings, ``records`` with branch ``fallback`` and
  the common :class:`~camt_mpc.online.solvers.SolverStatus`, see :func:`ipopt_status`).
  ``ekf_log`` keeps ``(t, [x_hat (error state), d_hat])`` per sample: the simulator's
  estimation metrics are those of the LPV observer, not of this EKF.
"""

from __future__ import annotations

import math
import time
from collections import Counter

import casadi as ca
import numpy as np

from camt_mpc.control.mpc import Branch, MPCStepRecord
from camt_mpc.control.peers.ekf import ExtendedKalmanFilter, casadi_rk4_step
from camt_mpc.control.peers.lqr import decay_weighted_lqr
from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import PolytopicErrorModel, discretize_zoh, steady_state
from camt_mpc.model.params import RoadConditions, VehicleParams
from camt_mpc.online.solvers import SolverStatus

DEFAULT_HORIZON = 25
"""Default prediction horizon (samples); 0.25 s at T = 0.01 s (see the module docstring)."""

ACCEPTED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT return statuses whose point is used."""

_IPOPT_STATUS = {
    "Solve_Succeeded": SolverStatus.OPTIMAL,
    "Solved_To_Acceptable_Level": SolverStatus.OPTIMAL_INACCURATE,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolverStatus.MAX_ITER,
    "Maximum_CpuTime_Exceeded": SolverStatus.TIME_LIMIT,
    "Maximum_WallTime_Exceeded": SolverStatus.TIME_LIMIT,
}


def ipopt_status(return_status: str) -> SolverStatus:
    """The common :class:`SolverStatus` of an IPOPT ``return_status`` (anything unlisted --
    restoration failure, evaluation error, exception -- is a numerical error)."""
    return _IPOPT_STATUS.get(return_status, SolverStatus.NUMERICAL_ERROR)


class NonlinearMPC:
    """Multiple-shooting NMPC with an EKF (see the module docstring).

    Parameters
    ----------
    vehicle : VehicleParams
        Nominal vehicle.
    road : RoadConditions
        Nominal road (the scenario's first segment).
    model : PolytopicErrorModel
        Error model, for the terminal weight and the fallback gain.
    reference : object
        The scenario's reference (``.at(t)`` rad/s, ``.accel_at(t)`` rad/s^2).
    L_weight, R_weight : ndarray
        Stage weights on the error state and input (physical units).
    T : float
        Sample period (s).
    u_max : float
        Bound on ``T_m - T_m*`` (N m).
    state_scale : sequence of 3 float
        Bryson scales (rad/s, rad/s, rad).
    decay_rate : float
        Prescribed decay rate sigma (1/s).
    x0_estimate : ndarray (3,)
        Initial error-state estimate (the scenario's ``initial.estimate``).
    horizon : int
        N (samples).
    twist_bound : float, optional
        Bound on ``|phi - phi_t|`` (rad) over the predicted states, off by default.
    offset_free : bool
        Shift the target by the EKF's road-torque estimate.
    ekf_covariances : tuple of ndarray, optional
        ``(Q, R, P0)`` of the EKF; default :func:`~.ekf.default_covariances`.
    ipopt_options : dict, optional
        Overrides of the IPOPT options (e.g. ``{"max_iter": 1}``).
    """

    name = "nmpc"
    estimator = "ekf"
    solver_name = "ipopt"

    def __init__(self, vehicle: VehicleParams, road: RoadConditions,
                 model: PolytopicErrorModel, reference: object, L_weight: np.ndarray,
                 R_weight: np.ndarray, T: float, u_max: float,
                 state_scale: tuple[float, ...] | np.ndarray, decay_rate: float,
                 x0_estimate: np.ndarray, horizon: int = DEFAULT_HORIZON,
                 twist_bound: float | None = None, offset_free: bool = True,
                 ekf_covariances: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                 ipopt_options: dict | None = None) -> None:
        if int(horizon) != horizon or horizon < 1:
            raise ConfigError("nmpc.horizon", horizon, "an integer >= 1")
        if twist_bound is not None and not twist_bound > 0:
            raise ConfigError("nmpc.twist_bound", twist_bound, "None or a number > 0 (rad)")
        S = np.asarray(state_scale, dtype=float)
        if S.shape != (3,) or not np.all(S > 0):
            raise ConfigError("nmpc.state_scale", S.tolist(), "3 positive scales")
        self.vehicle, self.road, self.reference = vehicle, road, reference
        self.N, self.S = int(horizon), S
        self.period_s, self.u_max, self.decay_rate = float(T), float(u_max), float(decay_rate)
        self.twist_bound, self.offset_free = twist_bound, bool(offset_free)
        theta_mid = 0.5 * (np.asarray(model.box.lo) + np.asarray(model.box.hi))
        Ad, Bd = discretize_zoh(model.A(theta_mid), model.B, T)
        self.K_fallback, P_term = decay_weighted_lqr(Ad, Bd, L_weight, R_weight, T, decay_rate)
        t0 = time.perf_counter()
        self._build_nlp(L_weight, R_weight, P_term, ipopt_options or {})
        Q, R, P0 = ekf_covariances if ekf_covariances is not None else (None, None, None)
        ss0 = self._steady(0.0)
        s0 = np.concatenate([ss0.z + np.asarray(x0_estimate, dtype=float), [0.0]])
        self.ekf = ExtendedKalmanFilter(vehicle, road, T, s0, Q, R, P0)
        self.setup_time_s = time.perf_counter() - t0
        self.reset()

    def _steady(self, t: float):
        return steady_state(self.vehicle, self.road, float(self.reference.at(t)),
                            float(self.reference.accel_at(t)))

    def _build_nlp(self, L_weight: np.ndarray, R_weight: np.ndarray, P_term: np.ndarray,
                   ipopt_options: dict) -> None:
        """The NLP, once: decision ``[xs_1..xs_N, us_0..us_{N-1}]``, parameters
        ``[z_0 (3), d, z_t (3), T_t]``."""
        N, S, T = self.N, self.S, self.period_s
        step = casadi_rk4_step(self.vehicle, self.road, T)
        Xs, Us = ca.SX.sym("xs", 3, N), ca.SX.sym("us", 1, N)
        p = ca.SX.sym("p", 8)
        z0, d, zt, Tt = p[0:3], p[3], p[4:7], p[7]
        Sd = ca.DM(S)
        Ls = ca.DM(S[:, None] * L_weight * S[None, :])
        Ps = ca.DM(S[:, None] * P_term * S[None, :])
        Rs = float(self.u_max**2 * np.asarray(R_weight).item())
        rho2 = math.exp(-2.0 * self.decay_rate * T)
        cost, g = 0, []
        z = z0
        for j in range(N):
            Tm = Tt + self.u_max * Us[0, j]
            z_next = step(z, Tm, d)
            g.append((z_next - zt) / Sd - Xs[:, j])
            cost += rho2**-j * Rs * Us[0, j] ** 2
            xs = Xs[:, j]
            w = rho2 ** -(j + 1)
            cost += (w * ca.mtimes([xs.T, Ps, xs]) if j == N - 1
                     else w * ca.mtimes([xs.T, Ls, xs]))
            z = zt + Sd * xs
        wvar = ca.vertcat(ca.reshape(Xs, -1, 1), Us.T)
        opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                "ipopt.max_iter": 100, "ipopt.tol": 1e-6, "ipopt.acceptable_tol": 1e-4,
                "ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.mu_init": 1e-4,
                "ipopt.mu_strategy": "adaptive", "ipopt.mumps_mem_percent": 5}
        opts.update({f"ipopt.{k}": val for k, val in ipopt_options.items()})
        self._solver = ca.nlpsol("nmpc", "ipopt", {"x": wvar, "p": p, "f": cost,
                                                   "g": ca.vertcat(*g)}, opts)
        self._nw, self._ng = int(wvar.shape[0]), 3 * N

    def reset(self) -> None:
        """Back to the prior: EKF, plan, counters and records."""
        self.ekf.reset()
        self._w_prev: np.ndarray | None = None
        self._lam_g: np.ndarray | None = None
        self._lam_x: np.ndarray | None = None
        self._plan_age = 0
        self._Tm_applied: float | None = None
        self.fallback_count = 0
        self.nan_guard_count = 0
        self.status_counts: Counter[str] = Counter()
        self.records: list[MPCStepRecord] = []
        self.ekf_log: list[tuple[float, np.ndarray]] = []

    def shift_reference(self, dx: np.ndarray) -> None:
        """Re-express the stored plan in the new error coordinates (``xs <- xs - S^-1 dx``)."""
        if self._w_prev is not None:
            X = self._w_prev[:3 * self.N].reshape(self.N, 3) - (np.asarray(dx) / self.S)[None, :]
            self._w_prev = np.concatenate([X.reshape(-1), self._w_prev[3 * self.N:]])

    def _bounds(self, d: float) -> tuple[np.ndarray, np.ndarray]:
        """Box on the decision vector: ``|T_m - T_m*| <= u_max`` (``T_t = T_m* + d/i``) and
        the optional twist bound."""
        lbx, ubx = np.full(self._nw, -np.inf), np.full(self._nw, np.inf)
        shift = (d / self.vehicle.i) / self.u_max
        lbx[3 * self.N:], ubx[3 * self.N:] = -1.0 - shift, 1.0 - shift
        if self.twist_bound is not None:
            lbx[2:3 * self.N:3] = -self.twist_bound / self.S[2]
            ubx[2:3 * self.N:3] = self.twist_bound / self.S[2]
        return lbx, ubx

    def _warm(self) -> np.ndarray:
        if self._w_prev is None:
            return np.zeros(self._nw)
        N = self.N
        X = self._w_prev[:3 * N].reshape(N, 3)
        U = self._w_prev[3 * N:]
        return np.concatenate([np.vstack([X[1:], X[-1:]]).reshape(-1),
                               np.concatenate([U[1:], U[-1:]])])

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """EKF on the measurement ``x[1] + omega_w*``, then the NLP; returns ``T_m - T_m*``."""
        t0 = time.perf_counter()
        ss = self._steady(t)
        if self._Tm_applied is not None:
            self.ekf.predict(self._Tm_applied)
        self.ekf.update(float(x[1]) + ss.omega_w)
        s = self.ekf.s
        self.ekf_log.append((t, np.concatenate([s[:3] - ss.z, s[3:]])))
        if not np.all(np.isfinite(s)):
            self.nan_guard_count += 1
            self._Tm_applied = ss.T_m
            self._record(k, t, Branch.NAN_GUARD, "", 0, t0, 0.0, 0.0)
            return np.zeros(1)
        d = float(s[3]) if self.offset_free else 0.0
        zt = ss.z + np.array([0.0, 0.0, d / self.vehicle.k_f])
        Tt = ss.T_m + d / self.vehicle.i
        lbx, ubx = self._bounds(d)
        args = {"x0": np.clip(self._warm(), lbx, ubx), "p": np.concatenate([s[:3], [d], zt, [Tt]]),
                "lbx": lbx, "ubx": ubx, "lbg": 0.0, "ubg": 0.0}
        if self._lam_g is not None:
            args["lam_g0"], args["lam_x0"] = self._lam_g, self._lam_x
        try:
            sol = self._solver(**args)
            stats = self._solver.stats()
            status, ok = str(stats.get("return_status", "unknown")), bool(stats.get("success"))
            iters = int(stats.get("iter_count", 0))
            w = np.asarray(sol["x"], dtype=float).ravel()
        except RuntimeError as exc:                    # CasADi raises on evaluation errors
            status, ok, iters, w = f"error: {exc}"[:80], False, 0, np.full(self._nw, np.nan)
        self.status_counts[status] += 1
        if ok and status in ACCEPTED_STATUSES and np.all(np.isfinite(w)):
            self._w_prev, self._plan_age = w, 0
            self._lam_g = np.asarray(sol["lam_g"], dtype=float).ravel()
            self._lam_x = np.asarray(sol["lam_x"], dtype=float).ravel()
            us0 = float(np.clip(w[3 * self.N], lbx[3 * self.N], ubx[3 * self.N]))
            u_unsat = Tt + self.u_max * us0 - ss.T_m      # IPOPT relaxes bounds by ~1e-8
            branch = Branch.SOLVED
        else:
            self.fallback_count += 1
            self._lam_g = None
            self._plan_age += 1
            if self._w_prev is not None and self._plan_age < self.N:
                u_unsat = Tt + self.u_max * float(self._w_prev[3 * self.N + self._plan_age]) \
                    - ss.T_m
            else:
                u_unsat = float((self.K_fallback @ (s[:3] - zt))[0]) + Tt - ss.T_m
            branch = Branch.FALLBACK
        u = float(np.clip(u_unsat, -self.u_max, self.u_max)) if np.isfinite(u_unsat) else 0.0
        self._Tm_applied = ss.T_m + u
        self._record(k, t, branch, ipopt_status(status), iters, t0, u_unsat, u)
        return np.array([u])

    def _record(self, k: int, t: float, branch: Branch, status: str, iters: int, t0: float,
                u_unsat: float, u: float) -> None:
        nan = float("nan")
        self.records.append(MPCStepRecord(
            k=k, t=t, branch=branch, status=str(status), attempts=int(branch != Branch.NAN_GUARD),
            alpha=nan, iterations=iters, solve_time_ms=1e3 * (time.perf_counter() - t0),
            gamma=nan, beta=nan, max_violation=nan, coupling_active=False, u_unsat=u_unsat,
            u=u, F=()))
