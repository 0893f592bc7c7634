"""A-posteriori verification of an online solution, the same for every solver.

A candidate point of the online problem is accepted only when every LMI block of
:func:`camt_mpc.online.problem.lmi_blocks`, evaluated in numpy at the point, has a minimum
eigenvalue ``>= -verify_rel_tol * max(1, ||block||_2)``, the point is finite and Q is positive
definite (so that ``F = Y Q^-1`` exists). Nothing unverified reaches the actuator. Complex data
or points are a ``ValueError`` (never silently cast to their real part).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from camt_mpc.jit import jit
from camt_mpc.online.problem import OnlineProblem, lmi_blocks, real_array
from camt_mpc.online.solvers.ipm.linalg import chol, cholsolve
from camt_mpc.online.solvers.ipm.structure import assemble_block
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances


@dataclass(frozen=True)
class Verification:
    """A-posteriori numpy check of an online solution.

    Attributes
    ----------
    ok : bool
        Every block passes and the gain is finite.
    min_eigs : dict
        Minimum eigenvalue of each block.
    scales : dict
        ``max(1, max |eigenvalue|)`` of each block (the scale of the relative tolerance).
    worst_block : str
        Name of the block with the largest relative violation.
    max_violation : float
        ``max_b max(0, -lambda_min(G_b)) / max(1, ||G_b||_2)``.
    reason : str
        Empty when ok, else why not.
    """

    ok: bool
    min_eigs: dict[str, float]
    worst_block: str
    max_violation: float
    reason: str = ""
    scales: dict[str, float] = field(default_factory=dict)

    @property
    def min_margin(self) -> float:
        """Smallest relative margin over the blocks, ``min_b lambda_min(G_b) / max(1,
        ||G_b||_2)`` (positive: strictly inside; nan without eigenvalues). Computed from the
        numbers the check already has (no extra eigenvalue computation)."""
        if not self.min_eigs:
            return float("nan")
        return min(ev / self.scales.get(name, 1.0) for name, ev in self.min_eigs.items())

    def active(self, prefix: str, rel_tol: float = 1e-6) -> bool:
        """Whether a block whose name starts with ``prefix`` is active (min eig ~ 0)."""
        return any(ev <= rel_tol * self.scales[name] for name, ev in self.min_eigs.items()
                   if name.startswith(prefix))


def verify(prob: OnlineProblem, xs: np.ndarray, Fs_prev: np.ndarray, z: np.ndarray,
           tol: Tolerances = DEFAULT_TOLERANCES) -> Verification:
    """Check a candidate solution ``z`` of the online problem in numpy.

    Accepts when all entries are finite, Q is positive definite (so F = Y Q^-1 exists) and the
    minimum eigenvalue of every block is ``>= -tol.verify_rel_tol * max(1, ||block||_2)``.
    """
    z = real_array("z", z)
    xs, Fs_prev = real_array("xs", xs, 1), real_array("Fs_prev", Fs_prev, 2)
    names = prob.block_names()
    if z.shape != (prob.n_vars,) or not np.all(np.isfinite(z)):
        return Verification(False, {}, "", float("inf"), "non-finite or mis-shaped solution")
    min_eigs: dict[str, float] = {}
    scales: dict[str, float] = {}
    worst, worst_name = 0.0, ""
    for name, G in zip(names, lmi_blocks(prob, xs, Fs_prev, z), strict=True):
        ev = np.linalg.eigvalsh(0.5 * (G + G.T))
        min_eigs[name] = float(ev[0])
        scales[name] = max(1.0, float(np.max(np.abs(ev))))
        rel = max(0.0, -ev[0]) / scales[name]
        if rel > worst or not worst_name:
            worst, worst_name = rel, name
    Q = prob.unpack(z)[0]
    q_eigs = np.linalg.eigvalsh(Q)
    if q_eigs[0] <= 0:
        return Verification(False, min_eigs, "Q", worst, "Q is not positive definite", scales)
    if worst > tol.verify_rel_tol:
        return Verification(False, min_eigs, worst_name, worst,
                            f"block {worst_name} violated by {worst:.2e} (relative)", scales)
    return Verification(True, min_eigs, worst_name, worst, scales=scales)


@jit
def _unpack_Q(z, n):
    """Q (n x n) from the upper triangle, row by row, in the first n(n+1)/2 entries of z (the
    layout of :meth:`OnlineProblem.unpack`)."""
    Q = np.empty((n, n))
    k = 0
    for i in range(n):
        for j in range(i, n):
            Q[i, j] = z[k]
            Q[j, i] = z[k]
            k += 1
    return Q


@jit
def _gain_kernel(z, n, m, out):
    """``out = Y Q^-1`` (m x n) through the Cholesky factor of Q (the layout of
    :meth:`OnlineProblem.unpack`); False, ``out`` untouched, if Q is not positive definite."""
    Q = _unpack_Q(z, n)
    k = n * (n + 1) // 2
    L = np.empty((n, n))
    if not chol(Q, L, n):
        return False
    y = np.empty(n)
    for r in range(m):
        for j in range(n):
            y[j] = z[k + r * n + j]
        cholsolve(L, y, n)     # Q f = y  <=>  f^T = y^T Q^-1 (Q symmetric)
        for j in range(n):
            out[r, j] = y[j]
    return True


def gain_from_solution(prob: OnlineProblem, z: np.ndarray) -> np.ndarray:
    """Scaled gain ``Fs = Ys Qs^-1`` of a solution (solve, not invert), u = +F x.

    A positive definite Q (every verified point) goes through one compiled Cholesky solve;
    any other Q through ``numpy.linalg.solve`` (which raises when Q is singular).

    Parameters
    ----------
    prob : OnlineProblem
    z : ndarray (n_vars,)
        Decision vector (layout of :meth:`OnlineProblem.unpack`), scaled.

    Returns
    -------
    ndarray (m, n)
        The scaled gain (:meth:`Scaling.F_to_physical` gives N m per state unit).
    """
    z = real_array("z", z, 1)
    out = np.empty((prob.m, prob.n))
    if z.shape == (prob.n_vars,) and _gain_kernel(np.ascontiguousarray(z), prob.n, prob.m, out):
        return out
    Q, Y, _, _, _ = prob.unpack(z)
    return np.linalg.solve(Q, Y.T).T


def _block_eigs_py(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, min_eig, max_abs):
    """Minimum eigenvalue and largest |eigenvalue| (LAPACK) of every block G_b(z)."""
    for b in range(bsz.shape[0]):
        s = bsz[b]
        G = np.empty((s, s))
        assemble_block(H0, o2, s, b, kptr, kvar, eptr, er, ec, ev, z, G)
        for i in range(s):
            for j in range(i + 1, s):
                a = 0.5 * (G[i, j] + G[j, i])
                G[i, j] = a
                G[j, i] = a
        w = np.linalg.eigvalsh(G)
        min_eig[b] = w[0]
        max_abs[b] = max(abs(w[0]), abs(w[s - 1]))


_block_eigs = jit(_block_eigs_py)


@jit
def _check_kernel(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, n, min_eig, scale, rel):
    """The numbers of :func:`verify` in one compiled call.

    Fills ``min_eig``, ``scale = max(1, max |eig|)`` and ``rel = max(0, -min_eig) / scale`` of
    every block and returns ``(finite, worst block index, lambda_min(Q))``; Q is the upper
    triangle of the first n(n+1)/2 entries of z.
    """
    for i in range(z.shape[0]):
        if not math.isfinite(z[i]):
            return False, -1, math.nan
    _block_eigs(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, min_eig, scale)
    worst = 0
    for b in range(bsz.shape[0]):
        scale[b] = max(1.0, scale[b])
        rel[b] = max(0.0, -min_eig[b]) / scale[b]
        if rel[b] > rel[worst]:
            worst = b
    return True, worst, np.linalg.eigvalsh(_unpack_Q(z, n))[0]


class Verifier:
    """:func:`verify` for one problem, with the block data prepared once (the MPC's hot path).

    The blocks are evaluated from the LMI form ``G_b(z) = F0_b + sum_i z_i F_b[i]`` (derived
    from :func:`lmi_blocks` by evaluation, stored sparse) and their eigenvalues computed by
    LAPACK (``eigvalsh``) in one compiled call; the verdict and the numbers are those of
    :func:`verify` (a test checks that the two agree).
    """

    def __init__(self, prob: OnlineProblem, tol: Tolerances = DEFAULT_TOLERANCES) -> None:
        from camt_mpc.online.solvers.ipm.structure import DataSlots, sparse_structure

        self.prob = prob
        self.tol = tol
        n = prob.n
        F0, Fi = prob.lmi_form(np.zeros(n), np.zeros((prob.m, n)))
        self._names = prob.block_names()
        ints, ev, self._H0_base = sparse_structure(F0, Fi)
        bsz, _o1, o2, kptr, kvar, _fo, eptr, er, ec = ints
        self._struct = (bsz, o2, kptr, kvar, eptr, er, ec, ev)
        self._slots = DataSlots(prob, o2)
        nb = len(bsz)
        self._min, self._scale, self._rel = np.empty(nb), np.empty(nb), np.empty(nb)
        # compile (or load) the compiled gain and check now, not at the loop's first sample
        t0 = time.perf_counter()
        _gain_kernel(np.zeros(prob.n_vars), prob.n, prob.m, np.empty((prob.m, prob.n)))
        self.check(np.zeros(n), np.zeros((prob.m, n)), np.zeros(prob.n_vars))
        #: wall time (ms) of the first calls of the gain and check kernels (compile or load)
        self.first_call_ms = 1e3 * (time.perf_counter() - t0)

    def check(self, xs: np.ndarray, Fs_prev: np.ndarray, z: np.ndarray) -> Verification:
        """The :func:`verify` verdict for data ``(xs, Fs_prev)`` at point ``z``."""
        prob = self.prob
        z = real_array("z", z)
        if z.shape != (prob.n_vars,):
            return Verification(False, {}, "", float("inf"), "non-finite or mis-shaped solution")
        H0 = self._slots.fill(self._H0_base, real_array("xs", xs, 1),
                              real_array("Fs_prev", Fs_prev, 2))
        finite, w, q_min = _check_kernel(H0, *self._struct, z, prob.n, self._min, self._scale,
                                         self._rel)
        if not finite:
            return Verification(False, {}, "", float("inf"), "non-finite or mis-shaped solution")
        worst, worst_name = float(self._rel[w]), self._names[w]
        min_eigs = dict(zip(self._names, self._min.tolist(), strict=True))
        scales = dict(zip(self._names, self._scale.tolist(), strict=True))
        if q_min <= 0:
            return Verification(False, min_eigs, "Q", worst, "Q is not positive definite", scales)
        if worst > self.tol.verify_rel_tol:
            return Verification(False, min_eigs, worst_name, worst,
                                f"block {worst_name} violated by {worst:.2e} (relative)", scales)
        return Verification(True, min_eigs, worst_name, worst, scales=scales)
