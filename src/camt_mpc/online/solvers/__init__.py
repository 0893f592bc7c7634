"""Solvers of the online problem, behind one contract (:mod:`camt_mpc.online.solvers.base`).

=============  ==============================================================  ===============
name           what                                                            module
=============  ==============================================================  ===============
``ipm``        tailored numba interior-point method (default)                  :mod:`.ipm`
``reference``  CVXPY, parametrised once, solved by Clarabel (the reference)   :mod:`.reference`
``clarabel``   Clarabel's own Python API, data updated in place                :mod:`.clarabel`
=============  ==============================================================  ===============

:data:`SOLVER_NAMES` is the one list of names used by the command line, the scenario
validation, the controller, the benchmark and the replay.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camt_mpc.errors import ConfigError
from camt_mpc.online.solvers.base import Budgeted, OnlineSolver, Solution, SolverStatus
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

if TYPE_CHECKING:
    from camt_mpc.online.problem import OnlineProblem

SOLVER_NAMES: tuple[str, ...] = ("ipm", "reference", "clarabel")
"""Registered online solvers, the default first."""

DEFAULT_SOLVER = "ipm"


def check_solver_name(name: object, field: str = "controller.solver") -> str:
    """Return ``name`` if it is a registered solver, else raise :class:`ConfigError`."""
    if name not in SOLVER_NAMES:
        raise ConfigError(field, name, f"one of {', '.join(SOLVER_NAMES)}", choices=SOLVER_NAMES)
    return str(name)


def make_solver(name: str, prob: OnlineProblem, tol: Tolerances = DEFAULT_TOLERANCES,
                time_budget_s: float | None = None) -> OnlineSolver:
    """Instantiate a registered online solver by name.

    Solvers that cannot stop themselves (CVXPY) are wrapped in :class:`Budgeted`, which discards
    a late answer as ``TIME_LIMIT``; the interior-point method checks the budget every
    iteration.
    """
    check_solver_name(name)
    if name == "reference":
        from camt_mpc.online.solvers.reference import CvxpyClarabelSolver

        return Budgeted(CvxpyClarabelSolver(prob, tol), time_budget_s)
    if name == "clarabel":
        from camt_mpc.online.solvers.clarabel import ClarabelDirectSolver

        return ClarabelDirectSolver(prob, tol, time_budget_s=time_budget_s)
    from camt_mpc.online.solvers.ipm import InteriorPointSolver

    return InteriorPointSolver(prob, tol, time_budget_s=time_budget_s)


__all__ = ["DEFAULT_SOLVER", "SOLVER_NAMES", "Budgeted", "OnlineSolver", "Solution",
           "SolverStatus", "check_solver_name", "make_solver"]
