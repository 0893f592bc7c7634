"""The continuous-time LPV observer (28) with inexactly measured scheduling parameter.

    xhat' = A(thetahat) xhat + B u + L(thetahat) (y - C xhat)
    thetahat = clip(k_a,nom (2 omega_w* + y), theta_lo, theta_hi)           (Fig. 2)
    A(thetahat) = sum_j rho_j(thetahat) A_j,   L(thetahat) = sum_j rho_j(thetahat) L_j

``y = omega_w - omega_w*`` is measured; the nominal k_a (t < 1 s values) makes thetahat differ
from the true theta after the aerodynamic change.
"""

from __future__ import annotations

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import PolytopicErrorModel


class LPVObserver:
    """Polytopic observer (28).

    Parameters
    ----------
    model : PolytopicErrorModel
        Error model whose box also clips thetahat.
    L : ndarray (p, n) or (p, n, ny)
        Vertex gains L_j (L_1 at theta_lo).
    k_a_nominal : float
        Aerodynamic coefficient the controller assumes (N m s^2/rad^2).
    """

    def __init__(self, model: PolytopicErrorModel, L: np.ndarray, k_a_nominal: float) -> None:
        L = np.asarray(L, dtype=float)
        ny = model.C.shape[0]
        if L.ndim == 2:
            L = L[:, :, None]
        if L.shape != (model.p, model.n, ny) or not np.all(np.isfinite(L)):
            raise ConfigError("observer.L", L.tolist(),
                              f"{model.p} finite gain vectors of length {model.n}")
        self.model = model
        self.L = L
        self.k_a_nominal = float(k_a_nominal)

    def theta_hat(self, y: float, omega_w_ref: float) -> float:
        """Clipped measured scheduling parameter (N m s/rad)."""
        return float(self.model.box.clip(self.k_a_nominal * (2.0 * omega_w_ref + y))[0])

    def gain(self, theta_hat: float) -> np.ndarray:
        """``L(thetahat) = sum_j rho_j L_j``, shape (n, ny)."""
        return np.tensordot(self.model.box.weights(theta_hat), self.L, axes=1)

    def rhs(self, xhat: np.ndarray, u: np.ndarray, y: np.ndarray, omega_w_ref: float
            ) -> np.ndarray:
        """Time derivative of the estimate, eq. (28)."""
        th = self.theta_hat(float(y[0]), omega_w_ref)
        A = self.model.A(th)
        return A @ xhat + self.model.B @ u + self.gain(th) @ (y - self.model.C @ xhat)

    def error_poles(self) -> np.ndarray:
        """Eigenvalues of ``A_i - L_j C`` for all vertex pairs, shape (p, p, n)."""
        p = self.model.p
        out = np.empty((p, p, self.model.n), dtype=complex)
        for i, Ai in enumerate(self.model.A_vertices):
            for j in range(p):
                out[i, j] = np.linalg.eigvals(Ai - self.L[j] @ self.model.C)
        return out
