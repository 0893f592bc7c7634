"""epsilon of (45)-(46): the decay-rate reading of note 4.4, a GEVP solved by bisection."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.linalg

from camt_mpc.design.certificate import ScaledModel, certificate41, is_certified
from camt_mpc.design.lmi39 import (
    SOLVED_STATUSES,
    extract_point,
    lmi39,
    lmi_variables,
    size39,
    solve_clarabel,
    x_bounds,
)
from camt_mpc.design.results import EpsilonResult, ObserverDesign
from camt_mpc.design.theorem2 import certify_observer_gains, check_gains
from camt_mpc.errors import ConfigError, UncertifiedDesignError
from camt_mpc.model.lpv import PolytopicErrorModel
from camt_mpc.paper import NOTE_GAMMA
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

NORMALISATIONS: dict[str, tuple[float, float | None]] = {
    "loose": (1e-7, None),
    "medium": (1e-5, None),
    "tight": (1e-3, 1e4),
}
"""Normalisations ``x_min I <= X1, X11, X22 (<= x_max I)`` of the epsilon GEVP (note 4.5), in the
scaled coordinates. (39) is not homogeneous in X, so epsilon depends on this choice."""



def lower_lognorm(A: np.ndarray, P: np.ndarray) -> float:
    """``mu^-_P(A) = lambda_min(sym(P^-1/2 A P^1/2))`` (1/s), P > 0 (note 4.4).

    Equal to the smallest generalised eigenvalue of ``(A P + P A^T, 2 P)``, so it is invariant
    under a change of state coordinates.
    """
    P = 0.5 * (P + P.T)
    H = A @ P + P @ A.T
    return float(scipy.linalg.eigh(0.5 * (H + H.T), 2.0 * P, eigvals_only=True)[0])


def normalisation_bounds(normalisation: str | tuple[float, float | None]
                         ) -> tuple[float, float | None]:
    """``(x_min, x_max)`` of a named normalisation or of a given pair."""
    if isinstance(normalisation, str):
        if normalisation not in NORMALISATIONS:
            raise ConfigError("design.normalisation", normalisation,
                              f"one of {', '.join(NORMALISATIONS)} or (x_min, x_max)")
        return NORMALISATIONS[normalisation]
    lo, hi = normalisation
    if not (lo > 0 and (hi is None or hi > lo)):
        raise ConfigError("design.normalisation", normalisation, "0 < x_min < x_max (or None)")
    return float(lo), None if hi is None else float(hi)


def epsilon_gevp(model: PolytopicErrorModel, L: np.ndarray, gamma: float = NOTE_GAMMA,
                 tol: Tolerances = DEFAULT_TOLERANCES, *,
                 normalisation: str | tuple[float, float | None] = "loose",
                 state_scale: Sequence[float] | None = None,
                 eps_floor: float = -1e3) -> EpsilonResult:
    """Largest eps with the corrected (39) and ``m11_j(F*) >= 2 eps X1`` at all j (note 4.4).

    With L_j and gamma fixed, for every vertex j (``u = +F x``, ``M = F X1``)

        m11_j := A_j X1 + X1 A_j^T + B M + M^T B^T  >=  2 eps X1,

    together with the corrected (39) (margin ``tol.lmi_margin``) at all p^2 pairs and the
    normalisation ``x_min I <= X1, X11, X22 <= x_max I`` (scaled coordinates). For fixed eps this is
    an LMI; eps is found by bisection (``tol.bisection_tol``), a quasi-convex GEVP. eps < 0
    necessarily (the (1, 1) block of (39) is negative definite). Every accepted bisection point is
    re-verified in numpy: (41) max eig ``< -certify_tol`` at all pairs, X > 0, and
    ``min_j mu^-_{X1}(A_j + B F*) >= eps_tried - 1e-6 max(1, |eps_tried|)``. The returned
    epsilon is that numpy lower log-norm of the best accepted point. eps maximal means F* least
    aggressive: the online constraint (50) with this eps is then as loose as Theorem 2 allows.

    Parameters
    ----------
    model : PolytopicErrorModel
    L : ndarray (p, n, ny) or (p, n)
        Fixed observer gains (physical units).
    gamma : float
        Fixed L2-gain bound; 0.05 as in note 4.5.
    tol : Tolerances
    normalisation : {"loose", "medium", "tight"} or (x_min, x_max)
        :data:`NORMALISATIONS`; epsilon depends on it (note 4.5).
    state_scale : sequence of float, optional
        As in :func:`theorem2`.
    eps_floor : float
        Most negative eps tried (1/s) before giving up.

    Returns
    -------
    EpsilonResult
        ``verified = False`` (and ``epsilon = nan``) if no eps >= eps_floor was verified.
    """
    Lp = check_gains(model, L)
    if not (isinstance(gamma, int | float) and gamma > 0):
        raise ConfigError("design.gamma", gamma, "a number > 0")
    x_min, x_max = normalisation_bounds(normalisation)
    sc = ScaledModel.build(model, state_scale)
    Ls = sc.L_scaled(Lp)
    v = lmi_variables(sc, Ls, float(gamma))
    eps_par = cp.Parameter(name="eps")
    mg = tol.lmi_margin
    N = size39(sc)
    cons = x_bounds(v, x_min, x_max)
    cons += [lmi39(sc, v, i, j) << -mg * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
    B = sc.B
    for j in range(sc.p):
        m11 = sc.A[j] @ v.X1 + v.X1 @ sc.A[j].T + B @ v.M + v.M.T @ B.T
        cons.append(0.5 * (m11 + m11.T) - 2.0 * eps_par * v.X1 >> 0)
    prob = cp.Problem(cp.Minimize(0), cons)
    calls = 0
    best: dict[str, Any] | None = None

    def feasible(eps: float) -> tuple[bool, float]:
        nonlocal calls, best
        eps_par.value = eps
        calls += 1
        status = solve_clarabel(prob, tol)
        if status not in SOLVED_STATUSES:
            return False, eps
        _, Fs, X1s, X2s, _ = extract_point(sc, v, Ls)
        cert, _, xm = certificate41(sc, Ls, Fs, X1s, X2s, float(gamma))
        if not is_certified(cert, xm, tol) or np.linalg.eigvalsh(X1s)[0] <= 0:
            return False, eps
        ln = np.array([lower_lognorm(sc.A[j] + B @ Fs, X1s) for j in range(sc.p)])
        e_num = float(ln.min())
        if e_num < eps - 1e-6 * max(1.0, abs(eps)):
            return False, eps
        if best is None or e_num > best["eps"]:
            best = {"eps": e_num, "Fs": Fs, "X1s": X1s, "X2s": X2s, "cert": cert, "ln": ln}
        return True, e_num

    hi, lo = 0.0, None
    trial = -0.25
    while trial >= eps_floor:
        ok, e_num = feasible(trial)
        if ok:
            lo = max(trial, e_num)
            break
        hi, trial = trial, 2.0 * trial
    if lo is None:
        return EpsilonResult(math.nan, None, None, None, False, None, None, float(gamma),
                             (x_min, x_max), (math.nan, hi), calls)
    while hi - lo > tol.bisection_tol:
        mid = 0.5 * (lo + hi)
        ok, e_num = feasible(mid)
        if ok:
            lo = max(mid, min(e_num, hi))
        else:
            hi = mid
    assert best is not None
    return EpsilonResult(
        epsilon=best["eps"], F_star=sc.F_phys(best["Fs"]), X1=sc.X_phys(best["X1s"]),
        X2=sc.X_phys(best["X2s"]), verified=True, certificate_max_eig=best["cert"],
        lognorm=best["ln"], gamma=float(gamma), normalisation=(x_min, x_max), bracket=(lo, hi),
        iterations=calls)


def design_epsilon(model: PolytopicErrorModel, design: ObserverDesign | np.ndarray,
                   gamma: float = NOTE_GAMMA, tol: Tolerances = DEFAULT_TOLERANCES, *,
                   normalisation: str | tuple[float, float | None] = "loose",
                   state_scale: Sequence[float] | None = None) -> ObserverDesign:
    """Fill :attr:`ObserverDesign.epsilon` by the GEVP of :func:`epsilon_gevp`.

    Parameters
    ----------
    model : PolytopicErrorModel
    design : ObserverDesign or ndarray
        A design (its L_j are used) or raw gains L (p, n[, ny]); for raw gains the base design is
        :func:`certify_observer_gains` ``(model, L, gamma)``.
    gamma, tol, normalisation, state_scale
        As in :func:`epsilon_gevp`.

    Returns
    -------
    ObserverDesign
        A copy (``dataclasses.replace``) with ``epsilon`` (1/s) and ``epsilon_info`` set. The other
        fields (X1, X2, F_star, certificate) stay those of the base design; the GEVP's own F*,
        X1, X2 and certificate are in ``epsilon_info``.

    Raises
    ------
    UncertifiedDesignError
        If no eps could be verified.
    """
    if isinstance(design, ObserverDesign):
        base = design
    else:
        base = certify_observer_gains(model, design, gamma, tol, state_scale=state_scale)
    res = epsilon_gevp(model, base.L, gamma, tol, normalisation=normalisation,
                       state_scale=state_scale)
    if not res.verified:
        raise UncertifiedDesignError("epsilon GEVP: no bisection point passed the numpy check",
                                     math.nan, f"{res.iterations} solver calls")
    return dataclasses.replace(base, epsilon=res.epsilon, epsilon_info=res)
