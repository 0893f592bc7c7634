"""Tailored interior-point solver of the online LMI problem."""

from camt_mpc.online.solvers.ipm.solver import *  # noqa: F401,F403
from camt_mpc.online.solvers.ipm.solver import InteriorPointSolver, warmup  # noqa: F401
