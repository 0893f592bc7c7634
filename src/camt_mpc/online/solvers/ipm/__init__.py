"""Tailored interior-point solver of the online LMI problem.

Modules: :mod:`.solver` (the front end :class:`InteriorPointSolver`, :func:`warmup`),
:mod:`.kernel` (the main loop), :mod:`.stages`, :mod:`.scaling`, :mod:`.termination` (the
stages of an iteration), :mod:`.structure` (the records the kernel takes), :mod:`.linalg`
(small dense linear algebra), :mod:`.codes` (the kernel's return codes).
"""

from camt_mpc.online.solvers.ipm.solver import STATUS_OF_CODE, InteriorPointSolver, warmup

__all__ = ["STATUS_OF_CODE", "InteriorPointSolver", "warmup"]
