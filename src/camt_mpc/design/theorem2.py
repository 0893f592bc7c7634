"""Offline observer design: Theorem 2, eqs. (39)-(42), corrected, and the epsilon of (45)-(46).

Sign convention ``u = +F x`` (note section 2.4). With ``x_cl = [xhat; e]`` (observer state and
estimation error), vertex pair ``(i, j)`` (``i`` = vertex of the true theta, ``j`` = vertex of the
measured theta-hat) and ``X = diag(X1, X2)``, the true bounded-real condition (41) is

    A_cl,ij = [[A_j + B F, L_j C], [A_i - A_j, A_i - L_j C]],
    E_cl = [0; E],   C_cl = [C, C],   D = 0,

    [[A_cl,ij X + X A_cl,ij^T, E_cl, X C_cl^T],
     [E_cl^T,              -gamma^2 I,  0     ],
     [C_cl X,                   0,     -I     ]]  < 0,                            (41)

i.e. the L2 gain from the disturbance w~ (N m) to the tracking output y = C x (rad/s) is below
gamma ((rad/s)/(N m)). It is affine in ``A_cl``, which is jointly affine in the weights
``rho_i(theta) rho_j(thetahat)``, so the ``p^2`` pairs are necessary and sufficient for the whole
box (note 3.4). Errata applied (note section 3): E7 (``+ X2 C^T L_j^T`` in the (2, 1) block, so
``+ C^T Z_j^T`` in (39)), E8 (``E^T`` not ``B^T`` in row 3) and E9 (``Xbar2 = U S X11 S^-1 U^T``).
With ``M = F X1`` and the SVD change of variables ``C = U [S 0] V^T``,
``X2 = V diag(X11, X22) V^T`` (so that ``C X2 = Xbar2 C``) and ``Z_j = L_j Xbar2``, the corrected
(39) reads, for every pair (i, j),

    [[A_j X1 + X1 A_j^T + B M + M^T B^T,      *,                               *,   *],
     [(A_i - A_j) X1 + C^T Z_j^T,  A_i X2 + X2 A_i^T - Z_j C - C^T Z_j^T,      *,   *],
     [0,                           E^T,                          -gamma^2 I,        *],
     [C X1,                        C X2,                               0,          -I]] < 0 (39)

and ``L_j = Z_j Xbar2^-1`` (40), ``F* = M X1^-1``.

Numerics
--------
* **Scaling.** Every LMI is posed in scaled state coordinates ``x = S xs``, ``S = diag(s)``
  (default :data:`camt_mpc.paper.STATE_SCALE` = (50, 5, 0.01) rad/s, rad/s, rad -- the error
  scales of x~(0), the same scaling as the online MPC -- for a 3-state model, else a power-of-2
  balancing of the mean vertex matrix). Input, output and disturbance are not scaled, so gamma is
  the same number in scaled and physical units. The scaled data are
  ``A_s = S^-1 A S, B_s = S^-1 B, E_s = S^-1 E, C_s = C S``; the SVD is taken of ``C_s``.
  Results are mapped back: ``L = S L_s``, ``F = F_s S^-1``, ``X = S X_s S``.
* **Strictness.** ``< 0`` becomes ``<= -tol.lmi_margin I`` and ``> 0`` becomes
  ``>= tol.lmi_margin I``, in the scaled coordinates.
* **Solver.** CVXPY with ``solver=cp.CLARABEL`` (explicitly; chordal decomposition off) and the
  Clarabel tolerances of :class:`~camt_mpc.settings.Tolerances`; the status is checked.
* **Certificate.** Never read from the solver: ``L_j``, ``F`` and ``X`` are rebuilt from the
  returned variables and (41) is formed in numpy for all ``p^2`` pairs; its largest eigenvalue per
  pair is :attr:`ObserverDesign.certificate_max_eig`. It is evaluated **in the scaled
  coordinates** (the matrix is congruent to the physical one by ``diag(S^-1, S^-1, I, I)``, so the
  sign is coordinate-free, while the magnitude is comparable with ``lmi_margin``); a relative
  measure ``max eig / ||(41)||_2`` is reported alongside. ``X1 > 0`` and ``X2 > 0`` are checked as
  well. A design is certified when every value is ``< -tol.certify_tol`` and ``X > 0``.

The minimum-gamma problem is degenerate (note 6.1): gamma -> 0 needs F* -> infinity, the optimum
sits against the strictness margins, and L_j is not unique. The returned L therefore depends on
the coordinates in which the margins are imposed and on the solver path (see
:func:`theorem2`); every returned L is nevertheless certified by (41).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.linalg

from camt_mpc.errors import ConfigError, UncertifiedDesignError
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.paper import NOTE_GAMMA, STATE_SCALE
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

NORMALISATIONS: dict[str, tuple[float, float | None]] = {
    "loose": (1e-7, None),
    "medium": (1e-5, None),
    "tight": (1e-3, 1e4),
}
"""Normalisations ``x_min I <= X1, X11, X22 (<= x_max I)`` of the epsilon GEVP (note 4.5), in the
scaled coordinates. (39) is not homogeneous in X, so epsilon depends on this choice."""

_OK = ("optimal", "optimal_inaccurate")


# --------------------------------------------------------------------------------------------
# SVD change of variables (Theorem 2, Ho and Lu [45], erratum E9)
# --------------------------------------------------------------------------------------------

def output_svd(C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SVD ``C = U [diag(s) 0] V^T`` of a full-row-rank output matrix (Theorem 2).

    Parameters
    ----------
    C : ndarray (ny, n)
        Output matrix, ``ny <= n``, full row rank.

    Returns
    -------
    U : ndarray (ny, ny)
        Orthogonal.
    s : ndarray (ny,)
        Singular values (> 0).
    V : ndarray (n, n)
        Orthogonal; its last ``n - ny`` columns span ker C.

    Raises
    ------
    ConfigError
        If C has more rows than columns or is (numerically) rank deficient.
    """
    C = np.atleast_2d(np.asarray(C, dtype=float))
    ny, n = C.shape
    if ny > n or not np.all(np.isfinite(C)):
        raise ConfigError("model.C", C.tolist(), "a finite (ny, n) matrix with ny <= n")
    U, s, Vt = np.linalg.svd(C)
    if s.size == 0 or s.min() <= 1e-12 * s.max():
        raise ConfigError("model.C", C.tolist(), "a full-row-rank output matrix")
    return U, s, Vt.T


def structured_x2(V: np.ndarray, X11: Any, X22: Any) -> Any:
    """``X2 = V diag(X11, X22) V^T`` (numpy arrays or CVXPY expressions).

    Parameters
    ----------
    V : ndarray (n, n)
        From :func:`output_svd`.
    X11 : (ny, ny) array or expression
    X22 : (n - ny, n - ny) array or expression (ignored when ny = n)
    """
    n = V.shape[0]
    ny = X11.shape[0]
    if ny == n:
        return V @ X11 @ V.T
    if isinstance(X11, np.ndarray) and isinstance(X22, np.ndarray):
        blk = scipy.linalg.block_diag(X11, X22)
    else:
        blk = cp.bmat([[X11, np.zeros((ny, n - ny))], [np.zeros((n - ny, ny)), X22]])
    return V @ blk @ V.T


def x2_bar(U: np.ndarray, s: np.ndarray, X11: Any) -> Any:
    """``Xbar2 = U S X11 S^-1 U^T`` (erratum E9: the paper drops the left S), so ``C X2 = Xbar2 C``.

    Works for numpy arrays and CVXPY expressions (affine in X11).
    """
    return U @ np.diag(s) @ X11 @ np.diag(1.0 / s) @ U.T


# --------------------------------------------------------------------------------------------
# Scaled data and the numpy certificate
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class _Scaled:
    """Model data in scaled coordinates ``x = diag(S) xs`` (input/output/disturbance unscaled)."""

    S: np.ndarray
    A: np.ndarray  # (p, n, n)
    B: np.ndarray
    E: np.ndarray
    C: np.ndarray
    U: np.ndarray
    s: np.ndarray
    V: np.ndarray

    @classmethod
    def build(cls, model: PolytopicErrorModel, state_scale: Sequence[float] | None) -> _Scaled:
        S = default_state_scale(model) if state_scale is None else np.asarray(state_scale, float)
        if S.shape != (model.n,) or not np.all(np.isfinite(S)) or not np.all(S > 0):
            raise ConfigError("design.state_scale", np.asarray(state_scale).tolist(),
                              f"{model.n} finite numbers > 0")
        A = np.array([Av * S[None, :] / S[:, None] for Av in model.A_vertices])
        C = model.C * S[None, :]
        U, s, V = output_svd(C)
        return cls(S, A, model.B / S[:, None], model.E / S[:, None], C, U, s, V)

    @property
    def p(self) -> int:
        return self.A.shape[0]

    @property
    def n(self) -> int:
        return self.A.shape[1]

    @property
    def ny(self) -> int:
        return self.C.shape[0]

    def L_phys(self, Ls: np.ndarray) -> np.ndarray:
        return Ls * self.S[None, :, None]

    def L_scaled(self, L: np.ndarray) -> np.ndarray:
        return L / self.S[None, :, None]

    def F_phys(self, Fs: np.ndarray) -> np.ndarray:
        return Fs / self.S[None, :]

    def X_phys(self, Xs: np.ndarray) -> np.ndarray:
        return self.S[:, None] * Xs * self.S[None, :]


def default_state_scale(model: PolytopicErrorModel) -> np.ndarray:
    """Default diagonal state scaling of the design.

    :data:`camt_mpc.paper.STATE_SCALE` for a 3-state model (the CAMT error model); otherwise
    the power-of-2 diagonal balancing (``scipy.linalg.matrix_balance``) of the mean vertex matrix.
    """
    if model.n == 3:
        return np.array(STATE_SCALE)
    A_mean = np.mean(np.asarray(model.A_vertices), axis=0)
    _, (scale, _) = scipy.linalg.matrix_balance(A_mean, permute=False, separate=True)
    return np.asarray(scale, dtype=float)


def condition41(A_i: np.ndarray, A_j: np.ndarray, B: np.ndarray, E: np.ndarray, C: np.ndarray,
                F: np.ndarray, L_j: np.ndarray, X1: np.ndarray, X2: np.ndarray,
                gamma: float) -> np.ndarray:
    """The true bounded-real matrix (41) of vertex pair (i, j), in numpy (``u = +F x``).

    Parameters
    ----------
    A_i, A_j : ndarray (n, n)
        Vertex matrices of the true theta (i) and of the measured theta-hat (j) (1/s, mixed).
    B : ndarray (n, m)
    E : ndarray (n, nw)
    C : ndarray (ny, n)
    F : ndarray (m, n)
        State-feedback gain, ``u = +F xhat``.
    L_j : ndarray (n, ny)
        Observer gain at vertex j.
    X1, X2 : ndarray (n, n)
        Blocks of ``X = diag(X1, X2)``.
    gamma : float
        L2-gain bound from w to y.

    Returns
    -------
    ndarray (2n + nw + ny, 2n + nw + ny)
        Symmetric; must be negative definite.
    """
    n, nw, ny = A_i.shape[0], E.shape[1], C.shape[0]
    Z = np.zeros
    A_cl = np.block([[A_j + B @ F, L_j @ C], [A_i - A_j, A_i - L_j @ C]])
    E_cl = np.vstack([Z((n, nw)), E])
    C_cl = np.hstack([C, C])
    X = scipy.linalg.block_diag(X1, X2)
    H = A_cl @ X + X @ A_cl.T
    W = np.block([[H, E_cl, X @ C_cl.T],
                  [E_cl.T, -gamma**2 * np.eye(nw), Z((nw, ny))],
                  [C_cl @ X, Z((ny, nw)), -np.eye(ny)]])
    return 0.5 * (W + W.T)


def _certificate(sc: _Scaled, Ls: np.ndarray, Fs: np.ndarray, X1s: np.ndarray, X2s: np.ndarray,
                 gamma: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Largest eigenvalue of (41) per pair (scaled coordinates), its relative value, min eig X."""
    p = sc.p
    cert = np.empty((p, p))
    rel = np.empty((p, p))
    for i in range(p):
        for j in range(p):
            W = condition41(sc.A[i], sc.A[j], sc.B, sc.E, sc.C, Fs, Ls[j], X1s, X2s, gamma)
            ev = np.linalg.eigvalsh(W)
            cert[i, j] = ev[-1]
            rel[i, j] = ev[-1] / max(np.abs(ev).max(), np.finfo(float).tiny)
    x_min = float(min(np.linalg.eigvalsh(0.5 * (X1s + X1s.T))[0],
                      np.linalg.eigvalsh(0.5 * (X2s + X2s.T))[0]))
    return cert, rel, x_min


def _verdict(cert: np.ndarray, x_min: float, tol: Tolerances) -> bool:
    return bool(np.all(np.isfinite(cert)) and np.all(cert < -tol.certify_tol) and x_min > 0)


# --------------------------------------------------------------------------------------------
# Result types
# --------------------------------------------------------------------------------------------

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
            "epsilon": _jf(self.epsilon),
            "F_star": _jl(self.F_star),
            "verified": bool(self.verified),
            "certificate_max_eig": _jl(self.certificate_max_eig),
            "lognorm": _jl(self.lognorm),
            "gamma": _jf(self.gamma),
            "normalisation": {"x_min": self.normalisation[0], "x_max": self.normalisation[1]},
            "bracket": [_jf(b) for b in self.bracket],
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
        m = self.model
        return np.array([[np.linalg.eigvals(Ai - Lj @ m.C) for Lj in self.L]
                         for Ai in m.A_vertices])

    def observer_poles_max_real(self) -> float:
        """``max_{i,j} max Re eig(A_i - L_j C)`` (1/s); < 0 means a stable error at every pair."""
        return float(np.max(self.observer_poles().real))

    def L_at(self, theta_hat: float | Sequence[float]) -> np.ndarray:
        """Scheduled gain ``L(theta_hat) = sum_j rho_j(theta_hat) L_j``, theta-hat clipped to the
        box (Fig. 2), shape (n, ny)."""
        return np.tensordot(self.box.weights(theta_hat), self.L, axes=1)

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
            "gamma": _jf(self.gamma),
            "epsilon": _jf(self.epsilon),
            "F_star": _jl(self.F_star),
            "certificate_max_eig": _jl(self.certificate_max_eig),
            "certificate_rel": _jl(self.certificate_rel),
            "certificate_coordinates": "scaled (x = S xs)",
            "certified": bool(self.certified),
            "theta_bounds": self.box.to_list(),
            "status": self.status,
            "method": self.method,
            "solver": self.solver,
            "x_min_eig": _jf(self.x_min_eig),
            "margin_s": _jf(self.margin_s),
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


def _jf(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _jl(a: np.ndarray | None) -> Any:
    if a is None:
        return None
    return _clean(np.asarray(a, dtype=float).tolist())


def _clean(obj: Any) -> Any:
    if isinstance(obj, list):
        return [_clean(o) for o in obj]
    return _jf(obj)


# --------------------------------------------------------------------------------------------
# The LMI (39) in CVXPY
# --------------------------------------------------------------------------------------------

@dataclass
class _Vars:
    X1: cp.Variable
    X11: cp.Variable
    X22: cp.Variable | None
    M: cp.Variable
    X2: Any
    X2bar: Any
    Z: list[Any]
    g2: Any  # cp.Variable or float


def _variables(sc: _Scaled, L_fixed_s: np.ndarray | None, gamma: float | None) -> _Vars:
    n, ny, m = sc.n, sc.ny, sc.B.shape[1]
    X1 = cp.Variable((n, n), symmetric=True, name="X1")
    X11 = cp.Variable((ny, ny), symmetric=True, name="X11")
    X22 = cp.Variable((n - ny, n - ny), symmetric=True, name="X22") if n > ny else None
    M = cp.Variable((m, n), name="M")
    X2 = structured_x2(sc.V, X11, X22)
    X2bar = x2_bar(sc.U, sc.s, X11)
    if L_fixed_s is None:
        Z = [cp.Variable((n, ny), name=f"Z{j + 1}") for j in range(sc.p)]
    else:
        Z = [L_fixed_s[j] @ X2bar for j in range(sc.p)]  # Z_j = L_j Xbar2, affine in X11
    g2 = cp.Variable(name="gamma2") if gamma is None else float(gamma) ** 2
    return _Vars(X1, X11, X22, M, X2, X2bar, Z, g2)


def _lmi39(sc: _Scaled, v: _Vars, i: int, j: int, printed: bool = False) -> Any:
    """The (symmetrised) left-hand side of (39) for pair (i, j).

    ``printed=True`` gives (39) exactly as printed: ``-B M - M^T B^T`` (paper sign u = -F x, a
    mere renaming of M), ``-C^T Z_j^T`` in the (2, 1) block (E7) and ``B^T`` in row 3 (E8).
    """
    n, ny = sc.n, sc.ny
    Ai, Aj, B, C = sc.A[i], sc.A[j], sc.B, sc.C
    X1, X2, M, Zj = v.X1, v.X2, v.M, v.Z[j]
    sgn = -1.0 if printed else 1.0
    W = B if printed else sc.E
    nw = W.shape[1]
    g2I = v.g2 * np.eye(nw)
    b11 = Aj @ X1 + X1 @ Aj.T + sgn * (B @ M + M.T @ B.T)
    b21 = (Ai - Aj) @ X1 + sgn * (C.T @ Zj.T)
    b22 = Ai @ X2 + X2 @ Ai.T - Zj @ C - C.T @ Zj.T
    blk = cp.bmat([
        [b11, b21.T, np.zeros((n, nw)), X1 @ C.T],
        [b21, b22, W, X2 @ C.T],
        [np.zeros((nw, n)), W.T, -g2I, np.zeros((nw, ny))],
        [C @ X1, C @ X2, np.zeros((ny, nw)), -np.eye(ny)],
    ])
    return 0.5 * (blk + blk.T)


def _size39(sc: _Scaled, printed: bool = False) -> int:
    nw = sc.B.shape[1] if printed else sc.E.shape[1]
    return 2 * sc.n + nw + sc.ny


def _x_bounds(v: _Vars, x_min: float, x_max: float | None) -> list[Any]:
    n, ny = v.X1.shape[0], v.X11.shape[0]
    cons = [v.X1 >> x_min * np.eye(n), v.X11 >> x_min * np.eye(ny)]
    if v.X22 is not None:
        cons.append(v.X22 >> x_min * np.eye(n - ny))
    if x_max is not None:
        cons += [v.X1 << x_max * np.eye(n), v.X11 << x_max * np.eye(ny)]
        if v.X22 is not None:
            cons.append(v.X22 << x_max * np.eye(n - ny))
    return cons


def _solve(problem: cp.Problem, tol: Tolerances) -> str:
    """Solve with Clarabel (explicitly); return the status, ``"solver_error"`` if it raised."""
    try:
        with warnings.catch_warnings():  # "inaccurate" is reported through the status
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=cp.CLARABEL, **tol.clarabel.cvxpy_options())
    except cp.SolverError:
        return "solver_error"
    return str(problem.status)


def _extract(sc: _Scaled, v: _Vars, L_fixed_s: np.ndarray | None, printed: bool = False
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Scaled L (p, n, ny), F (m, n) in u = +F x, X1, X2 and gamma from the solver variables."""
    X1 = np.asarray(v.X1.value, dtype=float)
    X11 = np.asarray(v.X11.value, dtype=float)
    X22 = None if v.X22 is None else np.asarray(v.X22.value, dtype=float)
    X1 = 0.5 * (X1 + X1.T)
    X11 = 0.5 * (X11 + X11.T)
    X2 = structured_x2(sc.V, X11, None if X22 is None else 0.5 * (X22 + X22.T))
    if L_fixed_s is None:
        Xb = x2_bar(sc.U, sc.s, X11)
        Ls = np.array([np.linalg.solve(Xb.T, np.asarray(Z.value, float).T).T for Z in v.Z])
    else:
        Ls = np.asarray(L_fixed_s, dtype=float)
    Fs = np.linalg.solve(X1.T, np.asarray(v.M.value, dtype=float).T).T  # M X1^-1
    if printed:
        Fs = -Fs  # printed (39) uses u = -F x
    g2 = float(v.g2.value) if isinstance(v.g2, cp.Variable) else float(v.g2)
    return Ls, Fs, X1, 0.5 * (X2 + X2.T), math.sqrt(max(g2, 0.0))


def _make_design(model: PolytopicErrorModel, sc: _Scaled, status: str, Ls: np.ndarray,
                 Fs: np.ndarray, X1s: np.ndarray, X2s: np.ndarray, gamma: float,
                 tol: Tolerances, method: str, dt: float, margin_s: float | None = None
                 ) -> ObserverDesign:
    cert, rel, x_min = _certificate(sc, Ls, Fs, X1s, X2s, gamma)
    return ObserverDesign(
        L=sc.L_phys(Ls), gamma=float(gamma), F_star=sc.F_phys(Fs), X1=sc.X_phys(X1s),
        X2=sc.X_phys(X2s), status=status, certificate_max_eig=cert,
        certified=_verdict(cert, x_min, tol), box=model.box, method=method,
        certificate_rel=rel, x_min_eig=x_min, margin_s=margin_s, state_scale=sc.S.copy(),
        solve_time_s=dt, model=model)


def _no_point(model: PolytopicErrorModel, sc: _Scaled, status: str, method: str, dt: float,
              L: np.ndarray | None = None) -> ObserverDesign:
    p, n, ny, m = sc.p, sc.n, sc.ny, sc.B.shape[1]
    nan = np.full
    return ObserverDesign(
        L=nan((p, n, ny), np.nan) if L is None else L, gamma=math.nan, F_star=nan((m, n), np.nan),
        X1=nan((n, n), np.nan), X2=nan((n, n), np.nan), status=status,
        certificate_max_eig=nan((p, p), np.nan), certified=False, box=model.box, method=method,
        certificate_rel=nan((p, p), np.nan), state_scale=sc.S.copy(), solve_time_s=dt,
        model=model)


# --------------------------------------------------------------------------------------------
# Public design functions
# --------------------------------------------------------------------------------------------

def theorem2(model: PolytopicErrorModel, tol: Tolerances = DEFAULT_TOLERANCES, *,
             state_scale: Sequence[float] | None = None,
             max_gamma: float | None = None,
             refine_gain: float | None = None) -> ObserverDesign:
    """Observer design by the corrected Theorem 2: minimise gamma^2 s.t. (39) at all p^2 pairs.

    Variables (scaled coordinates): ``X1 > 0``, ``X11 > 0``, ``X22 > 0``, ``M`` (``= F X1``,
    u = +F x), ``Z_j`` (``= L_j Xbar2``) and ``gamma^2``. Every strict inequality carries the
    margin ``tol.lmi_margin``. ``L_j = Z_j Xbar2^-1`` (40) and ``F* = M X1^-1``; the result is
    certified a posteriori in numpy by the true (41) (module docstring).

    Parameters
    ----------
    model : PolytopicErrorModel
        Continuous-time polytopic error model (9)-(10); C must have full row rank.
    tol : Tolerances
        Margins, certificate tolerance and Clarabel settings.
    state_scale : sequence of float, optional
        Diagonal of the state scaling S (state units); default :func:`default_state_scale`.
        Since the minimum-gamma optimum is degenerate (note 6.1), the scaling selects *which*
        certified L is returned (see Notes); with ``(1, 1, 1)`` (margins in
        physical units, as in the note) Clarabel stops with a solver error when chordal
        decomposition is off.
    max_gamma : float, optional
        Additionally require ``gamma <= max_gamma`` ((rad/s)/(N m)); an unattainable value makes
        the design fail (``gamma^2 >= lmi_margin`` is implied by (39)).
    refine_gain : float, optional
        If given (> 1, e.g. 1.1), a second, well-posed stage picks L: minimise
        ``sum_j ||Z_j||_F`` subject to the same constraints, ``gamma <= refine_gain * gamma*``
        (gamma* from the first stage) and ``X11 >= 1e-3 I``. This removes the arbitrariness of
        the degenerate minimum-gamma point and gives moderate gains with the structure of (51)
        (CAMT, [-0.58, 0.58], 1.1: L ~ [59, 564, 0], fast pole ~ -565, driveline pair
        ~ -11.5 +- 42.5j). The default ``None`` returns the plain minimum-gamma point, whose fast
        observer pole is solver-path dependent (~ -2.7e3 with the defaults).

    Notes
    -----
    With the defaults on the corrected CAMT model and [-0.58, 0.58]: gamma ~ 0.00213,
    L_1 ~ [13126, 2742, 67.5], poles ~ -12.31 +- 42.68j and -2740 (note 6.1: 0.0030198, -439.6;
    the note solved the same degenerate problem unscaled, i.e. with the margins in physical units,
    and its point is just another point of the degenerate optimal set).

    Returns
    -------
    ObserverDesign
        Certified design (physical units), ``method = "theorem2"``.

    Raises
    ------
    UncertifiedDesignError
        If Clarabel returns no usable point, or the numpy certificate of (41) fails at some pair
        (the error carries the largest eigenvalue, or ``nan``).
    """
    sc = _Scaled.build(model, state_scale)
    v = _variables(sc, None, None)
    mg = tol.lmi_margin
    cons = _x_bounds(v, mg, None)
    N = _size39(sc)
    cons += [_lmi39(sc, v, i, j) << -mg * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
    if max_gamma is not None:
        if not (isinstance(max_gamma, int | float) and max_gamma > 0):
            raise ConfigError("design.max_gamma", max_gamma, "a number > 0 or None")
        cons.append(v.g2 <= float(max_gamma) ** 2)
    prob = cp.Problem(cp.Minimize(v.g2), cons)
    t0 = time.perf_counter()
    status = _solve(prob, tol)
    dt = time.perf_counter() - t0
    if status not in _OK:
        raise UncertifiedDesignError("Theorem 2 (39): the solver returned no point", math.nan,
                                     status)
    Ls, Fs, X1s, X2s, gamma = _extract(sc, v, None)
    if refine_gain is not None:
        if not (isinstance(refine_gain, int | float) and refine_gain >= 1):
            raise ConfigError("design.refine_gain", refine_gain, "a number >= 1 or None")
        cons2 = cons + [v.g2 <= (float(refine_gain) * gamma) ** 2,
                        v.X11 >> 1e-3 * np.eye(sc.ny)]
        prob2 = cp.Problem(cp.Minimize(sum(cp.norm(Z, "fro") for Z in v.Z)), cons2)
        t0 = time.perf_counter()
        status = _solve(prob2, tol)
        dt += time.perf_counter() - t0
        if status not in _OK:
            raise UncertifiedDesignError("Theorem 2, gain refinement: the solver returned no "
                                         "point", math.nan, status)
        Ls, Fs, X1s, X2s, gamma = _extract(sc, v, None)
    des = _make_design(model, sc, status, Ls, Fs, X1s, X2s, gamma, tol, "theorem2", dt)
    if max_gamma is not None and not gamma <= float(max_gamma) * (1.0 + 1e-6):
        raise UncertifiedDesignError(
            f"Theorem 2: the solver point has gamma = {gamma:.6g} > max_gamma = {max_gamma:.6g}",
            des.certificate_margin, status)
    if not des.certified:
        margin = max(des.certificate_margin if math.isfinite(des.certificate_margin) else math.inf,
                     -des.x_min_eig)
        raise UncertifiedDesignError(
            "Theorem 2: the solver point fails the true condition (41) or X > 0", margin, status)
    return des


def theorem2_printed(model: PolytopicErrorModel, tol: Tolerances = DEFAULT_TOLERANCES, *,
                     state_scale: Sequence[float] | None = None) -> ObserverDesign:
    """For comparison only: (39) exactly as printed (E7 and E8 not corrected), min gamma^2.

    The (2, 1) block has ``-C^T Z_j^T`` and row 3 has ``B^T`` (so column 3 has B and the
    gamma^2 block is m x m). The returned point is then checked with the **true** (41) (with
    ``E_cl = [0; E]``); with the corrected CAMT model the solver reports "optimal" but the point
    fails (41). Never raises on a failing certificate: inspect ``certified`` and
    ``certificate_max_eig``; ``method = "theorem2_printed"``.
    """
    sc = _Scaled.build(model, state_scale)
    v = _variables(sc, None, None)
    mg = tol.lmi_margin
    cons = _x_bounds(v, mg, None)
    N = _size39(sc, printed=True)
    cons += [_lmi39(sc, v, i, j, printed=True) << -mg * np.eye(N)
             for i in range(sc.p) for j in range(sc.p)]
    prob = cp.Problem(cp.Minimize(v.g2), cons)
    t0 = time.perf_counter()
    status = _solve(prob, tol)
    dt = time.perf_counter() - t0
    if status not in _OK:
        return _no_point(model, sc, status, "theorem2_printed", dt)
    Ls, Fs, X1s, X2s, gamma = _extract(sc, v, None, printed=True)
    return _make_design(model, sc, status, Ls, Fs, X1s, X2s, gamma, tol, "theorem2_printed", dt)


def _check_L(model: PolytopicErrorModel, L: np.ndarray) -> np.ndarray:
    L = np.asarray(L, dtype=float)
    ny = model.C.shape[0]
    if L.ndim == 2 and ny == 1:
        L = L[:, :, None]
    if L.shape != (model.p, model.n, ny) or not np.all(np.isfinite(L)):
        raise ConfigError("observer.L", np.asarray(L).tolist(),
                          f"finite gains of shape ({model.p}, {model.n}, {ny})"
                          + (f" or ({model.p}, {model.n})" if ny == 1 else ""))
    return L


def certify_observer_gains(model: PolytopicErrorModel, L: np.ndarray, gamma: float | None = None,
                           tol: Tolerances = DEFAULT_TOLERANCES, *,
                           state_scale: Sequence[float] | None = None,
                           x_min: float = 1e-3) -> ObserverDesign:
    """Check fixed observer gains L_j (e.g. the paper's (51)) with the corrected Theorem 2.

    With L_j fixed, ``Z_j = L_j Xbar2`` is affine in X11, so (39) is still an LMI in
    ``X1, X11, X22, M`` (and gamma^2). Two documented modes:

    * ``gamma`` given (the note's consistency test, gamma = 0.05): maximise the uniform margin s
      with ``(39) <= -s I`` at all pairs and ``X1, X11, X22 >= x_min I`` (scaled coordinates).
      ``s > 0`` means feasible. The -gamma^2 and -I blocks cap s at ``min(gamma^2, 1)``, so
      ``s ~ gamma^2`` just means "comfortably feasible".
    * ``gamma=None``: minimise gamma^2 with the margins ``tol.lmi_margin`` (as :func:`theorem2`).
      If that problem has no solution, the fixed-gamma margin problem at :data:`NOTE_GAMMA` is
      solved instead, to report how far from feasible the gains are (``gamma`` is then 0.05).

    In both cases the point is certified a posteriori with the true (41) in numpy.

    Parameters
    ----------
    model : PolytopicErrorModel
    L : ndarray (p, n, ny), or (p, n) for a single output
        Vertex gains in physical units, ``L_1`` at ``box.lo``.
    gamma : float, optional
        Fixed L2-gain bound ((rad/s)/(N m)), or None to minimise it.
    tol : Tolerances
    state_scale : sequence of float, optional
        As in :func:`theorem2`.
    x_min : float
        Lower bound on X1, X11, X22 in the margin mode (scaled coordinates); 1e-3 as in the note.

    Returns
    -------
    ObserverDesign
        ``method = "certify_fixed_L"``; ``certified`` is the verdict, ``margin_s`` the margin
        (fixed-gamma mode). A negative verdict is returned, not raised.

    Raises
    ------
    ConfigError
        On misuse: wrong shape or non-finite L, gamma <= 0, x_min <= 0.
    """
    Lp = _check_L(model, L)
    if gamma is not None and not (isinstance(gamma, int | float) and math.isfinite(gamma)
                                  and gamma > 0):
        raise ConfigError("design.gamma", gamma, "a number > 0 or None")
    if not x_min > 0:
        raise ConfigError("design.x_min", x_min, "a number > 0")
    sc = _Scaled.build(model, state_scale)
    Ls = sc.L_scaled(Lp)
    if gamma is None:
        v = _variables(sc, Ls, None)
        mg = tol.lmi_margin
        N = _size39(sc)
        cons = _x_bounds(v, mg, None)
        cons += [_lmi39(sc, v, i, j) << -mg * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
        prob = cp.Problem(cp.Minimize(v.g2), cons)
        t0 = time.perf_counter()
        status = _solve(prob, tol)
        dt = time.perf_counter() - t0
        if status in _OK:
            _, Fs, X1s, X2s, g = _extract(sc, v, Ls)
            des = _make_design(model, sc, status, Ls, Fs, X1s, X2s, g, tol, "certify_fixed_L", dt)
            if des.certified:
                return des
        fallback = certify_observer_gains(model, Lp, NOTE_GAMMA, tol, state_scale=state_scale,
                                          x_min=x_min)
        return dataclasses.replace(fallback, status=f"min_gamma: {status}; "
                                   f"margin at gamma={NOTE_GAMMA}: {fallback.status}")
    v = _variables(sc, Ls, float(gamma))
    s = cp.Variable(name="s")
    N = _size39(sc)
    cons = _x_bounds(v, x_min, None)
    cons += [_lmi39(sc, v, i, j) << -s * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
    prob = cp.Problem(cp.Maximize(s), cons)
    t0 = time.perf_counter()
    status = _solve(prob, tol)
    dt = time.perf_counter() - t0
    if status not in _OK:
        return _no_point(model, sc, status, "certify_fixed_L", dt, L=Lp)
    _, Fs, X1s, X2s, g = _extract(sc, v, Ls)
    return _make_design(model, sc, status, Ls, Fs, X1s, X2s, g, tol, "certify_fixed_L", dt,
                        margin_s=float(s.value))


# --------------------------------------------------------------------------------------------
# epsilon: decay-rate reading of (45)/(46), note 4.4
# --------------------------------------------------------------------------------------------

def lower_lognorm(A: np.ndarray, P: np.ndarray) -> float:
    """``mu^-_P(A) = lambda_min(sym(P^-1/2 A P^1/2))`` (1/s), P > 0 (note 4.4).

    Equal to the smallest generalised eigenvalue of ``(A P + P A^T, 2 P)``, so it is invariant
    under a change of state coordinates.
    """
    P = 0.5 * (P + P.T)
    H = A @ P + P @ A.T
    return float(scipy.linalg.eigh(0.5 * (H + H.T), 2.0 * P, eigvals_only=True)[0])


def _normalisation(normalisation: str | tuple[float, float | None]) -> tuple[float, float | None]:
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
    Lp = _check_L(model, L)
    if not (isinstance(gamma, int | float) and gamma > 0):
        raise ConfigError("design.gamma", gamma, "a number > 0")
    x_min, x_max = _normalisation(normalisation)
    sc = _Scaled.build(model, state_scale)
    Ls = sc.L_scaled(Lp)
    v = _variables(sc, Ls, float(gamma))
    eps_par = cp.Parameter(name="eps")
    mg = tol.lmi_margin
    N = _size39(sc)
    cons = _x_bounds(v, x_min, x_max)
    cons += [_lmi39(sc, v, i, j) << -mg * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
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
        status = _solve(prob, tol)
        if status not in _OK:
            return False, eps
        _, Fs, X1s, X2s, _ = _extract(sc, v, Ls)
        cert, _, xm = _certificate(sc, Ls, Fs, X1s, X2s, float(gamma))
        if not _verdict(cert, xm, tol) or np.linalg.eigvalsh(X1s)[0] <= 0:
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


def design_report(config: Any, tol: Tolerances = DEFAULT_TOLERANCES) -> dict[str, Any]:
    """Theorem 2 plus epsilon for a scenario configuration, as a JSON-serialisable dict.

    ``config`` needs ``config.vehicle`` (:class:`~camt_mpc.model.params.VehicleParams`) and
    ``config.observer.theta_bounds`` ((lo, hi)) and ``config.observer.refine_gain``. Returns
    :meth:`ObserverDesign.to_dict` of
    ``design_epsilon(model, theorem2(model, tol, refine_gain=...), tol=tol)``.

    Raises
    ------
    UncertifiedDesignError
        If the design or the epsilon GEVP fails.
    """
    box = ParameterBox(*config.observer.theta_bounds)
    model = PolytopicErrorModel.from_vehicle(config.vehicle, box)
    refine = getattr(config.observer, "refine_gain", None)
    design = design_epsilon(model, theorem2(model, tol, refine_gain=refine), tol=tol)
    out = design.to_dict()
    # F* of (45): the least aggressive gain of the epsilon GEVP; the minimum-gamma stage's F* is
    # degenerate (note 6.1) and is reported separately.
    out["F_star_min_gamma"] = out["F_star"]
    out["F_star"] = _jl(design.epsilon_info.F_star)
    return out
