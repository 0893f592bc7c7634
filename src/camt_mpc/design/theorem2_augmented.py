"""Offset-free observer design on the disturbance-augmented model: the LMI (OF4) on the loop
(OF3), solved by Clarabel and certified in numpy (docs/paper-notes.md, "Offset-free tracking").

Theorem 2's own change of variables (39) cannot be used here: it forces the unmeasured part of
the augmented model (motor speed, twist and the disturbance, an integrator) to be stable on its
own, and Clarabel reports it infeasible. Instead the design feedback F is fixed (the MPC's
F(-1), which meets (16) and (50) at every vertex) and the bounded-real condition of the loop
(OF3) in true deviation ``xi`` and augmented estimation error ``e_a`` is written with
``P = diag(P1, P2)`` and ``Y_j = P2 L_j``: it is then an LMI (OF4) in ``(P1, P2, Y_j,
gamma^2)`` at every pair (i, j), with the disturbance rate and the measurement noise as weighted
inputs (:data:`DEFAULT_RATE_WEIGHT`, :data:`DEFAULT_NOISE_WEIGHT`), and every pole of (OF3) is
required, with the same P, in the disk of :data:`DEFAULT_POLE_DISK`. ``L_j = P2^-1 Y_j``.
One stage by default (minimum gamma); ``refine_gain`` adds the second stage, the smallest
``sum_j ||Y_j||_F`` with ``gamma <= refine_gain gamma*`` and ``P2 >= p2_min I``.

Numerics as in :mod:`camt_mpc.design.theorem2`: scaled coordinates (the CAMT state scale and
``w_max`` for d), margins ``tol.lmi_margin``, Clarabel called explicitly and its status
checked, and the point re-certified in numpy (:func:`~.augmented.certificate_of3`:
the bounded-real matrix of (OF3) and the disk matrix rebuilt from the returned gains, every
pair's largest eigenvalue ``< -tol.certify_tol`` and ``P1, P2 > 0``) before a gain is returned.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from camt_mpc.design.augmented import (
    AugmentedModel,
    certificate_of3,
    closed_loop_matrices,
    closed_loop_poles,
    disk_matrix,
    loop_scale,
)
from camt_mpc.design.certificate import default_state_scale
from camt_mpc.design.lmi39 import SOLVED_STATUSES, solve_clarabel
from camt_mpc.errors import ConfigError, UncertifiedDesignError
from camt_mpc.model.lpv import observer_error_poles
from camt_mpc.paper import W_MAX_NM
from camt_mpc.serialize import finite_or_none
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

DEFAULT_RATE_WEIGHT = 30.0
"""N m/s per unit disturbance rate in (OF4): with DEFAULT_NOISE_WEIGHT it puts the CAMT's
disturbance-estimate pole near -4.9 1/s (10.0: -2.6, slower offset removal; 100.0: -9.7, more
noise in the torque; docs/paper-notes.md)."""

DEFAULT_NOISE_WEIGHT = 0.01
"""rad/s per unit measurement noise in (OF4): the encoder-class wheel-speed sensor of the EKF
peer (:mod:`camt_mpc.control.peers.ekf`)."""


DEFAULT_POLE_DISK = (150.0, 150.0)
"""``(q, r)`` (1/s) of the pole disk of (OF4): real parts in (-300, 0). Without it the noise
weight leaves the measured direction's pole free (it went to -800 ... -5400 depending on the
scaling, beyond what RK4 at 1-2 ms integrates); the disk removes that degeneracy (CAMT: fast
pole -197 1/s) and keeps the observer inside RK4's stability region for every admissible step
``SIM_DT_MAX_S = 2 ms``."""


def _check_disk(disk: tuple[float, float] | None) -> tuple[float, float] | None:
    if disk is None:
        return None
    allowed = "(q, r) (1/s) with 0 < r <= q, or None"
    try:
        q, r = (float(v) for v in disk)
    except (TypeError, ValueError):
        raise ConfigError("offset_free.pole_disk", disk, allowed) from None
    if not (math.isfinite(q) and math.isfinite(r) and 0 < r <= q):
        raise ConfigError("offset_free.pole_disk", disk, allowed)
    return q, r


@dataclass(frozen=True, eq=False)
class AugmentedDesign:
    """A certified offset-free observer design (physical units except P).

    Attributes
    ----------
    aug : AugmentedModel
    L : ndarray (p, n + n_d, n_y)
        Augmented observer gains ``[L_x,j; L_d,j]`` (state units and N m per rad/s).
    F : ndarray (m, n)
        The design feedback on xihat the certificate is for (as F* of Theorem 2).
    P : ndarray (2n + n_d, 2n + n_d)
        ``diag(P1, P2)`` of (OF4), in the scaled coordinates ``diag(loop_scale)``.
    gamma : float
        L2-gain bound from the disturbance rate delta (N m/s) to y (rad/s) of the point.
    gamma_min : float
        Minimum gamma of the first stage.
    certificate_max_eig, certificate_rel : ndarray (p, p)
        Largest eigenvalue of (OF3)'s bounded-real matrix per pair (scaled coordinates) and
        its relative value.
    p_min_eig : float
        Smallest eigenvalue of P (scaled).
    certified : bool
    status : str
        Clarabel status of the stage whose point is returned.
    state_scale : ndarray (n + n_d,)
    solve_time_s : float
    """

    aug: AugmentedModel
    L: np.ndarray
    F: np.ndarray
    P: np.ndarray
    gamma: float
    gamma_min: float
    certificate_max_eig: np.ndarray
    certificate_rel: np.ndarray
    p_min_eig: float
    certified: bool
    status: str
    state_scale: np.ndarray
    solve_time_s: float
    weights: tuple[float, float] = (1.0, 0.0)
    """``(rate_weight, noise_weight)`` of the design's inputs."""

    @property
    def certificate_margin(self) -> float:
        """Largest certificate eigenvalue over all pairs (< 0 when certified)."""
        return float(np.max(self.certificate_max_eig))

    def observer_poles(self) -> np.ndarray:
        """Eigenvalues of ``A_a,i - L_j C_a`` per pair, shape (p, p, n + n_d) (1/s)."""
        return observer_error_poles(self.aug.model, self.L)

    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues of (OF3) with F per pair (1/s)."""
        return closed_loop_poles(self.aug, self.F, self.L)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary."""
        poles = self.observer_poles()
        return {"method": "theorem2_augmented (OF4)", "certified": bool(self.certified),
                "status": self.status, "gamma": finite_or_none(self.gamma),
                "gamma_min": finite_or_none(self.gamma_min),
                "L": self.L[:, :, 0].tolist(), "F": self.F.tolist(),
                "N_s": self.aug.N_s.ravel().tolist(), "N_u": self.aug.N_u.ravel().tolist(),
                "certificate_max_eig": self.certificate_max_eig.tolist(),
                "certificate_rel": self.certificate_rel.tolist(),
                "p_min_eig": self.p_min_eig, "state_scale": self.state_scale.tolist(),
                "observer_poles": [[[str(z) for z in pj] for pj in pi] for pi in poles],
                "solve_time_s": self.solve_time_s}


def augmented_scale(aug: AugmentedModel, state_scale: Sequence[float] | None,
                    d_scale: float) -> np.ndarray:
    """Diagonal scaling of ``[xihat or e_x; d]``: the base model's design scale and
    ``d_scale`` (N m) for each disturbance."""
    Sx = default_state_scale(aug.base) if state_scale is None else np.asarray(state_scale, float)
    if Sx.shape != (aug.n,) or not np.all(np.isfinite(Sx)) or not np.all(Sx > 0):
        raise ConfigError("design.state_scale", np.asarray(state_scale).tolist(),
                          f"{aug.n} finite numbers > 0")
    if not (isinstance(d_scale, int | float) and math.isfinite(d_scale) and d_scale > 0):
        raise ConfigError("offset_free.d_scale", d_scale, "a number > 0 (N m)")
    return np.concatenate([Sx, np.full(aug.nd, float(d_scale))])


class _Lmi:
    """Scaled data, CVXPY variables and the (i, j) blocks of the LMI (OF4)."""

    def __init__(self, aug: AugmentedModel, S: np.ndarray, F: np.ndarray,
                 weights: tuple[float, float]) -> None:
        n, na, p = aug.n, aug.model.n, aug.base.p
        ny = aug.base.C.shape[0]
        self.aug, self.S, self.F, self.n, self.na, self.ny = aug, S, F, n, na, ny
        Dg = loop_scale(aug, S)
        zero_L = np.zeros((na, ny))
        self.A0 = []
        for i in range(p):
            row = []
            for j in range(p):
                A, E, C = closed_loop_matrices(aug, i, j, F, zero_L, weights[0], 0.0)
                row.append(A * Dg[None, :] / Dg[:, None])
            self.A0.append(row)
        self.E = E / Dg[:, None]
        self.C = C * Dg[None, :]
        self.Ca = aug.model.C * S[None, :]
        self.noise_weight = float(weights[1])
        self.P1 = cp.Variable((n, n), symmetric=True, name="P1")
        self.P2 = cp.Variable((na, na), symmetric=True, name="P2")
        self.Y = [cp.Variable((na, ny), name=f"Y{j + 1}") for j in range(p)]
        self.g2 = cp.Variable(name="gamma2")
        Zn = np.zeros
        self.P = cp.bmat([[self.P1, Zn((n, na))], [Zn((na, n)), self.P2]])

    def block(self, i: int, j: int) -> Any:
        n, na, ny = self.n, self.na, self.ny
        nw = self.E.shape[1]
        PA = self.P @ self.A0[i][j]
        YC = self.Y[j] @ self.Ca
        H = PA + PA.T - cp.bmat([[np.zeros((n, n)), np.zeros((n, na))],
                                 [np.zeros((na, n)), YC + YC.T]])
        PE = self.P @ self.E    # its noise column is -P2 L_j nw = -Y_j nw (linear in Y_j)
        PE = PE - self.noise_weight * cp.bmat([[np.zeros((n, ny))], [self.Y[j]]]) @ \
            np.hstack([np.zeros((ny, nw - ny)), np.eye(ny)])
        blk = cp.bmat([
            [H, PE, self.C.T],
            [PE.T, -self.g2 * np.eye(nw), np.zeros((nw, ny))],
            [self.C, np.zeros((ny, nw)), -np.eye(ny)],
        ])
        return 0.5 * (blk + blk.T)

    @property
    def size(self) -> int:
        return self.n + self.na + self.E.shape[1] + self.ny

    def disk_block(self, i: int, j: int, disk: tuple[float, float]) -> Any:
        """``[[-r P, P A + q P], [*, -r P]]`` of the pole disk, linear in (P, Y_j)."""
        q, r = disk
        n, na = self.n, self.na
        PA = self.P @ self.A0[i][j] - cp.bmat([[np.zeros((n, n)), np.zeros((n, na))],
                                               [np.zeros((na, n)), self.Y[j] @ self.Ca]])
        blk = cp.bmat([[-r * self.P, PA + q * self.P], [(PA + q * self.P).T, -r * self.P]])
        return 0.5 * (blk + blk.T)

    def constraints(self, margin: float, disk: tuple[float, float] | None) -> list[Any]:
        p = len(self.A0)
        cons = [self.P1 >> margin * np.eye(self.n), self.P2 >> margin * np.eye(self.na)]
        N = self.size
        cons += [self.block(i, j) << -margin * np.eye(N) for i in range(p) for j in range(p)]
        if disk is not None:
            N2 = 2 * (self.n + self.na)
            cons += [self.disk_block(i, j, disk) << -margin * np.eye(N2)
                     for i in range(p) for j in range(p)]
        return cons

    def point(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Scaled L (p, na, ny), P = diag(P1, P2) and gamma from the variable values."""
        P1 = np.asarray(self.P1.value, dtype=float)
        P2 = np.asarray(self.P2.value, dtype=float)
        P1, P2 = 0.5 * (P1 + P1.T), 0.5 * (P2 + P2.T)
        Ls = np.array([np.linalg.solve(P2, np.asarray(Y.value, dtype=float)) for Y in self.Y])
        P = np.block([[P1, np.zeros((self.n, self.na))], [np.zeros((self.na, self.n)), P2]])
        return Ls, P, math.sqrt(max(float(self.g2.value), 0.0))


def theorem2_augmented(aug: AugmentedModel, F: np.ndarray,
                       tol: Tolerances = DEFAULT_TOLERANCES, *,
                       state_scale: Sequence[float] | None = None, d_scale: float = W_MAX_NM,
                       rate_weight: float = DEFAULT_RATE_WEIGHT,
                       noise_weight: float = DEFAULT_NOISE_WEIGHT,
                       pole_disk: tuple[float, float] | None = DEFAULT_POLE_DISK,
                       refine_gain: float | None = None,
                       p2_min: float = 1.0) -> AugmentedDesign:
    """Offset-free observer design: the LMI (OF4) on the loop (OF3), certified in numpy.

    Parameters
    ----------
    aug : AugmentedModel
        From :func:`camt_mpc.design.augmented.augment` (observability already checked).
    F : ndarray (m, n)
        The design feedback on xihat (physical, ``u = N_u dhat + F xihat``); it must make
        ``A_l + B F`` Hurwitz at every vertex (otherwise (OF4) is infeasible).
    tol : Tolerances
    state_scale : sequence of float, optional
        Scaling of the base state (default :func:`default_state_scale`).
    d_scale : float
        Scaling of the disturbance state (N m); default the note's w_max = 10 N m.
    rate_weight : float
        N m/s per unit of the normalised disturbance rate (:data:`DEFAULT_RATE_WEIGHT`).
    noise_weight : float
        rad/s per unit of the normalised measurement noise (:data:`DEFAULT_NOISE_WEIGHT`);
        it makes the minimum-gamma point well posed (a larger L amplifies the noise).
    pole_disk : (float, float) or None
        ``(q, r)`` (1/s): every pole of (OF3) at every pair in the disk of centre -q, radius r
        with the same P (:data:`DEFAULT_POLE_DISK`); ``None`` drops it.
    refine_gain : float or None
        Second stage (>= 1): the smallest ``sum_j ||Y_j||_F`` with
        ``gamma <= refine_gain gamma*`` and ``P2 >= p2_min I`` (scaled), which bounds
        ``||L_j|| <= ||Y_j|| / p2_min`` and removes the arbitrariness of the minimum-gamma
        point (large gains); ``None`` returns the minimum-gamma point.
    p2_min : float
        Normalisation of the second stage (scaled coordinates).

    Returns
    -------
    AugmentedDesign
        Certified.

    Raises
    ------
    ConfigError
        A malformed F, scale or refine_gain.
    UncertifiedDesignError
        No point from Clarabel, or the numpy certificate fails at some pair (or P is not > 0).
    """
    F = np.atleast_2d(np.asarray(F, dtype=float))
    if F.shape != (aug.base.m, aug.n) or not np.all(np.isfinite(F)):
        raise ConfigError("offset_free.F", F.tolist(),
                          f"a finite ({aug.base.m}, {aug.n}) feedback gain")
    S = augmented_scale(aug, state_scale, d_scale)
    for name, val in (("offset_free.rate_weight", rate_weight),
                      ("offset_free.noise_weight", noise_weight)):
        if not (isinstance(val, int | float) and math.isfinite(val) and val >= 0):
            raise ConfigError(name, val, "a finite number >= 0")
    weights = (float(rate_weight), float(noise_weight))
    lmi = _Lmi(aug, S, F, weights)
    disk = _check_disk(pole_disk)
    cons = lmi.constraints(tol.lmi_margin, disk)
    t0 = time.perf_counter()
    status = solve_clarabel(cp.Problem(cp.Minimize(lmi.g2), cons), tol)
    if status not in SOLVED_STATUSES:
        raise UncertifiedDesignError("augmented Theorem 2 (OF4): the solver returned no point",
                                     math.nan, status)
    gamma_min = lmi.point()[2]
    if refine_gain is not None:
        if not (isinstance(refine_gain, int | float) and refine_gain >= 1):
            raise ConfigError("design.refine_gain", refine_gain, "a number >= 1 or None")
        cons2 = cons + [lmi.g2 <= (float(refine_gain) * gamma_min) ** 2,
                        lmi.P2 >> float(p2_min) * np.eye(lmi.na)]
        obj = cp.Minimize(sum(cp.norm(Y, "fro") for Y in lmi.Y))
        status = solve_clarabel(cp.Problem(obj, cons2), tol)
        if status not in SOLVED_STATUSES:
            raise UncertifiedDesignError("augmented Theorem 2 (OF4), gain refinement: the "
                                         "solver returned no point", math.nan, status)
    dt = time.perf_counter() - t0
    Ls, P, gamma = lmi.point()
    L = Ls * S[None, :, None]
    cert, rel, p_min = certificate_of3(aug, F, L, P, gamma, scale=S, weights=weights)
    if disk is not None:   # the pole region is certified like (OF3): per pair, in numpy
        disk_eig = np.array([[np.linalg.eigvalsh(disk_matrix(aug, i, j, F, L[j], P, disk, S))[-1]
                              for j in range(aug.base.p)] for i in range(aug.base.p)])
        cert = np.maximum(cert, disk_eig)
    ok = bool(np.all(np.isfinite(cert)) and np.all(cert < -tol.certify_tol) and p_min > 0
              and np.all(np.isfinite(L)))
    des = AugmentedDesign(aug=aug, L=L, F=F.copy(), P=P, gamma=gamma, gamma_min=gamma_min,
                          certificate_max_eig=cert, certificate_rel=rel, p_min_eig=p_min,
                          certified=ok, status=status, state_scale=S, solve_time_s=dt,
                          weights=weights)
    if not ok:
        margin = float(np.max(cert)) if np.all(np.isfinite(cert)) else math.nan
        raise UncertifiedDesignError("augmented Theorem 2 (OF4): the solver point fails the "
                                     "numpy certificate of (OF3) or P > 0", margin, status)
    return des


__all__ = ["AugmentedDesign", "augmented_scale", "theorem2_augmented"]
