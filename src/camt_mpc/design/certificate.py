"""Scaled design data and the numpy certificate of the true bounded-real condition (41)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from camt_mpc.design.svd import output_svd
from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import PolytopicErrorModel
from camt_mpc.paper import STATE_SCALE
from camt_mpc.settings import Tolerances


@dataclass(frozen=True, eq=False)
class ScaledModel:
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
    def build(cls, model: PolytopicErrorModel, state_scale: Sequence[float] | None) -> ScaledModel:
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


def certificate41(sc: ScaledModel, Ls: np.ndarray, Fs: np.ndarray, X1s: np.ndarray, X2s: np.ndarray,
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


def is_certified(cert: np.ndarray, x_min: float, tol: Tolerances) -> bool:
    return bool(np.all(np.isfinite(cert)) and np.all(cert < -tol.certify_tol) and x_min > 0)
