"""Return codes of the interior-point kernel (module-level ints: numba freezes them as constants).

:data:`RUNNING` is internal (the termination test found no reason to stop); every other code
is a possible kernel result, mapped to a :class:`~camt_mpc.online.solvers.base.SolverStatus`
by the front end (:data:`camt_mpc.online.solvers.ipm.solver.STATUS_OF_CODE`).
"""

#: the termination test passed, including the in-kernel acceptance test of the point
OPTIMAL = 0
#: a Farkas certificate of primal infeasibility (no admissible gain)
INFEASIBLE = 1
#: the iteration limit was reached
MAX_ITER = 2
#: the wall-time budget was exceeded before an iteration
TIME_LIMIT = 3
#: the Schur complement could not be factored, even with a tiny diagonal regularisation
SINGULAR_SCHUR = 4
#: step length below 1e-10, or the residuals grew 100x beyond the best iterate
STALL = 5
#: a certificate of dual infeasibility (cannot happen for the online problem)
DUAL_INFEASIBLE = 6
#: a residual, the gap or tau is not finite
NONFINITE = 7
#: the NT scaling of a block could not be computed (factorisation or QL failure)
SCALING_FAILED = 8
#: the work or output buffers are too short for the problem structure
WORK_TOO_SMALL = 9
#: the last-resort acceptance (relaxed dual residual and gap, point accepted by the test)
OPTIMAL_INACCURATE = 10
#: internal: keep iterating
RUNNING = -1
