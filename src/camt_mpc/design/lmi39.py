"""The LMI (39) in CVXPY: variables, blocks, margins, the Clarabel solve, extraction."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from camt_mpc.design.certificate import ScaledModel, certificate41, is_certified
from camt_mpc.design.results import ObserverDesign
from camt_mpc.design.svd import structured_x2, x2_bar
from camt_mpc.model.lpv import PolytopicErrorModel
from camt_mpc.settings import Tolerances

SOLVED_STATUSES = ("optimal", "optimal_inaccurate")
"""CVXPY statuses that come with a point (which is then certified in numpy)."""


@dataclass
class LmiVars:
    X1: cp.Variable
    X11: cp.Variable
    X22: cp.Variable | None
    M: cp.Variable
    X2: Any
    X2bar: Any
    Z: list[Any]
    g2: Any  # cp.Variable or float


def lmi_variables(sc: ScaledModel, L_fixed_s: np.ndarray | None, gamma: float | None) -> LmiVars:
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
    return LmiVars(X1, X11, X22, M, X2, X2bar, Z, g2)


def lmi39(sc: ScaledModel, v: LmiVars, i: int, j: int, printed: bool = False) -> Any:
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


def size39(sc: ScaledModel, printed: bool = False) -> int:
    nw = sc.B.shape[1] if printed else sc.E.shape[1]
    return 2 * sc.n + nw + sc.ny


def x_bounds(v: LmiVars, x_min: float, x_max: float | None) -> list[Any]:
    n, ny = v.X1.shape[0], v.X11.shape[0]
    cons = [v.X1 >> x_min * np.eye(n), v.X11 >> x_min * np.eye(ny)]
    if v.X22 is not None:
        cons.append(v.X22 >> x_min * np.eye(n - ny))
    if x_max is not None:
        cons += [v.X1 << x_max * np.eye(n), v.X11 << x_max * np.eye(ny)]
        if v.X22 is not None:
            cons.append(v.X22 << x_max * np.eye(n - ny))
    return cons


def solve_clarabel(problem: cp.Problem, tol: Tolerances) -> str:
    """Solve with Clarabel (explicitly); return the status, ``"solver_error"`` if it raised."""
    try:
        with warnings.catch_warnings():  # "inaccurate" is reported through the status
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=cp.CLARABEL, **tol.clarabel.cvxpy_options())
    except cp.SolverError:
        return "solver_error"
    return str(problem.status)


def extract_point(sc: ScaledModel, v: LmiVars, L_fixed_s: np.ndarray | None, printed: bool = False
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


def make_design(model: PolytopicErrorModel, sc: ScaledModel, status: str, Ls: np.ndarray,
                 Fs: np.ndarray, X1s: np.ndarray, X2s: np.ndarray, gamma: float,
                 tol: Tolerances, method: str, dt: float, margin_s: float | None = None
                 ) -> ObserverDesign:
    cert, rel, x_min = certificate41(sc, Ls, Fs, X1s, X2s, gamma)
    return ObserverDesign(
        L=sc.L_phys(Ls), gamma=float(gamma), F_star=sc.F_phys(Fs), X1=sc.X_phys(X1s),
        X2=sc.X_phys(X2s), status=status, certificate_max_eig=cert,
        certified=is_certified(cert, x_min, tol), box=model.box, method=method,
        certificate_rel=rel, x_min_eig=x_min, margin_s=margin_s, state_scale=sc.S.copy(),
        solve_time_s=dt, model=model)


def no_point(model: PolytopicErrorModel, sc: ScaledModel, status: str, method: str, dt: float,
              L: np.ndarray | None = None) -> ObserverDesign:
    p, n, ny, m = sc.p, sc.n, sc.ny, sc.B.shape[1]
    nan = np.full
    return ObserverDesign(
        L=nan((p, n, ny), np.nan) if L is None else L, gamma=math.nan, F_star=nan((m, n), np.nan),
        X1=nan((n, n), np.nan), X2=nan((n, n), np.nan), status=status,
        certificate_max_eig=nan((p, p), np.nan), certified=False, box=model.box, method=method,
        certificate_rel=nan((p, p), np.nan), state_scale=sc.S.copy(), solve_time_s=dt,
        model=model)
