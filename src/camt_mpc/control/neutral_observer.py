"""Certified observer of the drive-shaft twist in neutral (docs/shift.md, section 13).

In neutral the motor is off the shaft and the paper's observer (28) has no model (the relation
``omega_o = omega_m / i`` is absent). The output node and the shaft obey (docs/shift.md,
section 2) ``phi' = omega_o - omega_w``, ``J_g omega_o' = -(k_f phi + c_f (omega_o - omega_w))``
with the output-shaft speed ``omega_o`` measured and the wheel speed ``omega_w`` a measured
input. The observer

    xhat' = A xhat + B_w omega_w + L_n (omega_o - C xhat),   xhat = (phi_hat, omega_o_hat)
    A = [[0, 1], [-k_f / J_g, -c_f / J_g]],  B_w = [-1, c_f / J_g],  C = [0, 1]

has the error dynamics ``e' = (A - L_n C) e`` exactly (no road-load term enters: the wheel speed
is measured). ``L_n`` places the error poles at :data:`NEUTRAL_POLES`; the certificate is a
quadratic Lyapunov function of the Euler step the loop integrates, ``Phi = I + dt (A - L_n C)``:
``P = V^-T V^-1`` from the (real) eigenvectors V of Phi, so that ``Phi^T P Phi <= gamma^2 P``
with ``gamma = max |eig(Phi)|``, verified a posteriori (``P > 0`` by its eigenvalues, and the
per-step contraction ``gamma = ||Phi||_P < 1``). Then ``||e_k||_P <= gamma^k ||e_0||_P``: the
error the in-gear observer hands over at the disengage shrinks by ``gamma^(t/dt)`` in neutral.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from camt_mpc.errors import CamtMpcError

NEUTRAL_POLES = (-100.0, -120.0)
"""Error poles of the neutral observer (1/s): faster than the shaft mode (71.6 rad/s)."""


@dataclass(frozen=True)
class NeutralObserver:
    """The certified neutral-phase observer (module docstring)."""

    A: np.ndarray
    Bw: np.ndarray
    L: np.ndarray
    P: np.ndarray
    gamma: float
    dt: float

    @classmethod
    def design(cls, k_f: float, c_f: float, J_g: float, dt: float) -> NeutralObserver:
        """Place the poles and certify the Euler step ``dt`` (s); raises
        :class:`~camt_mpc.errors.CamtMpcError` when the certificate fails."""
        A = np.array([[0.0, 1.0], [-k_f / J_g, -c_f / J_g]])
        Bw = np.array([-1.0, c_f / J_g])
        C = np.array([[0.0, 1.0]])
        L = scipy.signal.place_poles(A.T, C.T, list(NEUTRAL_POLES)).gain_matrix.T[:, 0]
        Phi = np.eye(2) + dt * (A - np.outer(L, C[0]))
        w, V = np.linalg.eig(Phi)               # real poles: P = V^-T V^-1 gives ||Phi||_P =
        if np.any(np.abs(w.imag) > 0):          # max |eig|; else the Lyapunov equation
            P = scipy.linalg.solve_discrete_lyapunov(Phi.T, np.eye(2))
        else:
            Vi = np.linalg.inv(V.real)
            P = Vi.T @ Vi
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(P)) or np.linalg.eigvalsh(P)[0] <= 0:
            raise CamtMpcError("neutral observer: the Lyapunov matrix is not positive definite")
        R = np.linalg.cholesky(P)               # P = R R^T; ||Phi||_P = ||R^T Phi R^-T||
        M = R.T @ Phi @ np.linalg.inv(R.T)
        gamma = float(np.linalg.norm(M, 2))
        if not gamma < 1.0:
            raise CamtMpcError(f"neutral observer: contraction {gamma:.4g} >= 1")
        return cls(A, Bw, L, P, gamma, dt)

    def step(self, x: np.ndarray, omega_o: float, omega_w: float) -> np.ndarray:
        """One Euler step of the observer from ``x = (phi_hat, omega_o_hat)``."""
        dx = self.A @ x + self.Bw * omega_w + self.L * (omega_o - x[1])
        return x + self.dt * dx

    def bound(self, e0: np.ndarray, k: int) -> float:
        """Certified bound on ``|phi - phi_hat|`` after ``k`` steps from the error ``e0``."""
        Pi = np.linalg.inv(self.P)
        return float(np.sqrt(Pi[0, 0] * (e0 @ self.P @ e0)) * self.gamma**k)

    def to_dict(self) -> dict:
        """Plain data."""
        return {"poles_1_s": list(NEUTRAL_POLES), "L": self.L.tolist(), "gamma": self.gamma,
                "dt_s": self.dt, "decay_rate_1_s": -np.log(self.gamma) / self.dt}


__all__ = ["NEUTRAL_POLES", "NeutralObserver"]
