"""The contract every online solver keeps: a status enum, the solution type, the protocol.

Every solver of the online problem (:mod:`camt_mpc.online.problem`) -- the CVXPY reference,
Clarabel's own API, the tailored interior-point method -- is built from an
:class:`~camt_mpc.online.problem.OnlineProblem` and answers :meth:`OnlineSolver.solve` with a
:class:`Solution`. Each backend translates its own statuses to :class:`SolverStatus` through a
status map of its module (as CVXPY's backends do); nothing downstream compares status strings.
A solver's answer is a claim: the controller accepts a point only after
:func:`camt_mpc.online.verify.verify` has checked it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class SolverStatus(enum.StrEnum):
    """Outcome of one solve, common to all backends (a string enum: it prints and serialises as
    its value)."""

    OPTIMAL = "optimal"
    """An optimal point at the solver's full accuracy."""
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    """A point the solver calls optimal at reduced accuracy (it must still verify)."""
    INFEASIBLE = "infeasible"
    """The problem has no admissible gain (a Farkas certificate, up to the solver's tolerance;
    for the interior-point method: no feasible point with ``||z||_2`` below
    ``IPMSettings.plain_radius``, checked in numpy)."""
    INFEASIBLE_WITHIN_RADIUS = "infeasible_within_radius"
    """A certificate that only excludes the points with ``||z||_2 < radius``
    (:attr:`Solution.radius`); the problem may be feasible with a huge gamma. No point."""
    TIME_LIMIT = "time_limit"
    """The time budget was spent; no point is returned."""
    MAX_ITER = "max_iter"
    """The iteration limit was hit without an acceptable point."""
    NUMERICAL_ERROR = "numerical_error"
    """The solver failed numerically (factorisation, stall, non-finite iterate...)."""
    INVALID_DATA = "invalid_data"
    """The per-step data were mis-shaped or non-finite; nothing was solved."""

    @property
    def is_infeasible(self) -> bool:
        """An infeasibility verdict (plain or radius-qualified)."""
        return self in (SolverStatus.INFEASIBLE, SolverStatus.INFEASIBLE_WITHIN_RADIUS)

    @property
    def has_point(self) -> bool:
        """Whether a status of this kind comes with a candidate point."""
        return self in (SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE)


@dataclass
class Solution:
    """What a solver returns, before verification.

    Attributes
    ----------
    status : SolverStatus
    z : ndarray or None
        Decision vector (layout of :meth:`OnlineProblem.unpack`), scaled; ``None`` unless
        ``status.has_point``.
    iterations : int
        Solver iterations (-1 when unknown).
    solve_time_s : float
        Wall time of the solve call (s), measured around it.
    detail : str
        Backend-specific explanation (the backend's own status name, an exception text).
    radius : float
        For ``infeasible`` / ``infeasible_within_radius`` with a certificate: no feasible point
        has ``||z||_2 < radius`` (nan when the backend gives no certificate).
    certificate : object or None
        The numpy-checked Farkas certificate
        (:class:`~camt_mpc.online.solvers.certificate.FarkasCertificate`), when the backend
        provides one.
    """

    status: SolverStatus
    z: np.ndarray | None
    iterations: int
    solve_time_s: float
    detail: str = ""
    radius: float = float("nan")
    certificate: object | None = None

    @property
    def solved(self) -> bool:
        """Whether the solver claims a point (optimal, possibly at reduced accuracy)."""
        return self.status.has_point and self.z is not None


class OnlineSolver(Protocol):
    """What every online solver offers (the registry of :mod:`camt_mpc.online.solvers`)."""

    name: str

    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray) -> Solution:
        """Solve for scaled state ``xs`` (n,) and scaled previous gain ``Fs_prev`` (m, n)."""
        ...

    def warmup(self) -> float:
        """Pay compilation / canonicalisation before the control loop; returns its time (ms)."""
        ...

    def reset(self) -> None:
        """Forget warm-start information (the next solve starts cold)."""
        ...


class Budgeted:
    """Wrap a solver that cannot be interrupted: a late answer is discarded as ``TIME_LIMIT``.

    Parameters
    ----------
    inner : OnlineSolver
    budget_s : float or None
        Wall-time budget of one solve (s); ``None`` means no budget.
    """

    def __init__(self, inner: OnlineSolver, budget_s: float | None) -> None:
        self.inner = inner
        self.name = inner.name
        self.budget_s = budget_s

    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray) -> Solution:
        """Solve with the inner solver; discard the point when the budget was exceeded."""
        sol = self.inner.solve(xs, Fs_prev)
        if self.budget_s is not None and sol.solve_time_s > self.budget_s:
            return Solution(SolverStatus.TIME_LIMIT, None, sol.iterations, sol.solve_time_s,
                            f"answered after {1e3 * sol.solve_time_s:.3g} ms")
        return sol

    def warmup(self) -> float:
        """Warm up the inner solver."""
        return self.inner.warmup()

    def reset(self) -> None:
        """Reset the inner solver."""
        self.inner.reset()
