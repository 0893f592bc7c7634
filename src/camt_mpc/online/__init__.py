"""The online problem of the MPC, Theorem 1 (15)-(18) with the coupling constraint (50).

* :mod:`.problem` -- the per-sample LMI problem, scaled, defined once (``lmi_blocks``), and its
  standard LMI form shared by all solvers;
* :mod:`.verify` -- the a-posteriori check every applied point passes;
* :mod:`.tiebreak` -- the analytic centre of the near-optimal set (a unique, smooth gain);
* :mod:`.solvers` -- the solvers behind one contract: CVXPY + Clarabel (reference), Clarabel's
  API, the tailored interior-point method.

The controller that uses them (retry, fallback, records) is :mod:`camt_mpc.control.mpc`.
"""
