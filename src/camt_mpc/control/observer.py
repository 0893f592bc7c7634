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
from camt_mpc.jit import jit
from camt_mpc.model.lpv import (
    PolytopicErrorModel,
    observer_error_poles,
    scheduled_gain,
    theta_hat_clipped,
)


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
        if model.box.q != 1:
            raise ConfigError("observer.theta_bounds", model.box.to_list(),
                              "one scheduling parameter (thetahat is a scalar)")
        self.model = model
        self.L = L
        self.k_a_nominal = float(k_a_nominal)
        self._kernel_args = (self.k_a_nominal, float(model.box.lo[0]), float(model.box.hi[0]),
                             np.ascontiguousarray(model.A0, dtype=float),
                             np.ascontiguousarray(model.A_theta[0], dtype=float),
                             np.ascontiguousarray(model.B, dtype=float),
                             np.ascontiguousarray(model.C, dtype=float),
                             np.ascontiguousarray(L, dtype=float))

    def kernel_args(self) -> tuple:
        """The constant arguments of :func:`observer_rhs` after ``(xhat, u, y, omega_w_ref)``:
        ``(k_a_nominal, theta_lo, theta_hi, A0, A_theta, B, C, L)`` as contiguous float arrays."""
        return self._kernel_args

    def theta_hat(self, y: float, omega_w_ref: float) -> float:
        """Clipped measured scheduling parameter (N m s/rad)."""
        box = self.model.box
        return theta_hat_clipped(float(y), float(omega_w_ref), self.k_a_nominal, box.lo[0],
                                 box.hi[0])

    def gain(self, theta_hat: float) -> np.ndarray:
        """``L(thetahat) = sum_j rho_j L_j``, shape (n, ny)."""
        return scheduled_gain(self.model.box, self.L, theta_hat)

    def rhs(self, xhat: np.ndarray, u: np.ndarray, y: np.ndarray, omega_w_ref: float
            ) -> np.ndarray:
        """Time derivative of the estimate, eq. (28) (evaluated by :func:`observer_rhs`)."""
        out = np.empty(self.model.n)
        observer_rhs(np.asarray(xhat, dtype=float), np.asarray(u, dtype=float).reshape(-1),
                     np.asarray(y, dtype=float).reshape(-1), float(omega_w_ref),
                     *self._kernel_args, out)
        return out

    def error_poles(self) -> np.ndarray:
        """Eigenvalues of ``A_i - L_j C`` for all vertex pairs, shape (p, p, n)."""
        return observer_error_poles(self.model, self.L)


@jit
def observer_rhs(xhat, u, y, omega_w_ref, k_a_nominal, theta_lo, theta_hi, A0, A_theta, B, C,
                 L, out):
    """Eq. (28) as a compiled kernel: the one definition of the observer's equations.

    ``out <- A(thetahat) xhat + B u + L(thetahat) (y - C xhat)`` with
    ``A(thetahat) = A0 + thetahat A_theta`` and ``L(thetahat) = (1 - s) L_1 + s L_2``,
    ``s = (thetahat - theta_lo)/(theta_hi - theta_lo)`` (the weights (10) of the scalar box).

    Parameters
    ----------
    xhat : ndarray (n,)
        Estimate of the error state.
    u : ndarray (m,)
        Input (N m).
    y : ndarray (ny,)
        Measurement ``omega_w - omega_w*`` (rad/s), noise included.
    omega_w_ref : float
        Wheel-speed reference (rad/s).
    k_a_nominal, theta_lo, theta_hi : float
        See :class:`LPVObserver` and its box (N m s^2/rad^2, N m s/rad).
    A0, A_theta : ndarray (n, n)
        Affine description of A(theta).
    B : ndarray (n, m)
    C : ndarray (ny, n)
    L : ndarray (2, n, ny)
        Vertex gains.
    out : ndarray (n,)
        Written with d xhat/dt.
    """
    th = theta_hat_clipped(y[0], omega_w_ref, k_a_nominal, theta_lo, theta_hi)
    s = (th - theta_lo) / (theta_hi - theta_lo)
    n = xhat.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += (A0[i, j] + th * A_theta[i, j]) * xhat[j]
        for j in range(u.shape[0]):
            acc += B[i, j] * u[j]
        for r in range(y.shape[0]):
            innov = y[r]
            for j in range(n):
                innov -= C[r, j] * xhat[j]
            acc += ((1.0 - s) * L[0, i, r] + s * L[1, i, r]) * innov
        out[i] = acc
