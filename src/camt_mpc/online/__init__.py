"""Online one-step-ahead robust LPV-MPC, Theorem 1 (15)-(18) with the coupling constraint (50).

* :mod:`camt_mpc.online.problem`   -- the per-step LMI problem, its scaling and numpy
  verification, and its standard (LMI) form shared by all solvers;
* :mod:`camt_mpc.online.solvers.reference` -- the CVXPY + Clarabel reference solver;
* :mod:`camt_mpc.control.mpc` -- the MPC controller: retry, hold and fallback policy.
"""
