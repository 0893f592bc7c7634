"""Sampled PI controller on the measured wheel-speed error: the industrial default peer.

A PI controller on the measured wheel-speed error y only (no observer), sampled every T, with
conditional-integration anti-windup. Its gains place the rigid-body closed-loop poles at natural
frequency ``omega_n`` and damping ``zeta``: ``J_eq = J_v + i^2 J_mg``,
``Kp = 2 zeta omega_n J_eq / i``, ``Ki = omega_n^2 J_eq / i``. Its integral action removes
steady offsets (grade, drag mismatch) that the proportional laws keep.
"""

from __future__ import annotations

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import VehicleParams


class SpeedPI:
    """Sampled PI on the wheel-speed error ``y = x2``: ``u = sat(-Kp y - Ki integral(y))``.

    Parameters
    ----------
    vehicle : VehicleParams
        For the pole-placement gains.
    T : float
        Sampling period (s).
    u_max : float
        Saturation bound (N m).
    omega_n : float
        Rigid-body closed-loop natural frequency (rad/s).
    zeta : float
        Its damping ratio (-).
    """

    name = "pi"
    estimator = None

    def __init__(self, vehicle: VehicleParams, T: float, u_max: float, omega_n: float = 2.0,
                 zeta: float = 0.9) -> None:
        if not (omega_n > 0 and zeta > 0):
            raise ConfigError("pi", (omega_n, zeta), "omega_n > 0 and zeta > 0")
        J_eq = vehicle.J_v + vehicle.i**2 * vehicle.J_mg
        self.Kp = 2.0 * zeta * omega_n * J_eq / vehicle.i
        self.Ki = omega_n**2 * J_eq / vehicle.i
        self.period_s = float(T)
        self.u_max = float(u_max)
        self.reset()

    def reset(self) -> None:
        """Clear the integrator."""
        self.integral = 0.0

    def shift_reference(self, dx: np.ndarray) -> None:
        """Keep the integrator (bumpless): only the error jumps."""

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """PI law on the measured ``y = x[1]``; integrates only while not saturated."""
        y = float(x[1])
        u_lin = -self.Kp * y - self.Ki * self.integral
        u = float(np.clip(u_lin, -self.u_max, self.u_max))
        if u == u_lin or np.sign(y) == np.sign(u_lin):   # anti-windup: conditional integration
            self.integral += self.period_s * y
        return np.array([u])
