"""The per-step LMI problem of the online MPC: Theorem 1 (15)-(18) plus (50), scaled.

Sign convention ``u = +F x`` (note section 2.4). With the Euler model (11)
``x+ = Ab_l x + Bb u + Eb wb``, ``||wb|| <= 1``, the problem at step k is

    min gamma  over Q = Q^T, Y, Z = Z^T, gamma, beta

    (16)_l  [[(1-alpha) Q, 0, (Ab_l Q + Bb Y)^T, Q Lh^T, Y^T Rh^T],
             [0, alpha I, Eb^T, 0, 0],
             [Ab_l Q + Bb Y, Eb, Q, 0, 0],
             [Lh Q, 0, 0, gamma I, 0],
             [Rh Y, 0, 0, 0, gamma I]]                                >= 0,  l = 1..p
    (17)_l  [[1 - beta, 0, v_l^T], [0, beta I, Eb^T], [v_l, Eb, Q]]    >= 0,  l = 1..p
            with v_l = (Ab_l + Bb F(k-1)) x(k)
    (18)    [[Q, Y^T], [Y, Z]] >= 0,   Z_jj <= ub_j^2
    (50)_l  -(A_l Q + Q A_l^T + B Y + Y^T B^T - 2 eps Q)              >= 0   (continuous A_l, B)
    floor   Q - q_min I >= 0

and ``F(k) = Y Q^-1``. Lh = L^{1/2}, Rh = R^{1/2} (E5/E6 corrections: the printed (22) and (24)
are wrong, (16)-(17) as printed are right once E_l = Eb). The (1, 2)-block ``0`` of (17) and the
``beta I`` block make ``0 <= beta <= 1`` implicit.

Everything here is in *scaled* coordinates: ``x = S xs``, ``u = diag(ub) us`` and the cost
multiplied by ``cost_scale``; :class:`Scaling` maps between physical and scaled quantities. The
problem is defined once, as the numpy function :func:`lmi_blocks`; its standard LMI form
(:meth:`OnlineProblem.lmi_form`) is derived from it by evaluation, so every solver -- the CVXPY
reference, Clarabel's own API, the tailored interior-point method -- solves the same problem and
is verified by the same code (:func:`verify`).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel, discretize_euler
from camt_mpc.model.params import VehicleParams
from camt_mpc.paper import (
    ALPHA,
    COST_SCALE,
    EPS,
    Q_MIN,
    SAMPLING_PERIOD_S,
    STATE_SCALE,
    THETA_BOX,
    U_MAX_NM,
    W_MAX_NM,
    bryson_weights,
)


@dataclass(frozen=True)
class Scaling:
    """Diagonal state/input scaling ``x = S xs``, ``u = U us`` and a cost factor.

    Attributes
    ----------
    state : ndarray (n,)
        Diagonal of S, in state units (rad/s, rad/s, rad for the CAMT).
    input : ndarray (m,)
        Diagonal of U (N m); the input bound ub, so that ``|us| <= 1``.
    cost_scale : float
        Factor applied to the weights L and R (gamma_scaled = cost_scale * gamma).
    """

    state: np.ndarray
    input: np.ndarray
    cost_scale: float = COST_SCALE

    def x_to_scaled(self, x: np.ndarray) -> np.ndarray:
        """Physical error state -> scaled."""
        return np.asarray(x, dtype=float) / self.state

    def F_to_scaled(self, F: np.ndarray) -> np.ndarray:
        """Physical gain (N m per state unit) -> scaled gain ``U^-1 F S``."""
        return np.asarray(F, dtype=float) * self.state[None, :] / self.input[:, None]

    def F_to_physical(self, Fs: np.ndarray) -> np.ndarray:
        """Scaled gain -> physical gain ``U Fs S^-1``."""
        return np.asarray(Fs, dtype=float) * self.input[:, None] / self.state[None, :]

    def gamma_to_physical(self, gamma_s: float) -> float:
        """Scaled cost bound -> physical cost bound."""
        return float(gamma_s) / self.cost_scale


@dataclass(frozen=True)
class OnlineProblemSettings:
    """Tuning of the online problem (physical units).

    Attributes
    ----------
    T : float
        Sampling period (s); Euler discretisation (11).
    u_max : sequence of float
        Input bound ub (N m) on ``u = T_m - T_m*``, eq. (13)/(18).
    w_max : sequence of float
        Bound on the disturbance ``w~`` (N m); ``Eb = T E diag(w_max)`` (note 2.6).
    L_weight, R_weight : ndarray
        State and input weights of the cost (21) (physical units).
    alpha : float
        S-procedure multiplier of (16), fixed, in (0, 1).
    eps : float or None
        Decay-rate bound of (50) (1/s, < 0); ``None`` drops (50).
    q_min : float
        Floor ``Q >= q_min I`` in scaled coordinates (0 disables it).
    state_scale : sequence of float
        Diagonal of the state scaling S.
    cost_scale : float
        Cost factor (numerics only).
    """

    T: float
    u_max: Sequence[float]
    w_max: Sequence[float]
    L_weight: np.ndarray
    R_weight: np.ndarray
    alpha: float = ALPHA
    eps: float | None = EPS
    q_min: float = Q_MIN
    state_scale: Sequence[float] = STATE_SCALE
    cost_scale: float = COST_SCALE

    def __post_init__(self) -> None:
        if not self.T > 0:
            raise ConfigError("controller.T", self.T, "a sampling period > 0 s")
        if not 0 < self.alpha < 1:
            raise ConfigError("controller.alpha", self.alpha, "a number in (0, 1)")
        if self.eps is not None and not self.eps < 0:
            raise ConfigError("controller.eps", self.eps, "a number < 0 (1/s), or none")
        if not self.q_min >= 0:
            raise ConfigError("controller.q_min", self.q_min, "a number >= 0")
        for name in ("u_max", "w_max", "state_scale"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 1 or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
                raise ConfigError(f"controller.{name}", getattr(self, name),
                                  "a list of finite numbers > 0")


@dataclass(frozen=True)
class OnlineProblem:
    """Everything of the online problem that is fixed during a run, in scaled coordinates.

    Build with :meth:`from_model`. The per-step data are the scaled state estimate ``xs`` and the
    scaled previous gain ``Fs_prev``.

    Attributes
    ----------
    Ab : ndarray (p, n, n)
        Discrete vertex matrices (Euler).
    Bb : ndarray (n, m)
    Eb : ndarray (n, nw)
    Ac : ndarray (p, n, n)
        Continuous vertex matrices, for (50).
    Bc : ndarray (n, m)
    Lh : ndarray (n, n)
        ``(cost_scale L_s)^{1/2}``.
    Rh : ndarray (m, m)
        ``(cost_scale R_s)^{1/2}``.
    alpha, eps, q_min : float
        See :class:`OnlineProblemSettings` (``eps = nan`` when (50) is dropped).
    scaling : Scaling
    """

    Ab: np.ndarray
    Bb: np.ndarray
    Eb: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Lh: np.ndarray
    Rh: np.ndarray
    alpha: float
    eps: float
    q_min: float
    scaling: Scaling

    def __post_init__(self) -> None:
        for name in ("Ab", "Bb", "Eb", "Ac", "Bc", "Lh", "Rh"):
            arr = np.asarray(getattr(self, name))
            if np.iscomplexobj(arr) or not np.all(np.isfinite(arr)):
                raise ValueError(f"OnlineProblem.{name} must be real and finite")
        for name in ("alpha", "q_min"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"OnlineProblem.{name} must be finite, got {getattr(self, name)}")
        if np.isinf(self.eps):
            raise ValueError(f"OnlineProblem.eps must be finite or nan, got {self.eps}")

    @classmethod
    def from_model(cls, model: PolytopicErrorModel, settings: OnlineProblemSettings
                   ) -> OnlineProblem:
        """Scale and discretise a polytopic error model for the online MPC."""
        n, m = model.n, model.m
        S = np.asarray(settings.state_scale, dtype=float)
        U = np.asarray(settings.u_max, dtype=float)
        wmax = np.asarray(settings.w_max, dtype=float)
        if S.shape != (n,):
            raise ConfigError("controller.state_scale", list(S), f"{n} numbers > 0")
        if U.shape != (m,):
            raise ConfigError("controller.u_max", list(U), f"{m} numbers > 0")
        if wmax.shape != (model.E.shape[1],):
            raise ConfigError("controller.w_max", list(wmax), f"{model.E.shape[1]} numbers > 0")
        Lw = np.atleast_2d(np.asarray(settings.L_weight, dtype=float))
        Rw = np.atleast_2d(np.asarray(settings.R_weight, dtype=float))
        if Lw.shape != (n, n) or not np.allclose(Lw, Lw.T) or np.linalg.eigvalsh(Lw).min() < 0:
            raise ConfigError("controller.L_weight", Lw.tolist(), f"a symmetric PSD {n}x{n} matrix")
        if Rw.shape != (m, m) or not np.allclose(Rw, Rw.T) or np.linalg.eigvalsh(Rw).min() <= 0:
            raise ConfigError("controller.R_weight", Rw.tolist(), f"a symmetric PD {m}x{m} matrix")
        Si = 1.0 / S
        Ab, Ac = [], []
        for A in model.A_vertices:
            Ad, Bd = discretize_euler(A, model.B, settings.T)
            Ab.append(Si[:, None] * Ad * S[None, :])
            Ac.append(Si[:, None] * A * S[None, :])
        Bb = Si[:, None] * Bd * U[None, :]
        Eb = Si[:, None] * (settings.T * model.E) * wmax[None, :]
        Bc = Si[:, None] * model.B * U[None, :]
        c = settings.cost_scale
        Ls = c * S[:, None] * Lw * S[None, :]
        Rs = c * U[:, None] * Rw * U[None, :]
        return cls(np.array(Ab), Bb, Eb, np.array(Ac), Bc, _psd_sqrt(Ls), _psd_sqrt(Rs),
                   float(settings.alpha),
                   float("nan") if settings.eps is None else float(settings.eps),
                   float(settings.q_min), Scaling(S, U, c))

    # ----------------------------------------------------------------- dimensions
    @property
    def n(self) -> int:
        """State dimension."""
        return self.Bb.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self.Bb.shape[1]

    @property
    def nw(self) -> int:
        """Disturbance dimension."""
        return self.Eb.shape[1]

    @property
    def p(self) -> int:
        """Number of vertices."""
        return self.Ab.shape[0]

    @property
    def has_coupling(self) -> bool:
        """Whether (50) is imposed."""
        return bool(np.isfinite(self.eps))

    @property
    def n_vars(self) -> int:
        """Number of scalar decision variables ``n(n+1)/2 + m n + m(m+1)/2 + 2``."""
        n, m = self.n, self.m
        return n * (n + 1) // 2 + m * n + m * (m + 1) // 2 + 2

    # ----------------------------------------------------------------- variables
    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """Decision vector -> ``(Q, Y, Z, gamma, beta)``.

        Layout: upper triangle of Q row by row, Y row-major, upper triangle of Z, gamma, beta.
        """
        n, m = self.n, self.m
        z = np.asarray(z, dtype=float)
        (qi, qj), (zi, zj) = _triu(n), _triu(m)
        nq, nz = len(qi), len(zi)
        Q = np.empty((n, n))
        Q[qi, qj] = z[:nq]
        Q[qj, qi] = z[:nq]
        Y = z[nq:nq + m * n].reshape(m, n)
        k = nq + m * n
        Z = np.empty((m, m))
        Z[zi, zj] = z[k:k + nz]
        Z[zj, zi] = z[k:k + nz]
        k += nz
        return Q, Y, Z, float(z[k]), float(z[k + 1])

    def pack(self, Q: np.ndarray, Y: np.ndarray, Z: np.ndarray, gamma: float,
             beta: float) -> np.ndarray:
        """Inverse of :meth:`unpack` (symmetric parts are taken from the upper triangles)."""
        Q, Y, Z = np.asarray(Q, float), np.atleast_2d(np.asarray(Y, float)), np.atleast_2d(Z)
        return np.concatenate([Q[np.triu_indices(self.n)], Y.reshape(-1),
                               np.asarray(Z, float)[np.triu_indices(self.m)], [gamma, beta]])

    def objective(self) -> np.ndarray:
        """Cost vector c of ``min c^T z`` (selects gamma)."""
        c = np.zeros(self.n_vars)
        c[-2] = 1.0
        return c

    # ----------------------------------------------------------------- blocks
    def vertex_images(self, xs: np.ndarray, Fs_prev: np.ndarray) -> np.ndarray:
        """``v_l = (Ab_l + Bb F(k-1)) x(k)`` of (17), shape (p, n), scaled (read-only).

        The images of the last data are kept: the solver, the tie-break and the verification
        of one sample ask for the same ones.
        """
        xs = real_array("xs", xs, 1)
        Fs_prev = real_array("Fs_prev", Fs_prev, 2)
        key = (xs.shape, Fs_prev.shape, xs.tobytes(), Fs_prev.tobytes())
        memo = self.__dict__.get("_vertex_memo")
        if memo is not None and memo[0] == key:
            return memo[1]
        V = self.Ab @ xs + (self.Bb @ (Fs_prev @ xs))[None, :]
        V.flags.writeable = False
        object.__setattr__(self, "_vertex_memo", (key, V))   # a cache, not a field
        return V

    def block_names(self) -> list[str]:
        """Names of the PSD blocks in the order :func:`lmi_blocks` returns them."""
        names = [f"(16)_{l + 1}" for l in range(self.p)]
        names += [f"(17)_{l + 1}" for l in range(self.p)]
        names += ["(18)"] + [f"(18) Z_{j + 1}{j + 1} <= ub^2" for j in range(self.m)]
        if self.has_coupling:
            names += [f"(50)_{l + 1}" for l in range(self.p)]
        if self.q_min > 0:
            names += ["Q >= q_min I"]
        return names

    def block_sizes(self) -> list[int]:
        """Sizes of the PSD blocks (1 for scalar inequalities)."""
        n, m, nw = self.n, self.m, self.nw
        sizes = [2 * n + nw + n + m] * self.p + [1 + nw + n] * self.p + [n + m] + [1] * m
        if self.has_coupling:
            sizes += [n] * self.p
        if self.q_min > 0:
            sizes += [n]
        return sizes

    def lmi_form(self, xs: np.ndarray, Fs_prev: np.ndarray
                 ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Standard LMI form ``G_b(z) = F0_b + sum_i z_i F_b[i] >= 0`` for every block b.

        Returns
        -------
        F0 : list of ndarray (s_b, s_b)
        Fi : list of ndarray (n_vars, s_b, s_b)

        Only the F0 of the (17) blocks depends on ``(xs, Fs_prev)``; everything is obtained by
        evaluating :func:`lmi_blocks`, which is affine in z.
        """
        F0 = lmi_blocks(self, xs, Fs_prev, np.zeros(self.n_vars))
        Fi = [np.empty((self.n_vars, *b.shape)) for b in F0]
        for i in range(self.n_vars):
            e = np.zeros(self.n_vars)
            e[i] = 1.0
            for b, G in enumerate(lmi_blocks(self, xs, Fs_prev, e)):
                Fi[b][i] = G - F0[b]
        return F0, Fi


_FLOAT = np.dtype(float)


def real_array(name: str, value, ndim: int | None = None) -> np.ndarray:
    """``value`` as a float array; a complex (or non-numeric) value is a :class:`ValueError`
    naming ``name`` (never silently cast to its real part). ``ndim`` 1 flattens, 2 makes 2-d."""
    if type(value) is np.ndarray and value.dtype == _FLOAT and (ndim is None
                                                                 or value.ndim == ndim):
        return value    # the hot path: already a real float array of the right rank
    arr = np.asarray(value)
    if np.iscomplexobj(arr):
        raise ValueError(f"{name} must be real, got a complex array (dtype {arr.dtype})")
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be an array of real numbers, got dtype {arr.dtype}")
    arr = arr.astype(float, copy=False)
    if ndim == 1:
        return arr.reshape(-1)
    if ndim == 2:
        return np.atleast_2d(arr)
    return arr


@functools.cache
def _triu(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the upper triangle of an n x n matrix, row by row."""
    return np.triu_indices(n)


def lmi_blocks(prob: OnlineProblem, xs: np.ndarray, Fs_prev: np.ndarray,
               z: np.ndarray) -> list[np.ndarray]:
    """Evaluate every LMI block of the online problem at decision vector ``z`` (scaled).

    A point is feasible when every returned matrix is positive semidefinite. The order is that
    of :meth:`OnlineProblem.block_names`.
    """
    Q, Y, Z, gamma, beta = prob.unpack(z)
    n, m, nw = prob.n, prob.m, prob.nw
    Eb = prob.Eb
    blocks: list[np.ndarray] = []
    zn_nw, zn, zm_n = np.zeros((n, nw)), np.zeros((n, n)), np.zeros((m, n))
    for Ab in prob.Ab:
        AQBY = Ab @ Q + prob.Bb @ Y
        LQ = prob.Lh @ Q
        RY = prob.Rh @ Y
        blocks.append(np.block([
            [(1 - prob.alpha) * Q, zn_nw, AQBY.T, LQ.T, RY.T],
            [zn_nw.T, prob.alpha * np.eye(nw), Eb.T, np.zeros((nw, n)), np.zeros((nw, m))],
            [AQBY, Eb, Q, zn, zm_n.T],
            [LQ, zn_nw, zn, gamma * np.eye(n), zm_n.T],
            [RY, np.zeros((m, nw)), zm_n, zm_n, gamma * np.eye(m)],
        ]))
    for v in prob.vertex_images(xs, Fs_prev):
        blocks.append(np.block([
            [np.array([[1.0 - beta]]), np.zeros((1, nw)), v[None, :]],
            [np.zeros((nw, 1)), beta * np.eye(nw), Eb.T],
            [v[:, None], Eb, Q],
        ]))
    blocks.append(np.block([[Q, Y.T], [Y, Z]]))
    for j in range(m):
        blocks.append(np.array([[1.0 - Z[j, j]]]))
    if prob.has_coupling:
        for Ac in prob.Ac:
            G = Ac @ Q + prob.Bc @ Y
            blocks.append(-(G + G.T - 2.0 * prob.eps * Q))
    if prob.q_min > 0:
        blocks.append(Q - prob.q_min * np.eye(n))
    return blocks


def lmi_blocks_expr(prob: OnlineProblem, z, v_params) -> list:
    """The blocks ``G_b(z)`` as CVXPY expressions of a variable ``z`` (n_vars,) and parameters
    ``v_params`` (p vectors v_l of (17)), derived from :meth:`OnlineProblem.lmi_form` (so from
    :func:`lmi_blocks`, the one definition of the problem)."""
    import cvxpy as cp

    n, nw = prob.n, prob.nw
    F0, Fi = prob.lmi_form(np.zeros(n), np.zeros((prob.m, n)))
    names = prob.block_names()
    out = []
    for b, (f0, fb) in enumerate(zip(F0, Fi, strict=True)):
        s = f0.shape[0]
        flat = fb.reshape(prob.n_vars, s * s).T          # (s*s, n_vars)
        expr = f0.reshape(-1) + flat @ z
        if names[b].startswith("(17)_"):
            l = int(names[b][5:]) - 1
            sel = np.zeros((s * s, n))
            for k in range(n):
                sel[0 * s + (1 + nw + k), k] = 1.0
                sel[(1 + nw + k) * s + 0, k] = 1.0
            expr = expr + sel @ v_params[l]
        out.append(cp.reshape(expr, (s, s), order="C"))
    return out


def paper_settings(u_max: float = U_MAX_NM, **overrides) -> OnlineProblemSettings:
    """The note's online settings (T = 0.01 s, ub, w_max = 10 N m, Bryson weights, alpha,
    eps, q_min), with keyword overrides."""
    L, R = bryson_weights(u_max)
    kw = dict(T=SAMPLING_PERIOD_S, u_max=[u_max], w_max=[W_MAX_NM], L_weight=L, R_weight=R)
    kw.update(overrides)
    return OnlineProblemSettings(**kw)


def paper_problem(u_max: float = U_MAX_NM, **overrides) -> OnlineProblem:
    """The online problem of the paper's vehicle on the +-0.58 box with :func:`paper_settings`."""
    model = PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(*THETA_BOX))
    return OnlineProblem.from_model(model, paper_settings(u_max, **overrides))


def _psd_sqrt(M: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
