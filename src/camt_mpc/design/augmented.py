"""The disturbance-augmented polytopic model of the offset-free design, its checks and the
numpy certificate of the augmented bounded-real condition (docs/paper-notes.md, section
"Offset-free tracking").

A constant load torque ``d`` (N m, at the wheel for the CAMT: ``E_d = E``) is added to the
error model (9) as a state (Pannocchia and Rawlings 2003; Maeder, Borrelli and Morari 2009):

    x' = A(theta) x + B u + E_d d,    d' = delta,    y = C x                    (OF1)

i.e. ``x_a = [x; d]``, ``A_a(theta) = [[A(theta), E_d], [0, 0]]``, ``B_a = [B; 0]``,
``C_a = [C, 0]``; ``delta`` (N m/s) is the rate of the disturbance (a step of the grade is an
impulse of delta). Only ``y = omega_w - omega_w*`` is measured.

Observability (checked at every vertex l, :func:`check_observability`): ``(A_a,l, C_a)`` is
observable iff ``(A_l, C)`` is observable and ``rank [[A_l, E_d], [C, 0]] = n + n_d`` (the
continuous-time form of Pannocchia and Rawlings' Lemma 1; it needs ``n_d <= n_y``). For the
CAMT, ``A x + E d = 0, C x = 0`` gives ``x2 = 0 -> x1 = 0 -> x3 = 0 -> d = 0`` (k_f, i > 0):
observable at every theta.

Steady-state target (:func:`target_maps`): ``[[A_l, B], [C, 0]] [N_s; N_u] = [-E_d; 0]`` at
every vertex; the offset-free design needs the *same* ``(N_s, N_u)`` at every vertex (a target
independent of theta), which then solves ``A(theta) N_s + B N_u + E_d = 0`` on the whole box
and gives ``(A_i - A_j) N_s = 0``. For the CAMT (theta multiplies x2 only):
``N_s = [0, 0, 1/k_f]^T``, ``N_u = 1/i`` -- the shift of (5) by ``d``: ``phi_t = phi* + d/k_f``,
``T_m,t = T_m* + d/i``.

Closed loop of the design. With the offset-free law ``u = N_u dhat + F xihat``,
``xihat = xhat - N_s dhat`` and the augmented estimation error ``e_a = x_a - xhat_a``, the
observer-controller loop at vertex pair (i true, j measured) is

    [xihat; e_a]' = A_cl,ij [xihat; e_a] + [0; E_a] delta,   y = [C, C_a] [xihat; e_a]

    A_cl,ij = [[A_j + B F,  T L_j C_a], [Delta_ij, A_a,i - L_j C_a]],                 (OF2)
    T = [I_n, -N_s],   Delta_ij = [A_i - A_j; 0],   E_a = [0; I_nd]

(the target identities remove every ``dhat`` term from the xihat equation and
``(A_i - A_j) N_s = 0`` the ``dhat`` part of the scheduling mismatch). (OF2) has the structure of
(41) with ``L_j C`` replaced by ``T L_j C_a`` and a non-square coupling block; for ``n_d = 0``
(``T = I``, ``A_a = A``) it is the loop of (41). It is jointly affine in the
weights ``rho_i(theta) rho_j(thetahat)``, so the ``p^2`` pairs cover the box, as in note 3.4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import PolytopicErrorModel

RANK_TOL = 1e-9
"""Relative singular-value threshold of the rank and observability tests."""


@dataclass(frozen=True, eq=False)
class AugmentedModel:
    """The base error model, its disturbance augmentation (OF1) and the target maps.

    Attributes
    ----------
    base : PolytopicErrorModel
        The error model (9)-(10) of the plant (n states).
    model : PolytopicErrorModel
        The augmented model: ``A_a`` vertices, ``B_a``, ``E = E_a = [0; I]`` (the disturbance
        rate), ``C_a`` (n + n_d states).
    E_d : ndarray (n, n_d)
        Direction in which the constant disturbance enters (N m -> state rate).
    N_s : ndarray (n, n_d)
        Steady-state shift of the error state per unit disturbance (state units per N m).
    N_u : ndarray (m, n_d)
        Steady-state input per unit disturbance (N m per N m).
    """

    base: PolytopicErrorModel
    model: PolytopicErrorModel
    E_d: np.ndarray
    N_s: np.ndarray
    N_u: np.ndarray

    @property
    def n(self) -> int:
        """States of the base model."""
        return self.base.n

    @property
    def nd(self) -> int:
        """Disturbance states."""
        return self.E_d.shape[1]

    @property
    def T(self) -> np.ndarray:
        """``[I_n, -N_s]``: maps ``xhat_a`` to ``xihat = xhat - N_s dhat`` (OF2)."""
        return np.hstack([np.eye(self.n), -self.N_s])

    def delta(self, i: int, j: int) -> np.ndarray:
        """``Delta_ij = [A_i - A_j; 0]`` of (OF2), shape (n + n_d, n)."""
        b = self.base
        return np.vstack([b.A_vertices[i] - b.A_vertices[j], np.zeros((self.nd, self.n))])


def augment(model: PolytopicErrorModel, E_d: np.ndarray | None = None) -> AugmentedModel:
    """Build (OF1) for the constant disturbance direction ``E_d`` (default: the model's E,
    the load torque at the wheel) and check it.

    Raises
    ------
    ConfigError
        ``offset_free.disturbance``: ``E_d`` is not finite, has the wrong number of rows, more
        columns than outputs, or makes the augmentation unobservable at some vertex; or the
        steady-state target does not exist or depends on theta (:func:`target_maps`).
    """
    E_d = np.asarray(model.E if E_d is None else E_d, dtype=float)
    if E_d.ndim == 1:
        E_d = E_d[:, None]
    n, ny = model.n, model.C.shape[0]
    if E_d.ndim != 2 or E_d.shape[0] != n or E_d.shape[1] < 1 or not np.all(np.isfinite(E_d)):
        raise ConfigError("offset_free.disturbance", np.asarray(E_d).tolist(),
                          f"a finite ({n}, n_d) matrix with n_d >= 1")
    nd = E_d.shape[1]
    if nd > ny:
        raise ConfigError("offset_free.disturbance", E_d.tolist(),
                          f"at most n_y = {ny} disturbance directions: with {nd} constant "
                          f"disturbances and {ny} measured output(s) the augmented model is "
                          "unobservable (Pannocchia and Rawlings, Lemma 1)")
    na = n + nd
    A0 = np.zeros((na, na))
    A0[:n, :n] = model.A0
    A0[:n, n:] = E_d
    A_th = np.zeros((model.box.q, na, na))
    A_th[:, :n, :n] = model.A_theta
    B_a = np.vstack([model.B, np.zeros((nd, model.m))])
    E_a = np.vstack([np.zeros((n, nd)), np.eye(nd)])
    C_a = np.hstack([model.C, np.zeros((ny, nd))])
    aug = PolytopicErrorModel.from_affine(A0, A_th, B_a, E_a, C_a, model.box)
    check_observability(model, aug, E_d)
    N_s, N_u = target_maps(model, E_d)
    return AugmentedModel(model, aug, E_d, N_s, N_u)


def _pbh_margin(A: np.ndarray, C: np.ndarray) -> float:
    """``min_lambda sigma_min([lambda I - A; C]) / max(1, ||A||)`` over the eigenvalues of A:
    zero (to rounding) iff (A, C) is unobservable (Popov-Belevitch-Hautus test)."""
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A, 2)), float(np.linalg.norm(C, 2)))
    worst = np.inf
    for lam in np.linalg.eigvals(A):
        M = np.vstack([lam * np.eye(n) - A, C.astype(complex)])
        worst = min(worst, float(np.linalg.svd(M, compute_uv=False)[-1]))
    return worst / scale


def check_observability(model: PolytopicErrorModel, aug: PolytopicErrorModel,
                        E_d: np.ndarray) -> np.ndarray:
    """Check that ``(A_a,l, C_a)`` is observable at every vertex l (module docstring).

    The test is done in the balanced coordinates of the base model's default design scaling
    (so that the rad/s, rad and N m entries are comparable) by PBH on the augmented pair, and
    the two conditions of Lemma 1 are reported separately when it fails.

    Returns
    -------
    ndarray (p,)
        The relative PBH margin of each vertex (> RANK_TOL).

    Raises
    ------
    ConfigError
        ``offset_free.disturbance``, naming the vertex and the failing condition.
    """
    from camt_mpc.design.certificate import default_state_scale

    n, nd = model.n, E_d.shape[1]
    S = np.concatenate([default_state_scale(model), np.ones(nd)])
    margins = np.empty(model.p)
    for l, Aa in enumerate(aug.A_vertices):
        As = Aa * S[None, :] / S[:, None]
        Cs = aug.C * S[None, :]
        margins[l] = _pbh_margin(As, Cs)
        if margins[l] > RANK_TOL:
            continue
        A_l = model.A_vertices[l]
        if _pbh_margin(As[:n, :n], Cs[:, :n]) <= RANK_TOL:
            why = f"(A_{l + 1}, C) itself is unobservable"
        else:
            why = (f"rank [[A_{l + 1}, E_d], [C, 0]] < n + n_d = {n + nd}: the disturbance "
                   "cannot be told apart from the state from y alone")
        raise ConfigError("offset_free.disturbance", E_d.tolist(),
                          f"a disturbance direction that keeps the augmented model observable "
                          f"at every vertex; at vertex {l + 1} (theta = "
                          f"{model.box.vertices()[l].tolist()}) {why}"
                          f" (PBH margin {margins[l]:.2e}, A_l = {A_l.tolist()})")
    return margins


def target_maps(model: PolytopicErrorModel, E_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(N_s, N_u)`` with ``A_l N_s + B N_u + E_d = 0`` and ``C N_s = 0`` at every vertex.

    Raises
    ------
    ConfigError
        ``offset_free.disturbance`` if the target system is not square (m != n_y) or singular
        at a vertex, or its solution differs between vertices (the target would depend on
        theta, and (OF2) would keep a dhat term).
    """
    n, m, ny = model.n, model.m, model.C.shape[0]
    if m != ny:
        raise ConfigError("offset_free.disturbance", E_d.tolist(),
                          f"a model with as many inputs as outputs (m = {m}, n_y = {ny}) so "
                          "that the steady-state target is unique")
    rhs = np.vstack([-E_d, np.zeros((ny, E_d.shape[1]))])
    sols = []
    for l, A_l in enumerate(model.A_vertices):
        K = np.block([[A_l, model.B], [model.C, np.zeros((ny, m))]])
        sv = np.linalg.svd(K, compute_uv=False)
        if sv[-1] <= RANK_TOL * sv[0]:
            raise ConfigError("offset_free.disturbance", E_d.tolist(),
                              f"a model whose target system [[A, B], [C, 0]] is nonsingular; "
                              f"it is singular at vertex {l + 1}")
        sols.append(np.linalg.solve(K, rhs))
    ref = sols[0]
    for l, s in enumerate(sols[1:], start=2):
        if not np.allclose(s, ref, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(ref).max())):
            raise ConfigError("offset_free.disturbance", E_d.tolist(),
                              "a disturbance whose steady-state target does not depend on "
                              f"theta; vertices 1 and {l} give different targets "
                              f"{ref.ravel().tolist()} and {s.ravel().tolist()}")
    return ref[:n].copy(), ref[n:].copy()


def closed_loop_matrices(aug: AugmentedModel, i: int, j: int, F: np.ndarray, L_j: np.ndarray,
                         rate_weight: float = 1.0, noise_weight: float = 0.0
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_cl,ij, E_cl, C_cl)`` of (OF3), the loop in the coordinates ``(xi, e_a)`` (physical).

    The inputs are the normalised disturbance rate (``delta = rate_weight * w_1``, N m/s) and
    the normalised measurement noise (``y_meas = y + noise_weight * w_2``, rad/s):
    ``E_cl = [[-N_s rw, 0], [E_a rw, -L_j nw]]``.

    Parameters
    ----------
    aug : AugmentedModel
    i, j : int
        Vertex of the true theta (i) and of the measured thetahat (j).
    F : ndarray (m, n)
        Feedback on xihat (``u = N_u dhat + F xihat``).
    L_j : ndarray (n + n_d, n_y)
        Augmented observer gain at vertex j.
    """
    b, a = aug.base, aug.model
    n, nd = b.n, aug.nd
    T, D = aug.T, aug.delta(i, j)
    Nu0 = np.hstack([np.zeros((b.m, n)), aug.N_u])
    A_cl = np.block([[b.A_vertices[i] + b.B @ F, -b.B @ (F @ T + Nu0)],
                     [D, a.A_vertices[i] - L_j @ a.C - D @ T]])
    E_cl = np.block([[-aug.N_s * rate_weight, np.zeros((n, b.C.shape[0]))],
                     [a.E * rate_weight, -L_j * noise_weight]])
    C_cl = np.hstack([b.C, np.zeros((b.C.shape[0], n + nd))])
    return A_cl, E_cl, C_cl


def bounded_real_matrix(A: np.ndarray, E: np.ndarray, C: np.ndarray, P: np.ndarray,
                        gamma: float) -> np.ndarray:
    """``[[A^T P + P A, P E, C^T], [E^T P, -gamma^2 I, 0], [C, 0, -I]]`` (symmetrised): negative
    definite with ``P > 0`` iff ``A`` is Hurwitz with the Lyapunov matrix P and the L2 gain from
    the input of E to the output C is below gamma (bounded-real lemma)."""
    nw, ny = E.shape[1], C.shape[0]
    H = A.T @ P + P @ A
    W = np.block([[H, P @ E, C.T],
                  [E.T @ P, -gamma**2 * np.eye(nw), np.zeros((nw, ny))],
                  [C, np.zeros((ny, nw)), -np.eye(ny)]])
    return 0.5 * (W + W.T)


def loop_scale(aug: AugmentedModel, scale: np.ndarray | None) -> np.ndarray:
    """Diagonal of the coordinate scaling of ``(xi, e_a)``: ``scale`` is that of
    ``x_a = [x; d]`` (n + n_d), the first n entries also scale xi."""
    S = np.ones(aug.model.n) if scale is None else np.asarray(scale, dtype=float)
    return np.concatenate([S[:aug.n], S])


def condition_of3(aug: AugmentedModel, i: int, j: int, F: np.ndarray, L_j: np.ndarray,
                  P: np.ndarray, gamma: float, scale: np.ndarray | None = None,
                  weights: tuple[float, float] = (1.0, 0.0)) -> np.ndarray:
    """The bounded-real matrix of (OF3) for pair (i, j) with ``P = diag(P1, P2)``, in numpy;
    must be negative definite. ``F``, ``L_j`` are physical; ``P`` is in the coordinates scaled
    by ``diag(loop_scale(aug, scale))`` (the LMI's coordinates); ``weights`` are
    ``(rate_weight, noise_weight)`` of :func:`closed_loop_matrices`."""
    A, E, C = closed_loop_matrices(aug, i, j, F, L_j, *weights)
    Dg = loop_scale(aug, scale)
    As = A * Dg[None, :] / Dg[:, None]
    return bounded_real_matrix(As, E / Dg[:, None], C * Dg[None, :], P, gamma)


def certificate_of3(aug: AugmentedModel, F: np.ndarray, L: np.ndarray, P: np.ndarray,
                    gamma: float, scale: np.ndarray | None = None,
                    weights: tuple[float, float] = (1.0, 0.0)
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """Largest eigenvalue of (OF3)'s bounded-real matrix per pair (scaled coordinates), its
    relative value (``/ max |eig|``) and ``min eig P``; arguments as in :func:`condition_of3`,
    ``L`` of shape (p, n + n_d, n_y)."""
    p = aug.base.p
    cert = np.empty((p, p))
    rel = np.empty((p, p))
    for i in range(p):
        for j in range(p):
            ev = np.linalg.eigvalsh(condition_of3(aug, i, j, F, L[j], P, gamma, scale,
                                                  weights))
            cert[i, j] = ev[-1]
            rel[i, j] = ev[-1] / max(np.abs(ev).max(), np.finfo(float).tiny)
    p_min = float(np.linalg.eigvalsh(0.5 * (P + P.T))[0])
    return cert, rel, p_min


def disk_matrix(aug: AugmentedModel, i: int, j: int, F: np.ndarray, L_j: np.ndarray,
                P: np.ndarray, disk: tuple[float, float], scale: np.ndarray | None = None
                ) -> np.ndarray:
    """``[[-r P, P A + q P], [A^T P + q P, -r P]]`` for ``A = A_cl,ij`` (scaled as in
    :func:`condition_of3`): negative definite with ``P > 0`` iff every eigenvalue of A lies in
    the disk of centre ``-q`` and radius ``r`` (1/s) with the Lyapunov matrix P (Chilali and
    Gahinet 1996)."""
    q, r = disk
    A = closed_loop_matrices(aug, i, j, F, L_j)[0]
    Dg = loop_scale(aug, scale)
    As = A * Dg[None, :] / Dg[:, None]
    PA = P @ As + q * P
    W = np.block([[-r * P, PA], [PA.T, -r * P]])
    return 0.5 * (W + W.T)


def closed_loop_poles(aug: AugmentedModel, F: np.ndarray, L: np.ndarray) -> np.ndarray:
    """Eigenvalues of (OF3)'s ``A_cl,ij`` (= those of (OF2)) per pair, shape (p, p, 2n + n_d)
    (1/s)."""
    p = aug.base.p
    return np.array([[np.linalg.eigvals(closed_loop_matrices(aug, i, j, F, L[j])[0])
                      for j in range(p)] for i in range(p)])


__all__ = ["RANK_TOL", "AugmentedModel", "augment", "bounded_real_matrix", "certificate_of3",
           "check_observability", "closed_loop_matrices", "closed_loop_poles", "condition_of3",
           "disk_matrix", "loop_scale", "target_maps"]
