"""Result types of the offline design: :class:`ObserverDesign` and :class:`EpsilonResult`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import (
    ParameterBox,
    PolytopicErrorModel,
    observer_error_poles,
    scheduled_gain,
)
from camt_mpc.serialize import finite_or_none, jsonable


@dataclass(frozen=True, eq=False)
class EpsilonResult:
    """Offline epsilon of the decay-rate reading of (45)/(46) (note 4.4).

    Attributes
    ----------
    epsilon : float
        ``min_j mu^-_{X1}(A_j + B F*)`` (1/s, < 0) of the best verified bisection point, computed
        in numpy; ``nan`` if no point was verified.
    F_star : ndarray (m, n) or None
        The least aggressive F* of that point (``u = +F x``, N m per state unit).
    X1, X2 : ndarray (n, n) or None
        Lyapunov blocks of that point (physical units).
    verified : bool
        The point passed (41) (max eig < -certify_tol at all pairs, X > 0) and its X1 lower
        log-norm is >= the bisection value it was accepted at.
    certificate_max_eig : ndarray (p, p) or None
        Largest eigenvalue of (41) per pair at that point (scaled coordinates).
    lognorm : ndarray (p,) or None
        ``mu^-_{X1}(A_j + B F*)`` per vertex j (1/s).
    gamma : float
        The fixed gamma used ((rad/s)/(N m)).
    normalisation : tuple of (float, float or None)
        ``(x_min, x_max)`` of ``x_min I <= X1, X11, X22 <= x_max I`` (scaled coordinates).
    bracket : tuple of float
        Final bisection bracket ``(lo, hi)`` (1/s): lo feasible and verified, hi rejected.
    iterations : int
        Number of solver calls.
    """

    epsilon: float
    F_star: np.ndarray | None
    X1: np.ndarray | None
    X2: np.ndarray | None
    verified: bool
    certificate_max_eig: np.ndarray | None
    lognorm: np.ndarray | None
    gamma: float
    normalisation: tuple[float, float | None]
    bracket: tuple[float, float]
    iterations: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (non-finite numbers become ``None``)."""
        return {
            "epsilon": finite_or_none(self.epsilon),
            "F_star": _jl(self.F_star),
            "verified": bool(self.verified),
            "certificate_max_eig": _jl(self.certificate_max_eig),
            "lognorm": _jl(self.lognorm),
            "gamma": finite_or_none(self.gamma),
            "normalisation": {"x_min": self.normalisation[0], "x_max": self.normalisation[1]},
            "bracket": [finite_or_none(b) for b in self.bracket],
            "iterations": int(self.iterations),
        }


@dataclass(frozen=True, eq=False)
class ObserverDesign:
    """Result of an offline observer design or of a fixed-gain certification (physical units).

    Attributes
    ----------
    L : ndarray (p, n, ny)
        Vertex observer gains L_j (40) (state units per rad/s), ``L_1`` at ``box.lo``.
    gamma : float
        L2-gain bound from w~ (N m) to y (rad/s) of (41); ``nan`` if no point.
    F_star : ndarray (m, n)
        Offline state-feedback gain ``M X1^-1``, ``u = +F x`` (N m per state unit). Never applied;
        degenerate for the minimum-gamma design (note 6.1).
    X1, X2 : ndarray (n, n)
        Blocks of ``X = diag(X1, X2)`` mapped to physical units (``S X_s S``).
    status : str
        CVXPY/Clarabel status (``"solver_error"`` if the solver raised).
    certificate_max_eig : ndarray (p, p)
        Largest eigenvalue of the true (41) for pair (i, j) (row i = true theta vertex, column
        j = theta-hat vertex), evaluated in numpy in the scaled coordinates.
    certified : bool
        All entries ``< -certify_tol`` and ``X1, X2 > 0``.
    box : ParameterBox
        The theta box of the design.
    epsilon : float or None
        Offline epsilon (1/s) once filled by :func:`design_epsilon`.
    method : str
        ``"theorem2"``, ``"certify_fixed_L"`` or ``"theorem2_printed"``.
    solver : str
        ``"CLARABEL"``.
    certificate_rel : ndarray (p, p)
        ``max eig / max |eig|`` of (41) per pair (scale-free).
    x_min_eig : float
        ``min(lambda_min(X1_s), lambda_min(X2_s))`` (scaled coordinates).
    margin_s : float or None
        Maximal uniform margin of the fixed-gamma, fixed-L check (:func:`certify_observer_gains`).
    state_scale : ndarray (n,)
        Diagonal of the scaling S used.
    solve_time_s : float
        Wall time of the solver call(s) (s).
    epsilon_info : EpsilonResult or None
        Details of the epsilon GEVP.
    model : PolytopicErrorModel
        The model designed for (used for the pole checks).
    """

    L: np.ndarray
    gamma: float
    F_star: np.ndarray
    X1: np.ndarray
    X2: np.ndarray
    status: str
    certificate_max_eig: np.ndarray
    certified: bool
    box: ParameterBox
    epsilon: float | None = None
    method: str = "theorem2"
    solver: str = "CLARABEL"
    certificate_rel: np.ndarray | None = None
    x_min_eig: float = math.nan
    margin_s: float | None = None
    state_scale: np.ndarray | None = None
    solve_time_s: float = 0.0
    epsilon_info: EpsilonResult | None = None
    model: PolytopicErrorModel | None = field(default=None, repr=False)

    @property
    def certificate_margin(self) -> float:
        """Largest entry of :attr:`certificate_max_eig` (must be < 0); ``nan`` if no point."""
        c = np.asarray(self.certificate_max_eig, dtype=float)
        return float(np.max(c)) if c.size and np.all(np.isfinite(c)) else math.nan

    def observer_poles(self) -> np.ndarray:
        """Eigenvalues of ``A_i - L_j C`` for every pair, shape (p, p, n), indexed [i, j] (1/s)."""
        if self.model is None:
            raise ConfigError("design.model", None, "an ObserverDesign built with its model")
        return observer_error_poles(self.model, self.L)

    def observer_poles_max_real(self) -> float:
        """``max_{i,j} max Re eig(A_i - L_j C)`` (1/s); < 0 means a stable error at every pair."""
        return float(np.max(self.observer_poles().real))

    def L_at(self, theta_hat: float | Sequence[float]) -> np.ndarray:
        """Scheduled gain ``L(theta_hat) = sum_j rho_j(theta_hat) L_j``, theta-hat clipped to the
        box (Fig. 2), shape (n, ny)."""
        return scheduled_gain(self.box, self.L, theta_hat)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (``json.dumps(..., allow_nan=False)`` works).

        ``L`` is a list of p lists: the n entries of ``L_j`` for a single output (ny = 1), or the
        (n, ny) nested list otherwise. Observer poles are ``[re, im]`` pairs, listed per pair
        (i, j). Non-finite numbers become ``None``.
        """
        ny = self.L.shape[2]
        L_out = [Lj[:, 0].tolist() if ny == 1 else Lj.tolist() for Lj in self.L]
        out: dict[str, Any] = {
            "L": L_out,
            "gamma": finite_or_none(self.gamma),
            "epsilon": finite_or_none(self.epsilon),
            "F_star": _jl(self.F_star),
            "certificate_max_eig": _jl(self.certificate_max_eig),
            "certificate_rel": _jl(self.certificate_rel),
            "certificate_coordinates": "scaled (x = S xs)",
            "certified": bool(self.certified),
            "theta_bounds": self.box.to_list(),
            "status": self.status,
            "method": self.method,
            "solver": self.solver,
            "x_min_eig": finite_or_none(self.x_min_eig),
            "margin_s": finite_or_none(self.margin_s),
            "state_scale": _jl(self.state_scale),
            "solve_time_s": float(self.solve_time_s),
            "sign_convention": "u = +F x",
        }
        if self.model is not None and np.all(np.isfinite(self.L)):
            poles = self.observer_poles()
            out["observer_poles_max_real"] = float(np.max(poles.real))
            out["observer_poles"] = [
                {"i": i + 1, "j": j + 1,
                 "poles": [[float(z.real), float(z.imag)] for z in poles[i, j]]}
                for i in range(poles.shape[0]) for j in range(poles.shape[1])]
        else:
            out["observer_poles_max_real"] = None
        out["epsilon_info"] = None if self.epsilon_info is None else self.epsilon_info.to_dict()
        return out




def _jl(a: np.ndarray | None) -> Any:
    """An array as nested lists, non-finite entries as ``None``."""
    if a is None:
        return None
    return jsonable(np.asarray(a, dtype=float).tolist(), inf_as_string=False)
