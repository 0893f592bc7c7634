"""Numerical tolerances, in one place (the LPVtool style).

All LMI margins, verification tolerances and solver accuracies used by the offline design and the
online MPC are fields of :class:`Tolerances`. Pass a modified copy
(``dataclasses.replace(DEFAULT_TOLERANCES, ...)``) to change them.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Numerical tolerances of camt-mpc.

    Attributes
    ----------
    lmi_margin : float
        Strictness margin imposed on strict LMIs (``< 0`` becomes ``<= -lmi_margin I``) in the
        scaled coordinates of the offline design.
    certify_tol : float
        A design is certified when the largest eigenvalue of the true condition (41) is
        ``< -certify_tol`` (absolute, in the scaled coordinates) at every vertex pair. 0 means
        strictly negative.
    verify_rel_tol : float
        Online verification: a solution is accepted when the minimum eigenvalue of every LMI block
        is ``>= -verify_rel_tol * max(1, ||block||_2)``.
    clarabel_tol_gap : float
        Clarabel absolute and relative duality-gap tolerance.
    clarabel_tol_feas : float
        Clarabel feasibility tolerance.
    clarabel_max_iter : int
        Clarabel iteration limit.
    bisection_tol : float
        Absolute tolerance (1/s) of the epsilon bisection (GEVP of (45)-(46)).
    """

    lmi_margin: float = 1e-6
    certify_tol: float = 0.0
    verify_rel_tol: float = 1e-7
    clarabel_tol_gap: float = 1e-8
    clarabel_tol_feas: float = 1e-8
    clarabel_max_iter: int = 200
    bisection_tol: float = 1e-3


DEFAULT_TOLERANCES = Tolerances()
