"""Delay-aware variant of the proposed MPC: the estimate is predicted over the known delay.

With a CAN-like link (docs/driveline.md section 4) the measurement the observer runs on is
``age`` seconds old and the command computed at ``t`` reaches the inverter at ``t + d_c``. The
law of the proposed controller acts on the state it is given; this variant gives it the state
predicted to the instant its command will act:

    x_pred = x(t + d_c)  from  x(t - age) := xhat(t)
    over [t - age, t + d_c]:  x' = A(thetahat) x + B u_inv(s)        (error model (6)-(7))

integrated exactly per segment (zero-order hold, matrix exponential of ``[[A, B], [0, 0]]``),
where ``u_inv(s)`` is the input the inverter holds at ``s``: the last command sent at ``t_j``
with ``t_j + d_c <= s`` (the controller's own command history and the known fixed delay; a lost
frame is not known to the sender). ``thetahat = clip(k_a,nom (2 omega_w* + y))`` as in the
observer. The MPC (Theorem 1 + (50), verified a posteriori at every sample, retries and
fallback unchanged) then computes ``u(k)`` and ``F(k)`` at ``x_pred``: the certificate is the
same as the plain controller's, for the predicted state; the prediction itself is an open-loop
model step (not covered by the certificate). Jitter is not known to the controller and is not
predicted.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import expm

from camt_mpc.model.lpv import theta_hat_clipped


class DelayAwareMPC:
    """The proposed MPC on the estimate predicted over the measurement age and command delay.

    Parameters
    ----------
    mpc : LPVMPCController
        The plain proposed controller (built from the same scenario).
    k_a_nominal : float
        Aerodynamic coefficient of the observer (N m s^2/rad^2), for thetahat.
    """

    name = "proposed-delay"

    def __init__(self, mpc: Any, k_a_nominal: float) -> None:
        self.mpc = mpc
        self.model = mpc.model
        self.period_s = mpc.period_s
        self.u_max = mpc.u_max
        self.estimator = mpc.estimator
        self.solver_name = getattr(mpc, "solver_name", None)
        self.setup_time_s = getattr(mpc, "setup_time_s", None)
        self.k_a_nominal = float(k_a_nominal)
        self.reset()

    @property
    def records(self) -> list:
        """The plain MPC's per-sample records (the certificate of every sample)."""
        return self.mpc.records

    @property
    def problem_log(self) -> list:
        """The plain MPC's online problems."""
        return self.mpc.problem_log

    def reset(self) -> None:
        """Clear the MPC, the command history and the last measurement."""
        self.mpc.reset()
        self._history: list[tuple[float, np.ndarray]] = []
        self._meas = None
        self.predictions = 0

    def shift_reference(self, dx: np.ndarray) -> None:
        """Reference change: the MPC's and the history's coordinates (inputs are unchanged)."""
        self.mpc.shift_reference(dx)

    def receive(self, measurement: Any) -> None:
        """The measurement frame of this sample (time stamp, age, known command delay)."""
        self._meas = measurement

    def predict(self, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``x_pred`` (error coordinates) at ``t + d_c`` from ``xhat`` taken as ``x(t - age)``."""
        m = self._meas
        if m is None:
            return xhat
        age = m.age_s if math.isfinite(m.age_s) else 0.0
        d_c = m.command_delay_s
        if age + d_c <= 0:
            return xhat
        w_ref = m.omega_w - float(x[1])
        box = self.model.box
        th = theta_hat_clipped(float(x[1]), w_ref, self.k_a_nominal, float(box.lo[0]),
                               float(box.hi[0]))
        A = self.model.A0 + th * self.model.A_theta[0]
        B = self.model.B
        n, nu = A.shape[0], B.shape[1]
        M = np.zeros((n + nu, n + nu))
        M[:n, :n], M[:n, n:] = A, B
        t0, t1 = t - age, t + d_c
        cuts = sorted({t0, t1, *[tj + d_c for tj, _ in self._history if t0 < tj + d_c < t1]})
        xp = np.asarray(xhat[:n], dtype=float).copy()
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            u = self._input_at(a, d_c)
            E = expm(M * (b - a))
            xp = E[:n, :n] @ xp + E[:n, n:] @ u
        self.predictions += 1
        out = np.asarray(xhat, dtype=float).copy()
        out[:n] = xp
        return out

    def _input_at(self, s: float, d_c: float) -> np.ndarray:
        u = np.zeros(self.model.m)
        for tj, uj in self._history:
            if tj + d_c <= s + 1e-12:
                u = uj
        return u

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The MPC's input at the predicted estimate; the command enters the history."""
        xp = self.predict(t, xhat, x)
        u = self.mpc.step(k, t, xp)
        self._history.append((t, np.array(u, dtype=float)))
        horizon = 4.0 * self.period_s + (self._meas.command_delay_s + self._meas.age_s
                                         if self._meas is not None
                                         and math.isfinite(self._meas.age_s) else 0.0)
        while len(self._history) > 2 and self._history[1][0] < t - horizon:
            self._history.pop(0)
        return u

    def result_info(self) -> dict:
        """Entries for the result's ``info``."""
        return {"delay_aware": {"predictions": self.predictions}}


__all__ = ["DelayAwareMPC"]
