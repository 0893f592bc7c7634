"""Delay-aware variant of the proposed MPC: the estimate is predicted over the known delay.

With a CAN-like link (docs/driveline.md section 4) the measurement the observer runs on is
``age`` seconds old and the command computed at ``t`` reaches the inverter at ``t + d_c``. The
law of the proposed controller acts on the state it is given; this variant gives it the state
predicted to the instant its command will act:

    x_pred = x(t + d_c)  from  x(t - age) := xhat(t)
    over [t - age, t + d_c]:  x' = A(thetahat) x + B u_inv(s)        (error model (6)-(7))

integrated exactly per segment (zero-order hold, matrix exponential of ``[[A, B], [0, 0]]``,
computed by :func:`zoh_expm`),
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
from scipy.linalg import matrix_balance

from camt_mpc.jit import jit
from camt_mpc.model.lpv import theta_hat_clipped

TAYLOR_TERMS = 18
"""Terms of the Taylor series of :func:`zoh_expm` after scaling to a 1-norm <= 1/2: the
remainder is below ``0.5**19 / 19! < 2e-23`` (relative), far below double rounding."""


@jit
def zoh_expm(M, scale, h):
    """``expm(M h)`` of the small augmented matrix ``M = [[A, B], [0, 0]]`` (the exact
    zero-order-hold transition of one segment of length ``h`` s).

    Scaling and squaring with a Taylor series (Moler and Van Loan, "Nineteen dubious ways to
    compute the exponential of a matrix", SIAM Review 45(1), 2003, method 3) on the balanced
    matrix ``D^-1 M D``, ``D = diag(scale)`` (the error model's columns differ by four orders
    of magnitude: twist in rad, speeds in rad/s): ``expm(M h) = D expm(D^-1 M D h) D^-1``.
    SciPy's ``expm`` gives the same to rounding (``tests/test_driveline.py``) at a thousandth
    of the cost for a 4 x 4 matrix called a few times per sample.
    """
    n = M.shape[0]
    X = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            X[i, j] = M[i, j] * h * scale[j] / scale[i]
    nrm = 0.0
    for j in range(n):
        col = 0.0
        for i in range(n):
            col += abs(X[i, j])
        nrm = max(nrm, col)
    squarings = 0
    while nrm > 0.5:
        nrm *= 0.5
        squarings += 1
    X *= 0.5 ** squarings
    E = np.eye(n)
    T = np.eye(n)
    for k in range(1, TAYLOR_TERMS + 1):
        T = (T @ X) / k
        E += T
    for _ in range(squarings):
        E = E @ E
    for i in range(n):
        for j in range(n):
            E[i, j] = E[i, j] * scale[i] / scale[j]
    return E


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
        n, nu = self.model.A0.shape[0], self.model.B.shape[1]
        M0 = np.zeros((n + nu, n + nu))
        M0[:n, :n], M0[:n, n:] = self.model.A0, self.model.B
        # the balancing of the nominal matrix (theta only perturbs it); powers of 2, exact
        self._scale = np.ascontiguousarray(
            matrix_balance(M0, permute=False, separate=True)[1][0], dtype=float)
        zoh_expm(M0, self._scale, 0.01)      # compile or load the kernel before the loop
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
            E = zoh_expm(M, self._scale, b - a)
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


__all__ = ["DelayAwareMPC", "zoh_expm"]
