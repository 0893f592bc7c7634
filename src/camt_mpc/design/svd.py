"""The SVD change of variables of Theorem 2 (Ho and Lu [45], erratum E9).

``C = U [S 0] V^T``; with ``X2 = V diag(X11, X22) V^T`` there is ``Xbar2 = U S X11 S^-1 U^T``
with ``C X2 = Xbar2 C``, so that ``Z_j = L_j Xbar2`` makes (42) linear (39).
"""

from __future__ import annotations

from typing import Any

import cvxpy as cp
import numpy as np
import scipy.linalg

from camt_mpc.errors import ConfigError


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
