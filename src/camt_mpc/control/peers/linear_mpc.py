"""Standard input-constrained linear MPC on the LPV-observer estimate, solved with OSQP.

At sample k, with the LPV-observer estimate ``xhat(k)`` (the proposed controller's information):

    min  sum_{j<N} rho^-2j (x_j' L x_j + u_j' R u_j) + rho^-2N x_N' P x_N
    s.t. x_0 = xhat(k),  x_{j+1} = Ad(theta_j) x_j + Bd u_j,  |u_j| <= u_max

and ``u(k) = u_0`` is applied at once (a QP of ~100 variables takes about a millisecond, the
same "computation << T" assumption the simulator makes for every sampled law).

* **Model**: the Euler LPV error model ``Ad(theta) = I + T A(theta)``, ``Bd = T B``. theta_0 is
  the observer's measured theta-hat (``LPVObserver.theta_hat(y, omega_w*)``); theta_j, j >= 1,
  is the same map applied to the wheel-speed error the previous plan predicted (an LTV
  prediction; with ``ltv=False`` theta is frozen at theta-hat over the horizon).
* **Weights**: the proposed MPC's L and R (``controller.L_weight_diag``, ``R_weight`` or
  ``1/u_max^2``) with the prescribed decay rate sigma of :mod:`.lqr` (``rho = exp(-sigma T)``;
  with the plain weights the optimal rigid-body pole is -0.22 1/s, see that module). The
  terminal weight P solves the weighted DARE at the box centre (theta moves ``Ad`` by at most
  ``T |theta| / J_v = 6e-5``), so in the unconstrained case the MPC *is* the LQR peer, and the
  difference between the two is exactly the constraint handling.
* **Horizon**: N = 30 (0.3 s) by default: it spans two periods of the torsional mode (43 rad/s,
  0.146 s) and one time constant of the slowest mode sigma allows (1/2.92 = 0.34 s), and it is
  longer than the saturated phase of scenario 1 (~0.13 s), beyond which the terminal LQR cost
  is exact.
* **QP**: sparse formulation in Bryson-scaled variables (``x = S xs``, ``u = u_max us``,
  ``S = diag(state_scale)``; the scaled stage weights are near identity, where L spans 1e-4 to
  1e4 in physical units). Set up once; per sample only ``l, u`` (x_0) and the theta entries of
  ``Ax`` are updated in place, warm started from the shifted previous solution. Tolerances
  ``eps_abs = eps_rel = 1e-4`` in scaled units (5e-4 rad/s, 0.01 N m) with polishing: at 1e-6
  ADMM needed ~1000 iterations per sample (14 ms) near the origin for no visible change in the
  response (IAE equal to 5 digits); at 1e-4 it needs ~30 (median ~1 ms).
* **Status**: only ``OSQP_SOLVED`` is accepted. Any other status (inaccurate, infeasible, max
  iterations, time limit, non-finite) falls back to the previous plan shifted by one sample, or,
  when it is used up, to the LQR gain ``K_fallback xhat``; the result is saturated, and the step
  is counted (``fallback_count``, ``status_counts``) and recorded in ``records``
  (:class:`~camt_mpc.control.mpc.MPCStepRecord`, branch ``fallback``). A non-finite estimate
  gives ``u = 0`` (branch ``nan_guard``).
"""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
import osqp
import scipy.sparse as sp

from camt_mpc.control.mpc import Branch, MPCStepRecord
from camt_mpc.control.observer import LPVObserver
from camt_mpc.control.peers.lqr import decay_weighted_lqr
from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import PolytopicErrorModel, discretize_euler
from camt_mpc.online.solvers import SolverStatus

DEFAULT_HORIZON = 30
"""Default prediction horizon (samples); 0.3 s at T = 0.01 s (see the module docstring)."""

_OSQP_STATUS = {
    osqp.SolverStatus.OSQP_SOLVED: SolverStatus.OPTIMAL,
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE: SolverStatus.OPTIMAL_INACCURATE,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE: SolverStatus.INFEASIBLE,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE: SolverStatus.INFEASIBLE,
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE: SolverStatus.INFEASIBLE,
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE_INACCURATE: SolverStatus.INFEASIBLE,
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED: SolverStatus.MAX_ITER,
    osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED: SolverStatus.TIME_LIMIT,
}


def osqp_status(status_val: int) -> SolverStatus:
    """The common :class:`SolverStatus` of an OSQP ``info.status_val`` (anything unlisted --
    non-convex, interrupted, unsolved -- is a numerical error)."""
    try:
        return _OSQP_STATUS.get(osqp.SolverStatus(status_val), SolverStatus.NUMERICAL_ERROR)
    except ValueError:
        return SolverStatus.NUMERICAL_ERROR


class LinearMPC:
    """Input-constrained linear MPC on the Euler LPV error model, OSQP (see the module docstring).

    Parameters
    ----------
    model : PolytopicErrorModel
        Continuous-time error model (A(theta), B).
    observer : LPVObserver
        For theta-hat (its nominal k_a and box).
    reference : object
        The scenario's reference (``.at(t)`` gives omega_w* in rad/s), for theta-hat.
    L_weight, R_weight : ndarray
        Stage weights (physical units), the proposed MPC's.
    T : float
        Sampling period (s).
    u_max : float
        Input bound on ``u = T_m - T_m*`` (N m).
    state_scale : sequence of 3 float
        Bryson scales of x (rad/s, rad/s, rad) for the scaled QP.
    decay_rate : float
        Prescribed decay rate sigma (1/s) of the weighting and of the terminal DARE.
    horizon : int
        N (samples).
    ltv : bool
        Predict theta along the previous plan (True) or freeze it at theta-hat.
    osqp_settings : dict, optional
        Overrides of the OSQP settings (``eps_abs``, ``max_iter``...).
    """

    name = "linear-mpc"
    estimator = "lpv-observer (28)"
    solver_name = "osqp"

    def __init__(self, model: PolytopicErrorModel, observer: LPVObserver, reference: object,
                 L_weight: np.ndarray, R_weight: np.ndarray, T: float, u_max: float,
                 state_scale: tuple[float, ...] | np.ndarray, decay_rate: float,
                 horizon: int = DEFAULT_HORIZON, ltv: bool = True,
                 osqp_settings: dict | None = None) -> None:
        if int(horizon) != horizon or horizon < 1:
            raise ConfigError("linear-mpc.horizon", horizon, "an integer >= 1")
        S = np.asarray(state_scale, dtype=float)
        if S.shape != (model.n,) or not np.all(S > 0):
            raise ConfigError("linear-mpc.state_scale", S.tolist(), "3 positive scales")
        self.model, self.observer, self.reference = model, observer, reference
        self.N, self.ltv = int(horizon), bool(ltv)
        self.period_s, self.u_max, self.decay_rate = float(T), float(u_max), float(decay_rate)
        n, N = model.n, self.N
        theta_mid = 0.5 * (np.asarray(model.box.lo) + np.asarray(model.box.hi))
        Ad, Bd = discretize_euler(model.A(theta_mid), model.B, T)
        self.K_fallback, P_term = decay_weighted_lqr(Ad, Bd, L_weight, R_weight, T, decay_rate)
        self._S, self._Sinv = S, 1.0 / S
        self._a22_0 = self._ad_scaled(0.0)[1, 1]
        self._a22_slope = self._ad_scaled(1.0)[1, 1] - self._a22_0
        self._Bs = (self._Sinv[:, None] * Bd) * self.u_max       # scaled input matrix
        # --- cost: blkdiag(rho^-2j Ls, rho^-2N Ps, rho^-2j Rs), scaled units
        rho2 = math.exp(-2.0 * decay_rate * T)
        Ls = S[:, None] * L_weight * S[None, :]
        Rs = self.u_max**2 * np.asarray(R_weight, dtype=float)
        Ps = S[:, None] * P_term * S[None, :]
        blocks = [Ls * rho2**-j for j in range(N)] + [Ps * rho2**-N]
        blocks += [Rs * rho2**-j for j in range(N)]
        Pqp = sp.block_diag(blocks, format="csc")
        # --- constraints: dynamics (equalities) and |us| <= 1
        self._nx, self._nu = n * (N + 1), N
        Aeq, self._a22_idx = self._dynamics_matrix(np.full(N, theta_mid[0]))
        Aineq = sp.hstack([sp.csc_matrix((N, self._nx)), sp.eye(N)], format="csc")
        Aqp = sp.vstack([Aeq, Aineq], format="csc")
        Aqp.sort_indices()
        self._Aqp = Aqp
        self._a22_data_idx = self._data_index(Aqp, self._a22_idx)
        self._l = np.concatenate([np.zeros(self._nx), -np.ones(N)])
        self._u = np.concatenate([np.zeros(self._nx), np.ones(N)])
        settings = dict(verbose=False, eps_abs=1e-4, eps_rel=1e-4, max_iter=4000,
                        polishing=True, warm_starting=True, check_termination=10)
        settings.update(osqp_settings or {})
        self._solver = osqp.OSQP()
        t0 = time.perf_counter()
        self._solver.setup(P=sp.triu(Pqp, format="csc"), q=np.zeros(self._nx + N), A=Aqp,
                           l=self._l, u=self._u, **settings)
        self.setup_time_s = time.perf_counter() - t0
        self.reset()

    # ------------------------------------------------------------------ construction helpers
    def _ad_scaled(self, theta: float) -> np.ndarray:
        """Scaled Euler matrix ``S^-1 (I + T A(theta)) S``."""
        Ad = np.eye(self.model.n) + self.period_s * self.model.A(theta)
        return self._Sinv[:, None] * Ad * self._S[None, :]

    def _dynamics_matrix(self, thetas: np.ndarray) -> tuple[sp.csc_matrix, list]:
        """Equality block ``[-I at x_0; Ad_j x_j - x_{j+1} + Bs u_j = 0]`` and the (row, col) of
        every theta-dependent entry."""
        n, N = self.model.n, self.N
        rows, cols, vals, idx = [], [], [], []
        for r in range(self._nx):
            rows.append(r), cols.append(r), vals.append(-1.0)
        for j in range(N):
            Ad = self._ad_scaled(float(thetas[j]))
            for a in range(n):
                for b in range(n):
                    rows.append(n * (j + 1) + a), cols.append(n * j + b), vals.append(Ad[a, b])
                rows.append(n * (j + 1) + a), cols.append(self._nx + j)
                vals.append(self._Bs[a, 0])
            idx.append((n * (j + 1) + 1, n * j + 1))
        M = sp.csc_matrix((vals, (rows, cols)), shape=(self._nx, self._nx + N))
        M.eliminate_zeros()
        return M, idx

    @staticmethod
    def _data_index(M: sp.csc_matrix, entries: list) -> np.ndarray:
        """Positions in ``M.data`` (CSC, sorted) of the given (row, col) entries."""
        out = []
        for r, c in entries:
            lo, hi = M.indptr[c], M.indptr[c + 1]
            pos = lo + int(np.searchsorted(M.indices[lo:hi], r))
            if pos >= hi or M.indices[pos] != r:
                raise ConfigError("linear-mpc", (r, c), "a structural non-zero of A")
            out.append(pos)
        return np.asarray(out, dtype=np.int64)

    # ------------------------------------------------------------------ controller interface
    def reset(self) -> None:
        """Forget the plan, the counters and the records."""
        self._plan_u: np.ndarray | None = None     # scaled inputs of the last accepted plan
        self._plan_x: np.ndarray | None = None     # physical predicted states (N+1, n)
        self._plan_age = 0
        self._sol_x: np.ndarray | None = None
        self._sol_y: np.ndarray | None = None
        self.fallback_count = 0
        self.nan_guard_count = 0
        self.status_counts: Counter[str] = Counter()
        self.records: list[MPCStepRecord] = []

    def shift_reference(self, dx: np.ndarray) -> None:
        """Move the stored predicted states with the error coordinates (``x <- x - dx``)."""
        if self._plan_x is not None:
            self._plan_x = self._plan_x - np.asarray(dx)[None, :]
            self._sol_x = None                      # the warm start no longer matches x_0

    def _thetas(self, y: float, w_ref: float) -> np.ndarray:
        """theta_j over the horizon (N m s/rad): theta-hat, then the previous plan's x2
        (the observer's map ``clip(k_a,nom (2 omega_w* + x2))``, vectorised)."""
        x2 = np.full(self.N, y)
        if self.ltv and self._plan_x is not None:
            pred = self._plan_x[1 + self._plan_age:, 1][:self.N - 1]
            x2[1:1 + len(pred)] = pred
        box = self.model.box
        return np.clip(self.observer.k_a_nominal * (2.0 * w_ref + x2), box.lo[0], box.hi[0])

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Solve the QP from ``xhat`` (error state) and return the saturated ``u_0`` (N m)."""
        t0 = time.perf_counter()
        if not np.all(np.isfinite(xhat)):
            self.nan_guard_count += 1
            self._record(k, t, Branch.NAN_GUARD, "", 0, t0, 0.0, 0.0)
            return np.zeros(1)
        n = self.model.n
        w_ref = float(self.reference.at(t))
        thetas = self._thetas(float(x[1]), w_ref)
        a22 = self._a22_0 + self._a22_slope * thetas       # Ad[1, 1] is affine in theta
        xs0 = self._Sinv * xhat
        self._l[:n], self._u[:n] = -xs0, -xs0
        self._solver.update(l=self._l, u=self._u, Ax=a22, Ax_idx=self._a22_data_idx)
        if self._sol_x is not None:
            self._solver.warm_start(x=self._sol_x, y=self._sol_y)
        res = self._solver.solve(raise_error=False)
        status = osqp_status(res.info.status_val)
        self.status_counts[str(status)] += 1
        sol = np.asarray(res.x, dtype=float) if res.x is not None else np.full(1, np.nan)
        if status == SolverStatus.OPTIMAL and sol.size == self._nx + self.N \
                and np.all(np.isfinite(sol)):
            us = np.clip(sol[self._nx:], -1.0, 1.0)
            self._plan_u, self._plan_age = us, 0
            self._plan_x = (sol[:self._nx].reshape(self.N + 1, -1)) * self._S[None, :]
            self._warm(sol, np.asarray(res.y, dtype=float))
            u = float(us[0]) * self.u_max
            self._record(k, t, Branch.SOLVED, status, res.info.iter, t0, u, u)
            return np.array([u])
        self.fallback_count += 1
        self._sol_x = None
        self._plan_age += 1
        if self._plan_u is not None and self._plan_age < self.N:
            u_unsat = float(self._plan_u[self._plan_age]) * self.u_max
        else:
            u_unsat = float((self.K_fallback @ xhat)[0])
        u = float(np.clip(u_unsat, -self.u_max, self.u_max))
        self._record(k, t, Branch.FALLBACK, status, res.info.iter, t0, u_unsat, u)
        return np.array([u])

    def _warm(self, sol: np.ndarray, dual: np.ndarray) -> None:
        """Shift the accepted primal (and keep the dual) as the next warm start."""
        n, N = self.model.n, self.N
        xs = sol[:self._nx].reshape(N + 1, n)
        xs = np.vstack([xs[1:], xs[-1:]])
        us = np.concatenate([sol[self._nx + 1:], sol[-1:]])
        self._sol_x = np.concatenate([xs.reshape(-1), us])
        self._sol_y = dual if np.all(np.isfinite(dual)) else None

    def _record(self, k: int, t: float, branch: Branch, status: str, iters: int, t0: float,
                u_unsat: float, u: float) -> None:
        nan = float("nan")
        self.records.append(MPCStepRecord(
            k=k, t=t, branch=branch, status=str(status), attempts=int(branch != Branch.NAN_GUARD),
            alpha=nan, iterations=int(iters), solve_time_ms=1e3 * (time.perf_counter() - t0),
            gamma=nan, beta=nan, max_violation=nan, coupling_active=False, u_unsat=u_unsat,
            u=u, F=()))
