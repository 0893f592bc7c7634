"""Perturbation radius of an applied online solution (issue 20, item 2).

**Perturbation class.** The continuous vertex matrices of the online problem, in its scaled
coordinates (``A_l,s = S^-1 A_l S``, ``B_s = S^-1 B diag(ub)``: :attr:`OnlineProblem.Ac`,
:attr:`OnlineProblem.Bc`), change to ``A_l + dA_l`` and ``B + dB`` with

    ||dA_l||_2 <= delta ||A_l||_2  (every l),     ||dB||_2 <= delta ||B||_2,

and the Euler matrices (11) follow: ``Ab_l = I + T A_l`` gets ``T dA_l``, ``Bb = T B`` gets
``T dB`` (the identity part of ``I + T A`` is not a plant parameter and is not perturbed). E, the
weights, ``x(k)`` and ``F(k-1)`` are data and stay. The radius is the largest ``delta`` for which
the *same* ``(Q, Y, Z, gamma, beta)`` keep every block of (15)-(18)+(50) positive semidefinite.

**Guaranteed lower bound (Weyl).** For symmetric G and dG, ``lambda_min(G + dG) >=
lambda_min(G) - ||dG||_2``. Only (16), (17) and (50) contain the vertex matrices, each affinely:

* (16)_l: ``dG`` is ``D = T (dA_l Q + dB Y)`` in the (3, 1) place and ``D^T`` in the (1, 3)
  place, ``||dG||_2 = ||D||_2 <= delta c16_l``, ``c16_l = ||Ab_l - I|| ||Q|| + ||Bb|| ||Y||``;
* (17)_l: ``dv_l = T (dA_l + dB F(k-1)) x(k)`` in the first column and row, ``||dG||_2 =
  ||dv_l|| <= delta c17_l``, ``c17_l = ||Ab_l - I|| ||x(k)|| + ||Bb|| |F(k-1) x(k)|``;
* (50)_l: ``dG = -(dA_l Q + Q dA_l^T + dB Y + Y^T dB^T)``, ``||dG||_2 <= delta c50_l``,
  ``c50_l = 2 (||A_l|| ||Q|| + ||B|| ||Y||)``;

(``||Ab_l - I|| = T ||A_l||``, ``||Bb|| = T ||B||``), so with the verified margins
``m_b = lambda_min(G_b)`` every block stays PSD for

    delta < r = min_b max(0, m_b) / c_b        (b over (16)_l, (17)_l, (50)_l).       (R)

The vertex norms are computed once per problem; per sample the bound needs ``||Q||_F`` and
``||Y||_F`` (upper bounds of the spectral norms, so (R) stays a guaranteed lower bound),
``||x(k)||``, ``|F(k-1) x(k)|`` and the margins the verifier already has: no eigenvalue
computation. A bound, not the radius: :func:`bisect_radius` measures the radius along a given
direction with the numpy verifier (tests check ``r <=`` the bisected radius).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from camt_mpc.online.problem import OnlineProblem, lmi_blocks
from camt_mpc.online.verify import verify

__all__ = ["RadiusBound", "attack_direction", "bisect_radius", "limiting_block",
           "perturbed_problem", "sampling_period", "unit_direction"]


def sampling_period(prob: OnlineProblem) -> float:
    """T (s) of the Euler model, recovered from ``Bb = T B`` (both scaled alike)."""
    return float(np.linalg.norm(prob.Bb) / np.linalg.norm(prob.Bc))


class RadiusBound:
    """The bound (R) of the module docstring for one online problem (norms computed once)."""

    def __init__(self, prob: OnlineProblem) -> None:
        self.prob = prob
        eye = np.eye(prob.n)
        self._a = [float(np.linalg.norm(Ab - eye, 2)) for Ab in prob.Ab]
        self._b = float(np.linalg.norm(prob.Bb, 2))
        self._ac = [float(np.linalg.norm(Ac, 2)) for Ac in prob.Ac]
        self._bc = float(np.linalg.norm(prob.Bc, 2))
        n, m = prob.n, prob.m
        nq = n * (n + 1) // 2
        iu, ju = np.triu_indices(n)
        # ||Q||_F^2 = sum_i Q_ii^2 + 2 sum_{i<j} Q_ij^2 over the upper triangle stored in z
        self._wq = np.where(iu == ju, 1.0, 2.0)
        self._nq, self._ny = nq, m * n
        self._a16 = np.array(self._a)
        self._a50 = 2.0 * np.array(self._ac)
        p = prob.p
        self._names = ([f"(16)_{ll + 1}" for ll in range(p)], [f"(17)_{ll + 1}" for ll in range(p)],
                       [f"(50)_{ll + 1}" for ll in range(p)] if prob.has_coupling else [])

    def bound(self, xs: np.ndarray, Fs_prev: np.ndarray, z: np.ndarray,
              min_eigs: dict[str, float]) -> float:
        """Lower bound (R) on the relative perturbation radius of the point ``z`` (scaled data
        ``xs``, ``Fs_prev``; ``min_eigs`` of its :class:`~camt_mpc.online.verify.Verification`).
        0 when a perturbed block has no margin; nan without margins. Blocks missing from
        ``min_eigs`` are skipped."""
        if not min_eigs:
            return float("nan")
        nq = self._nq
        zq = z[:nq]
        q = math.sqrt(float(self._wq @ (zq * zq)))
        zy = z[nq:nq + self._ny]
        y = math.sqrt(float(zy @ zy))
        nx = math.sqrt(float(xs @ xs))
        fx = float(np.linalg.norm(Fs_prev @ xs))
        c16 = self._a16 * q + self._b * y
        c17 = self._a16 * nx + self._b * fx
        c50 = self._a50 * q + 2.0 * self._bc * y
        r = math.inf
        for names, cs in zip(self._names, (c16, c17, c50), strict=True):
            for name, c in zip(names, cs, strict=False):
                mb = min_eigs.get(name)
                if mb is None or c <= 0.0:
                    continue
                r = min(r, max(0.0, mb) / c)
        return r


def perturbed_problem(prob: OnlineProblem, delta: float, dA: np.ndarray, dB: np.ndarray
                      ) -> OnlineProblem:
    """``prob`` with ``A_l -> A_l + delta dA_l`` and ``B -> B + delta dB`` (scaled continuous
    matrices) and the Euler matrices changed accordingly (``T dA_l``, ``T dB``)."""
    T = sampling_period(prob)
    dA = np.asarray(dA, float)
    dB = np.asarray(dB, float)
    return dataclasses.replace(prob, Ab=prob.Ab + delta * T * dA, Bb=prob.Bb + delta * T * dB,
                               Ac=prob.Ac + delta * dA, Bc=prob.Bc + delta * dB)


def unit_direction(prob: OnlineProblem, dA: np.ndarray, dB: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Scale a direction so that ``||dA_l||_2 = ||A_l||_2`` and ``||dB||_2 = ||B||_2``
    (``delta`` is then the relative change of the module docstring)."""
    dA = np.array([d * np.linalg.norm(A, 2) / np.linalg.norm(d, 2)
                   for d, A in zip(np.asarray(dA, float), prob.Ac, strict=True)])
    dB = np.asarray(dB, float) * np.linalg.norm(prob.Bc, 2) / np.linalg.norm(dB, 2)
    return dA, dB


def _still_feasible(prob, xs, Fs_prev, z, delta, dA, dB) -> bool:
    v = verify(perturbed_problem(prob, delta, dA, dB), xs, Fs_prev, z)
    return bool(v.ok and all(ev >= 0.0 for ev in v.min_eigs.values()))


def bisect_radius(prob: OnlineProblem, xs: np.ndarray, Fs_prev: np.ndarray, z: np.ndarray,
                  dA: np.ndarray, dB: np.ndarray, d_max: float = 10.0,
                  rtol: float = 1e-3) -> float:
    """Largest ``delta`` in ``[0, d_max]`` along the direction ``(dA, dB)`` (scaled by
    :func:`unit_direction`) for which the same ``z`` keeps every block PSD (numpy
    :func:`~camt_mpc.online.verify.verify`, minimum eigenvalues >= 0), by bisection on
    ``log delta`` to ``rtol``. Assumes the feasible deltas form an interval (convexity: the
    blocks are affine in delta)."""
    dA, dB = unit_direction(prob, dA, dB)
    if not _still_feasible(prob, xs, Fs_prev, z, 0.0, dA, dB):
        return 0.0
    if _still_feasible(prob, xs, Fs_prev, z, d_max, dA, dB):
        return d_max
    lo, hi = math.log(1e-12), math.log(d_max)
    if not _still_feasible(prob, xs, Fs_prev, z, 1e-12, dA, dB):
        return 0.0
    while hi - lo > rtol:
        mid = 0.5 * (lo + hi)
        if _still_feasible(prob, xs, Fs_prev, z, math.exp(mid), dA, dB):
            lo = mid
        else:
            hi = mid
    return math.exp(lo)


def limiting_block(rb: RadiusBound, xs: np.ndarray, Fs_prev: np.ndarray, z: np.ndarray,
                   min_eigs: dict[str, float]) -> str:
    """Name of the block whose ratio ``m_b / c_b`` sets the bound (R)."""
    names = [k for k in min_eigs if k.startswith(("(16)", "(17)", "(50)"))]
    return min(names, key=lambda k: rb.bound(xs, Fs_prev, z, {k: min_eigs[k]}))


def attack_direction(prob: OnlineProblem, xs: np.ndarray, Fs: np.ndarray, z: np.ndarray,
                     name: str) -> tuple[np.ndarray, np.ndarray]:
    """A rank-one direction ``(dA, dB)`` (all vertices alike) that lowers lambda_min of block
    ``name`` ("(16)_l", "(17)_l" or "(50)_l") at the largest first-order rate, from its
    eigenvector g (``dlambda = g^T dG g``): the direction in which Weyl's bound is closest to
    tight. For tests and benchmarks (one eigendecomposition)."""
    names = prob.block_names()
    b = names.index(name)
    vx = int(name.split("_")[1]) - 1
    G = lmi_blocks(prob, xs, Fs, z)[b]
    g = np.linalg.eigh(0.5 * (G + G.T))[1][:, 0]
    n, nw = prob.n, prob.nw
    Q, Y = prob.unpack(z)[:2]
    dA = np.zeros((prob.p, n, n))
    if name.startswith("(16)"):
        g1, g3 = g[:n], g[n + nw:2 * n + nw]
        u, w, wy = g3, Q @ g1, Y @ g1
    elif name.startswith("(17)"):
        u, w, wy = g[1 + nw:], xs, Fs @ xs
        u = u * np.sign(g[0])
    else:   # (50): -(dA Q + Q dA^T ...): lower g^T dG g with dA = +u w^T
        u, w, wy = -g, Q @ g, Y @ g
    dA[vx] = -np.outer(u, w) / max(np.linalg.norm(w), 1e-300)
    dB = -np.outer(u, np.atleast_1d(wy)) / max(np.linalg.norm(wy), 1e-300)
    dA[:] = dA[vx]
    return dA, dB
