"""The synchroniser's certificate re-derived with the motor lag and the counting sensor
(docs/shift.md, section 17.3).

The certificate of :mod:`camt_mpc.sim.sync_certificate` is for ``J_n x' = -c_m x + u + d``
with ``u`` applied at once and ``x`` measured exactly. With the motor's lag (``tau_m T_d' = u
- T_d`` for the feedback part of the torque; the feed-forward's lag is in the planned
reference, :mod:`camt_mpc.control.sync_plan`) and a counting sensor that reports the mean of
``x`` over the last ``T_w`` of each sample, the sampled loop with ``u_k = F m_k`` has the state
``z = [x, delta, m]`` (speed error rad/s, delivered feedback torque N m, last reading rad/s):

    [x, delta]_{k+1} = Phi [x, delta]_k + G F m_k
    m_{k+1}          = C_w [x, delta]_k' + D_w F m_k

with ``Phi, G`` the zero-order-hold discretisation over ``T_s`` and ``C_w, D_w`` the mean of
``x`` over the last ``T_w`` of the sample (exact for a counting sensor; its quantisation is a
bounded disturbance). The closed-loop matrix ``A(J, c, tau, F)`` is affine in ``F``, so a
common quadratic Lyapunov function ``P`` with ``||A||_P <= rho`` at both ends of the applied
gain range covers the range in between (``A -> ||A||_P`` is convex); in ``J``, ``c`` and ``tau``
it is checked on a grid that contains the vertices of the box (:data:`J_GRID`, :data:`C_GRID`,
:data:`TAU_GRID`): a gridded certificate, not a proof over the continuum.

``P`` comes from the LMI ``P >= I``, ``[[rho^2 P, A_i' P], [P A_i, P]] >= 0`` at every grid
matrix (CVXPY + Clarabel), with ``rho`` found by bisection (:data:`BISECT` halvings between
the nominal spectral radius and 1); every solution is verified a posteriori: the eigenvalues
of ``P`` are positive and ``rho_i = sqrt(max eig(P^-1 A_i' P A_i))`` (generalised
eigenvalues) is recomputed for each block; the certificate's contraction is the largest
``rho_i`` and it holds when that is below 1 and every solver status was optimal. Results are
cached per (box, lag, window, gain range rounded outwards to :data:`F_STEP`).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
import scipy.linalg

from camt_mpc.sim.sync_certificate import C_RANGE, J_RANGE

J_GRID = (0.0, 1.0)
"""Positions in the ``J_n`` range (0: low end, 1: high end)."""
C_GRID = (0.0, 1.0)
"""Positions in the ``c_m`` range."""
TAU_GRID = (0.5, 1.0, 2.0)
"""Lag time constants over the controller's nominal ``tau_m`` (-)."""
BISECT = 5
"""Bisection steps on rho."""
F_STEP = 0.05
"""Gain ranges are widened outwards to multiples of this (N m s/rad) before the check."""
LAG_CANDIDATES_S = (0.002, 0.004, 0.006, 0.008, 0.01, 0.012, 0.015, 0.02, 0.03)
"""Lags (s) tried for the largest lag the applied gains are certified for."""


def _zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                          np.ndarray]:
    """``Phi, G`` over ``h`` and the integrals of the first state ``int x``: ``Cx, Dx``."""
    n = A.shape[0]
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = A
    M[:n, n + 1:] = B
    M[n, 0] = 1.0                      # the integral of x
    E = scipy.linalg.expm(M * h)
    return E[:n, :n], E[:n, n + 1], E[n, :n], E[n, n + 1]


def closed_loop(J: float, c: float, tau: float, Ts: float, Tw: float, F: float) -> np.ndarray:
    """Closed-loop matrix of ``z = [x, delta, m]`` (module docstring); ``tau = 0``: no lag
    (``delta`` then follows ``u`` at once and stays a dummy state with zero dynamics);
    ``Tw = 0``: an instantaneous reading at the sample (``m_k = x_k``)."""
    if tau > 0:
        A = np.array([[-c / J, 1.0 / J], [0.0, -1.0 / tau]])
        B = np.array([[0.0], [1.0 / tau]])
    else:
        A = np.array([[-c / J, 0.0], [0.0, -1e6 / Ts]])   # delta: a dummy that vanishes
        B = np.array([[1.0 / J], [0.0]])
    Tw = min(Tw, Ts)
    P1, G1, _, _ = _zoh(A, B, Ts - Tw)
    P2, G2, C2, D2 = _zoh(A, B, Tw) if Tw > 0 else (np.eye(2), np.zeros(2), None, None)
    Phi, G = P2 @ P1, P2 @ G1 + G2
    Acl = np.zeros((3, 3))
    Acl[:2, :2] = Phi
    Acl[:2, 2] = G * F
    if Tw > 0:
        Acl[2, :2] = (C2 @ P1) / Tw
        Acl[2, 2] = (C2 @ G1 + D2) * F / Tw
    else:   # m_{k+1} = x_{k+1}
        Acl[2, :2] = Phi[0]
        Acl[2, 2] = G[0] * F
    return Acl


def p_norm(A: np.ndarray, P: np.ndarray) -> float:
    """``||A||_P = sqrt(max eig(P^-1 A' P A))`` (-)."""
    ev = scipy.linalg.eigvals(A.T @ P @ A, P)
    return float(math.sqrt(max(0.0, float(np.max(ev.real)))))


def lag_certificate(J_n: float, c_m: float, tau_nom: float, Ts: float, Tw: float,
                    F_range: tuple[float, float], tau_grid: tuple[float, ...] = TAU_GRID
                    ) -> dict[str, Any]:
    """Common-``P`` contraction of the synchroniser with the applied gains ``F_range`` (N m s
    per rad) over the ``J_n``, ``c_m`` box of :mod:`camt_mpc.sim.sync_certificate` and the lags
    ``tau_grid x tau_nom`` (s); sensor window ``Tw`` (s), sample ``Ts`` (s)."""
    Js = [J_n * (J_RANGE[0] + g * (J_RANGE[1] - J_RANGE[0])) for g in J_GRID]
    cs = [c_m * (C_RANGE[0] + g * (C_RANGE[1] - C_RANGE[0])) for g in C_GRID]
    taus = sorted({tau_nom * g for g in tau_grid}) if tau_nom > 0 else [0.0]
    F_mid = 0.5 * (F_range[0] + F_range[1])
    A0 = closed_loop(J_n, c_m, tau_nom, Ts, Tw, F_mid)
    r0 = float(np.max(np.abs(np.linalg.eigvals(A0))))
    out: dict[str, Any] = {"F_range": [float(F_range[0]), float(F_range[1])],
                           "tau_range_s": [taus[0], taus[-1]], "sensor_window_s": Tw,
                           "sync_period_s": Ts, "rho_nominal_spectral": r0}
    mats = [closed_loop(J, c, tau, Ts, Tw, F) for J in Js for c in cs for tau in taus
            for F in F_range]
    r_all = max(float(np.max(np.abs(np.linalg.eigvals(A)))) for A in mats)
    out["rho_spectral_max"] = r_all
    if not r_all < 1.0:
        out.update(rho=math.inf, certified=False, reason="a grid matrix is not stable")
        return out
    lo, hi, best = r_all, 1.0, None
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi) if best is not None or lo < hi else hi
        P = _common_p(mats, mid)
        if P is None:
            lo = mid
        else:
            best, hi = P, mid
    if best is None:
        P = _common_p(mats, 1.0 - 1e-6)
        if P is None:
            out.update(rho=math.inf, certified=False, reason="no common P with rho < 1")
            return out
        best = P
    eig = np.linalg.eigvalsh(best)
    rho = max(p_norm(A, best) for A in mats)     # a posteriori, every block
    out.update(rho=rho, certified=bool(np.all(eig > 0) and rho < 1.0), P_eig=eig.tolist())
    return out


def _common_p(mats: list[np.ndarray], rho: float) -> np.ndarray | None:
    """A ``P >= I`` with ``[[rho^2 P, A' P], [P A, P]] >= 0`` for every ``A`` (None:
    infeasible or the solver did not report optimal)."""
    import cvxpy as cp

    n = mats[0].shape[0]
    P = cp.Variable((n, n), symmetric=True)
    cons = [P >> np.eye(n)]
    for A in mats:
        M = cp.bmat([[rho**2 * P, A.T @ P], [P @ A, P]])
        cons.append(0.5 * (M + M.T) >> 0)
    prob = cp.Problem(cp.Minimize(cp.trace(P)), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        return None
    if prob.status != cp.OPTIMAL or P.value is None:
        return None
    return 0.5 * (P.value + P.value.T)


F_WIDTH = 0.15
"""Half-width of the certified gain interval around the deadbeat gain (share of it)."""
MAX_PERIOD_FACTOR = 6
"""Largest multiple of ``sync_period_s`` tried for the synchroniser MPC."""


@functools.lru_cache(maxsize=32)
def choose_period(J_n: float, c_m: float, tau_nom: float, Ts: float, Tw: float
                  ) -> tuple[int, dict[str, Any]]:
    """The smallest multiple ``k`` (1 .. :data:`MAX_PERIOD_FACTOR`) of the synchroniser
    period ``Ts`` for which the gains within :data:`F_WIDTH` of the deadbeat gain ``-(a / b)``
    of the sampled 1-state model at ``k Ts`` (the gain Theorem 1 returns there) are certified
    with the lag ``tau_nom`` (x 0.5 .. 2) and the sensor window ``Tw``; ``(k, certificate)``
    (the last one tried, ``certified`` False, when none is)."""
    cert: dict[str, Any] = {}
    for k in range(1, MAX_PERIOD_FACTOR + 1):
        T = k * Ts
        a = math.exp(-c_m * T / J_n)
        b = (1.0 - a) / c_m if c_m > 0 else T / J_n
        F = -a / b
        cert = lag_certificate(J_n, c_m, tau_nom, T, Tw, ((1 + F_WIDTH) * F, (1 - F_WIDTH) * F))
        cert["period_factor"] = k
        if cert["certified"]:
            return k, cert
    return MAX_PERIOD_FACTOR, cert


def gains_inside(cert: dict[str, Any], F_applied: tuple[float, float] | None) -> bool | None:
    """Whether the applied gain range (N m s/rad) lies in the certificate's gain range."""
    if F_applied is None or not cert:
        return None
    lo, hi = cert["F_range"]
    return bool(lo - 1e-9 <= F_applied[0] and F_applied[1] <= hi + 1e-9)


def largest_certified_lag(J_n: float, c_m: float, Ts: float, Tw: float,
                          F_range: tuple[float, float]) -> float:
    """Largest lag of :data:`LAG_CANDIDATES_S` (s) for which the loop with the gains
    ``F_range`` is certified on the box with ``tau`` from half of it up to it (0.0: none)."""
    best = 0.0
    for tau in LAG_CANDIDATES_S:
        c = lag_certificate(J_n, c_m, tau, Ts, Tw, F_range, tau_grid=(0.5, 0.75, 1.0))
        if not c["certified"]:
            break
        best = tau
    return best


__all__ = ["C_GRID", "F_WIDTH", "J_GRID", "LAG_CANDIDATES_S", "MAX_PERIOD_FACTOR", "TAU_GRID",
           "choose_period", "closed_loop", "gains_inside", "lag_certificate",
           "largest_certified_lag", "p_norm"]
