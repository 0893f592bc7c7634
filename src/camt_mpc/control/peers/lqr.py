"""Certainty-equivalence discrete LQR on the LPV-observer estimate, with a prescribed decay rate.

Why the plain LQR never reached the reference
---------------------------------------------
With the scenario weights ``L = diag(4e-4, 4e-2, 1e4)`` (Bryson, scales 50 rad/s, 5 rad/s,
0.01 rad) and ``R = 1/u_max^2`` the plain discrete LQR of the Euler model placed the rigid-body
mode at -0.224 1/s (|z| = 0.99776 at T = 0.01 s; time constant 4.5 s), *slower* than the open
loop (-0.30 1/s): scenario 2 ended with |x2| = 4.157 rad/s, settling inf. It is not the
feed-forward (``u = 0`` converges to ``z*``), not the sign (the gain is stabilising at every
theta), not the saturation (|u| = 100 only in the first samples, from the observer transient),
not the discretisation (the continuous LQR of the same weights has the same pole, -0.2237 1/s).
It is the cost itself, which the LQR minimises exactly: accelerating the vehicle by ``a``
(rad/s^2) needs a shaft torque ``J_v a``, i.e. a quasi-static twist deviation ``x3 = J_v a / k_f``,
so the twist weight prices acceleration at ``L33 (J_v/k_f)^2 a^2`` while the speed error costs
``q_v x2^2`` with ``q_v = L11 i^2 + L22`` (``x1 = i x2`` in the rigid-body mode). The optimal
rigid-body decay of that scalar problem is ``sqrt(q_v / L33) k_f / J_v = 0.2234 1/s`` -- the
measured pole. A 0.01 rad twist "budget" allows only 0.65 rad/s^2, while ``u_max`` can give
``i u_max / J_eq = 14.6`` rad/s^2. (The proposed MPC is fast with the same weights because it
minimises a worst-case bound with the disturbance channel and the state-dependent ellipsoid, a
different problem; its gain has a tiny twist entry.)

The fix: prescribed degree of stability
---------------------------------------
The weights are kept (the comparison uses the proposed MPC's L and R) and a convergence
requirement is added the standard way (Anderson & Moore, *Optimal Control*, sec. 3.5): minimise
``sum_k rho^-2k (x'Lx + u'Ru)`` with ``rho = exp(-sigma T)``, i.e. the DARE of
``(Ad/rho, Bd/rho)``. Every closed-loop pole then satisfies ``|z| < rho`` (decay faster than
sigma). The default sigma is not tuned: :func:`default_decay_rate` is the rate at which a
wheel-speed error of the Bryson scale (``state_scale[1]`` = 5 rad/s) asks for exactly ``u_max`` of
rigid-body torque, ``sigma = i u_max / (J_eq s2)`` = 2.92 1/s for Table 1; the rigid-body pole
moves to -5.85 1/s. Measured (full horizons): 2 % settling 0.514 s in scenario 1 and 0.569 s
after the step of scenario 2, final |x2| 0.0036 and 0.0070 rad/s (plain LQR: inf, 1.659 and
4.157 rad/s). The same (sigma, L, R) define the terminal cost of the linear MPC and of the
NMPC peers (:func:`decay_weighted_lqr`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import PolytopicErrorModel, discretize_euler
from camt_mpc.model.params import VehicleParams


def default_decay_rate(vehicle: VehicleParams, u_max: float, speed_scale: float) -> float:
    """Prescribed decay rate (1/s): ``i u_max / (J_eq speed_scale)``, ``J_eq = J_v + i^2 J_mg``.

    Parameters
    ----------
    vehicle : VehicleParams
    u_max : float
        Input bound (N m).
    speed_scale : float
        Bryson scale of the wheel-speed error (rad/s), ``controller.state_scale[1]``.
    """
    if not (u_max > 0 and speed_scale > 0):
        raise ConfigError("decay_rate", (u_max, speed_scale), "u_max > 0 and speed_scale > 0")
    J_eq = vehicle.J_v + vehicle.i**2 * vehicle.J_mg
    return vehicle.i * u_max / (J_eq * speed_scale)


def decay_weighted_lqr(Ad: np.ndarray, Bd: np.ndarray, L_weight: np.ndarray,
                       R_weight: np.ndarray, T: float, decay_rate: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Gain ``K`` (u = +K x) and cost matrix ``P`` of ``sum_k rho^-2k (x'Lx + u'Ru)``.

    Parameters
    ----------
    Ad, Bd : ndarray
        Discrete model ``x+ = Ad x + Bd u``.
    L_weight, R_weight : ndarray
        Stage weights (physical units).
    T : float
        Sampling period (s).
    decay_rate : float
        sigma (1/s), >= 0; 0 gives the plain LQR. ``rho = exp(-sigma T)``.

    Returns
    -------
    K : ndarray (m, n)
    P : ndarray (n, n)
        Solution of the DARE of ``(Ad/rho, Bd/rho)``: the cost-to-go is ``x'Px`` in that
        weighting (use ``rho^-2N P`` as the terminal cost after N steps).
    """
    if not (decay_rate >= 0 and math.isfinite(decay_rate)):
        raise ConfigError("decay_rate", decay_rate, "a finite number >= 0 (1/s)")
    rho = math.exp(-decay_rate * T)
    As, Bs = Ad / rho, Bd / rho
    P = scipy.linalg.solve_discrete_are(As, Bs, L_weight, R_weight)
    K = -np.linalg.solve(R_weight + Bs.T @ P @ Bs, Bs.T @ P @ As)
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(P))):
        raise ConfigError("lqr", K.tolist(), "a finite Riccati gain")
    return K, 0.5 * (P + P.T)


class ObserverLQR:
    """Fixed-gain discrete LQR on the observer estimate, ``u = sat(K xhat)`` (u = +K x).

    The gain is that of :func:`decay_weighted_lqr` for the Euler model at the centre of the theta
    box (see the module docstring for why a decay rate is prescribed).

    Parameters
    ----------
    model : PolytopicErrorModel
    L_weight, R_weight : ndarray
        Cost weights (physical units), as for the MPC.
    T : float
        Sampling period (s).
    u_max : float
        Saturation bound (N m).
    decay_rate : float
        Prescribed decay rate sigma (1/s); 0 reproduces the plain LQR.

    Attributes
    ----------
    K : ndarray (1, 3)
        The gain. ``P`` is the weighted cost matrix; ``nan_guard_count`` counts the samples
        where a non-finite estimate gave ``u = 0``.
    """

    name = "lqr"
    estimator = "lpv-observer (28)"

    def __init__(self, model: PolytopicErrorModel, L_weight: np.ndarray, R_weight: np.ndarray,
                 T: float, u_max: float, decay_rate: float = 0.0) -> None:
        theta_mid = 0.5 * (np.asarray(model.box.lo) + np.asarray(model.box.hi))
        Ad, Bd = discretize_euler(model.A(theta_mid), model.B, T)
        self.K, self.P = decay_weighted_lqr(Ad, Bd, L_weight, R_weight, T, decay_rate)
        self.decay_rate = float(decay_rate)
        self.period_s = float(T)
        self.u_max = float(u_max)
        self.nan_guard_count = 0

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Saturated ``K xhat`` (N m); ``u = 0`` (counted) for a non-finite estimate."""
        u = self.K @ xhat
        if not np.all(np.isfinite(u)):
            self.nan_guard_count += 1
            return np.zeros(1)
        return np.clip(u, -self.u_max, self.u_max)

    def reset(self) -> None:
        """Clear the counter (the law is stateless)."""
        self.nan_guard_count = 0

    def shift_reference(self, dx: np.ndarray) -> None:
        """Stateless."""
