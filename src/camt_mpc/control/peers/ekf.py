"""Extended Kalman filter of the nonlinear drivetrain (2)-(3) from the measured wheel speed.

State ``s = [omega_m (rad/s), omega_w (rad/s), phi (rad), d (N m)]``: the absolute plant state and
an unknown additional road torque ``d`` (a random walk), so that the road load the filter assumes
is ``T_road = k_a,nom omega_w |omega_w| + w* + d``. ``d`` absorbs what the controller cannot
know: the aerodynamic change after t = 1 s (1.74 N m at 18 rad/s, 3.36 N m at 25 rad/s), grade
and rolling-resistance errors. The model is discretised with one RK4 step over the sample period
T and the input held (zero-order hold, as applied); its Jacobian is CasADi's exact derivative of
that RK4 step. Only the measurement ``y = omega_w`` is used.

Covariances (defaults; per sample, variances in the state's units squared)
------------------------------------------------------------------------
* ``R_ekf = (0.01 rad/s)^2``: a wheel-speed sensor of encoder class (the scenarios are
  noise-free; when ``simulation.noise_std`` is larger it is used instead, see
  :func:`default_covariances`).
* ``Q_ekf = T diag(q_m, q_w, q_phi, q_d)`` with ``q_d = (20 N m)^2/s``: the road-torque
  mismatch is the dominant model error and it steps by up to ~3.4 N m. ``d`` reaches the
  measurement only through the slow rigid-body acceleration ``d / J_eq`` (0.01 rad/s^2 per
  N m), so its estimate is slow unless its random walk is allowed to be fast: open loop
  (constant T_m, scenario 1 road), the error on ``d`` 0.5 s after the t = 1 s step is 0.73 N m
  with 5 N m/sqrt(s), 0.17 N m with 20 and 0.02 N m with 50 (noisier); 20 is the compromise.
  ``q_m = (1 rad/s)^2/s``, ``q_w = (0.05 rad/s)^2/s``, ``q_phi = (1e-4 rad)^2/s`` cover the
  one-step RK4 discretisation error (~1e-4 relative on the 43 rad/s torsional mode) and the
  motor-side friction uncertainty (c_m), which is not measured directly.
* ``P0 = diag(50^2, 5^2, 0.01^2, 10^2)``: the Bryson scales of the error state (the initial
  estimate is ``z*(0) + xhat(0)``, as far from the truth as for the LPV observer) and
  ``w_max = 10 N m`` for ``d``.

The update uses the Joseph form, so the covariance stays symmetric positive semidefinite; a
non-finite predicted state or covariance resets the filter to its prior (counted in
``reset_count``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import RoadConditions, VehicleParams


def casadi_rhs(vehicle: VehicleParams, road: RoadConditions) -> ca.Function:
    """``f(z, T_m, d) -> dz/dt`` of (2) with the road load ``k_a |w| w + w* + d`` (CasADi)."""
    v = vehicle
    z, Tm, d = ca.SX.sym("z", 3), ca.SX.sym("T_m"), ca.SX.sym("d")
    k_a, w_load = v.k_a(road), v.w_load(road)
    T_f = v.c_f * (z[0] / v.i - z[1]) + v.k_f * z[2]
    T_road = k_a * z[1] * ca.fabs(z[1]) + w_load + d
    dz = ca.vertcat((Tm - T_f / v.i - v.c_m * z[0]) / v.J_mg, (T_f - T_road) / v.J_v,
                    z[0] / v.i - z[1])
    return ca.Function("camt_rhs", [z, Tm, d], [dz])


def casadi_rk4_step(vehicle: VehicleParams, road: RoadConditions, T: float) -> ca.Function:
    """One RK4 step of length ``T`` (s): ``F(z, T_m, d) -> z(T)`` with T_m and d held."""
    f = casadi_rhs(vehicle, road)
    z, Tm, d = ca.SX.sym("z", 3), ca.SX.sym("T_m"), ca.SX.sym("d")
    k1 = f(z, Tm, d)
    k2 = f(z + 0.5 * T * k1, Tm, d)
    k3 = f(z + 0.5 * T * k2, Tm, d)
    k4 = f(z + T * k3, Tm, d)
    return ca.Function("camt_rk4", [z, Tm, d], [z + (T / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)])


def default_covariances(T: float, noise_std: float = 0.0
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Q_ekf, R_ekf, P0)`` of the module docstring for sample period ``T`` (s)."""
    Q = T * np.diag([1.0**2, 0.05**2, 1e-4**2, 20.0**2])
    R = np.array([[max(0.01, float(noise_std)) ** 2]])
    P0 = np.diag([50.0**2, 5.0**2, 0.01**2, 10.0**2])
    return Q, R, P0


class ExtendedKalmanFilter:
    """Discrete EKF of ``[omega_m, omega_w, phi, d]`` from ``y = omega_w`` (see module docstring).

    Parameters
    ----------
    vehicle : VehicleParams
        Nominal vehicle.
    road : RoadConditions
        Nominal road (the first segment): k_a and w* of the model.
    T : float
        Sample period (s).
    s0 : ndarray (4,)
        Initial estimate.
    Q, R, P0 : ndarray, optional
        Process (4x4), measurement (1x1) and initial (4x4) covariances; default
        :func:`default_covariances`.
    """

    def __init__(self, vehicle: VehicleParams, road: RoadConditions, T: float,
                 s0: np.ndarray, Q: np.ndarray | None = None, R: np.ndarray | None = None,
                 P0: np.ndarray | None = None) -> None:
        Qd, Rd, P0d = default_covariances(T)
        self.Q = np.asarray(Qd if Q is None else Q, dtype=float)
        self.R = np.asarray(Rd if R is None else R, dtype=float)
        self.P0 = np.asarray(P0d if P0 is None else P0, dtype=float)
        self.s0 = np.asarray(s0, dtype=float)
        for name, M, shape in (("Q_ekf", self.Q, (4, 4)), ("R_ekf", self.R, (1, 1)),
                               ("P0_ekf", self.P0, (4, 4))):
            if M.shape != shape or not np.all(np.isfinite(M)) \
                    or np.min(np.linalg.eigvalsh(0.5 * (M + M.T))) < 0:
                raise ConfigError(name, M.tolist(), f"a finite PSD matrix of shape {shape}")
        if self.s0.shape != (4,) or not np.all(np.isfinite(self.s0)):
            raise ConfigError("ekf.s0", self.s0.tolist(), "4 finite numbers")
        step = casadi_rk4_step(vehicle, road, T)
        s, Tm = ca.SX.sym("s", 4), ca.SX.sym("T_m")
        s_next = ca.vertcat(step(s[:3], Tm, s[3]), s[3])
        self._f = ca.Function("ekf_f", [s, Tm], [s_next, ca.jacobian(s_next, s)])
        self.H = np.array([[0.0, 1.0, 0.0, 0.0]])
        self.reset()

    def reset(self) -> None:
        """Back to the prior ``(s0, P0)``."""
        self.s = self.s0.copy()
        self.P = self.P0.copy()
        self.reset_count = 0

    def predict(self, T_m: float) -> None:
        """Propagate over one sample with the applied motor torque ``T_m`` (N m)."""
        s_next, F = self._f(self.s, T_m)
        s_next, F = np.asarray(s_next).ravel(), np.asarray(F)
        P = F @ self.P @ F.T + self.Q
        if not (np.all(np.isfinite(s_next)) and np.all(np.isfinite(P))):
            self.s, self.P = self.s0.copy(), self.P0.copy()
            self.reset_count += 1
            return
        self.s, self.P = s_next, 0.5 * (P + P.T)

    def update(self, y: float) -> None:
        """Measurement update with the wheel speed ``y`` (rad/s); a non-finite y is skipped."""
        if not np.isfinite(y):
            return
        H = self.H
        S = H @ self.P @ H.T + self.R
        K = self.P @ H.T / S[0, 0]
        self.s = self.s + K[:, 0] * (y - self.s[1])
        IKH = np.eye(4) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ self.R @ K.T
