"""Numerical settings, in one place (the LPVtool style).

:class:`Tolerances` holds the LMI margins and verification tolerances of the offline design and
the online MPC, and, as its fields, the options of each solver: :class:`ClarabelSettings` (the
CVXPY reference and the Clarabel API path) and :class:`IPMSettings` (the tailored
interior-point method). Pass a modified copy to change them, e.g.
``dataclasses.replace(DEFAULT_TOLERANCES, ipm=IPMSettings(max_iter=50))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class ClarabelSettings:
    """Options of Clarabel, used through CVXPY (reference) and through its own API.

    Attributes
    ----------
    tol_gap : float
        Absolute and relative duality-gap tolerance.
    tol_feas : float
        Feasibility tolerance.
    max_iter : int
        Iteration limit.
    chordal_decomposition : bool
        Off: with it on, a sizeable share of the small dense online problems fail or return
        points that violate the LMIs.
    """

    tol_gap: float = 1e-8
    tol_feas: float = 1e-8
    max_iter: int = 200
    chordal_decomposition: bool = False

    def cvxpy_options(self) -> dict[str, Any]:
        """Keyword arguments of ``problem.solve(solver=cp.CLARABEL, ...)``."""
        return {"tol_gap_abs": self.tol_gap, "tol_gap_rel": self.tol_gap,
                "tol_feas": self.tol_feas, "max_iter": int(self.max_iter),
                "chordal_decomposition_enable": self.chordal_decomposition}

    def api_options(self) -> dict[str, Any]:
        """Attributes of ``clarabel.DefaultSettings`` for the direct API path (presolve and
        structural-zero dropping off, so that the data can be updated in place)."""
        return {"verbose": False, "tol_gap_abs": self.tol_gap, "tol_gap_rel": self.tol_gap,
                "tol_feas": self.tol_feas, "max_iter": int(self.max_iter),
                "presolve_enable": False,
                "chordal_decomposition_enable": self.chordal_decomposition,
                "input_sparse_dropzeros": False}


@dataclass(frozen=True)
class IPMSettings:
    """Settings of the tailored interior-point method (``docs/solver.md`` explains each).

    Attributes
    ----------
    max_iter : int
        Iteration limit.
    step : float
        Fraction of the distance to the boundary taken by the combined (corrector) step.
    expon : int
        Exponent of the Mehrotra centering heuristic ``sigma = (1 - alpha_aff)^expon``.
    verify_safety : float
        The in-kernel acceptance test uses ``verify_safety * verify_rel_tol`` (stricter than
        :func:`camt_mpc.online.verify.verify`, which uses factor 1).
    feas_tol, dfeas_tol : float
        Primal and dual residual tolerances (relative, CVXOPT definitions).
    gap_tol, gap_tol_abs : float
        Relative and absolute duality-gap tolerances.
    reduced_tol : float
        Reduced accuracy accepted when the iteration cannot reach the full tolerances (the point
        must still pass the acceptance test).
    subopt_tol : float
        ... or with ``pres <= reduced_tol`` and a relative suboptimality bound <= this.
    warm_weight : float
        Warm start blend ``warm_weight * previous + (1 - warm_weight) * cold start``, in [0, 1):
        the standard blend (docs/solver.md section 2, "warm start").
    warm_adaptive : bool
        Choose the blend per solve from the data change and the previous solve's iterations
        (the three weights below; default True); False: always ``warm_weight``.
    warm_weight_light : float
        The blend after a quick solve (at most ``warm_light_max_iter`` iterations) when the data
        moved little: nearly the previous point (kappa centred), in [0, 1).
    warm_weight_jump : float
        The blend after a data jump (relative change of the LMI data >= ``warm_jump_rel``): a
        re-centring blend, in [0, 1).
    warm_jump_rel : float
        Relative change ``||F0 - F0_prev|| / max(1, ||F0||)`` of the data since the previous
        solution from which on the jump blend is used (> 0; ``inf``: never).
    warm_light_max_iter : int
        The light blend follows a solve of at most this many iterations (>= 0; 0: never).
    warm_max_iter : int
        Iteration limit of a warm-started solve (>= 1; at most ``max_iter``): a warm start
        that has not converged by then is given up and the solve repeated cold, so a poor
        warm start costs at most this many iterations before the cold solve.
    warm_centred_kappa : bool
        Start a warm solve with kappa = <s, z> / nu instead of 1 (default True; False gives
        the kernel's iterates before this choice, e.g. for the legacy-kernel comparison).
    relaxed_dfeas_tol, relaxed_gap_tol : float
        Last-resort acceptance (status ``optimal_inaccurate``, the analogue of Clarabel's
        ``AlmostSolved``): an iterate with ``pres <= feas_tol``, ``dres <=
        relaxed_dfeas_tol`` and ``relgap <= relaxed_gap_tol`` whose point passes the acceptance
        test, returned when the iteration stalls before the tolerances above are met.
    plain_radius : float
        An infeasibility certificate that excludes every point with ``||z||_2 <
        plain_radius`` (scaled units) is reported as ``infeasible``; one with a smaller
        radius as ``infeasible_within_radius`` (``docs/solver.md`` section 3).
    strengthen_certificates : bool
        Repeat a warm-started solve cold when it ended with a within-radius certificate, to
        look for a plain one (default True). The online controller turns it off
        (:func:`camt_mpc.online.tiebreak.minimum_tolerances`): it treats both verdicts alike
        (not solved: next rung of its alpha ladder), so the repetition only costs time
        (:class:`camt_mpc.control.mpc.LPVMPCController` turns it off in any case).
    warm_history : int
        Number of previous solutions kept for warm starts (>= 1; 1: only the last). When the
        data changed by at least ``warm_jump_rel`` since the last solution, the kept solution
        whose data are nearest (in ``||F0 - F0_j||``) is the warm start's previous point if
        it is nearer than ``warm_history_ratio`` times the last one's, with the blend chosen
        from its own data change and iterations (docs/solver.md section 2: a quantised or
        held measurement moves the estimate back and forth between a few values, so an
        older solution is often much nearer than the last one). Only with ``warm_adaptive``.
    warm_history_ratio : float
        How much nearer (relative distance, in (0, 1]) an older kept solution must be than the
        last one to be used.
    warm_history_max_iter : int
        Only kept solutions whose solve took at most this many iterations are reused (>= 0):
        a slow solve marks a transient (the first samples of a run, a reference step), whose
        data move monotonically, not back and forth.
    """

    max_iter: int = 100
    step: float = 0.98
    expon: int = 3
    verify_safety: float = 0.5
    feas_tol: float = 1e-7
    dfeas_tol: float = 1e-6
    gap_tol: float = 1e-6
    gap_tol_abs: float = 1e-12
    reduced_tol: float = 1e-6
    subopt_tol: float = 1e-5
    warm_weight: float = 0.9999
    warm_adaptive: bool = True
    warm_weight_light: float = 1.0 - 1e-7
    warm_weight_jump: float = 0.9
    warm_jump_rel: float = 0.045
    warm_light_max_iter: int = 6
    warm_max_iter: int = 50
    warm_centred_kappa: bool = True
    relaxed_dfeas_tol: float = 1e-4
    relaxed_gap_tol: float = 5e-5
    plain_radius: float = 1e8
    strengthen_certificates: bool = True
    warm_history: int = 8
    warm_history_ratio: float = 0.5
    warm_history_max_iter: int = 10

    def __post_init__(self) -> None:
        for name in ("warm_weight", "warm_weight_light", "warm_weight_jump"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"IPMSettings.{name} must be in [0, 1), got "
                                 f"{getattr(self, name)}")
        if not self.warm_jump_rel > 0.0:
            raise ValueError(f"IPMSettings.warm_jump_rel must be > 0, got {self.warm_jump_rel}")
        if isinstance(self.warm_max_iter, bool) or not (
                isinstance(self.warm_max_iter, int) and self.warm_max_iter >= 1):
            raise ValueError("IPMSettings.warm_max_iter must be an integer >= 1, got "
                             f"{self.warm_max_iter!r}")
        if isinstance(self.warm_light_max_iter, bool) or not (
                isinstance(self.warm_light_max_iter, int) and self.warm_light_max_iter >= 0):
            raise ValueError("IPMSettings.warm_light_max_iter must be an integer >= 0, got "
                             f"{self.warm_light_max_iter!r}")
        if isinstance(self.warm_history, bool) or not (
                isinstance(self.warm_history, int) and self.warm_history >= 1):
            raise ValueError("IPMSettings.warm_history must be an integer >= 1, got "
                             f"{self.warm_history!r}")
        if isinstance(self.warm_history_max_iter, bool) or not (
                isinstance(self.warm_history_max_iter, int) and self.warm_history_max_iter >= 0):
            raise ValueError("IPMSettings.warm_history_max_iter must be an integer >= 0, got "
                             f"{self.warm_history_max_iter!r}")
        if not 0.0 < self.warm_history_ratio <= 1.0:
            raise ValueError("IPMSettings.warm_history_ratio must be in (0, 1], got "
                             f"{self.warm_history_ratio}")
        if not 0.0 < self.step < 1.0:
            raise ValueError(f"IPMSettings.step must be in (0, 1), got {self.step}")
        if self.max_iter < 1:
            raise ValueError(f"IPMSettings.max_iter must be >= 1, got {self.max_iter}")


@dataclass(frozen=True)
class Tolerances:
    """Numerical tolerances of camt-mpc, with the solver settings as fields.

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
    bisection_tol : float
        Absolute tolerance (1/s) of the epsilon bisection (GEVP of (45)-(46)).
    gamma_star_rel_tol : float
        Relative accuracy to which the tailored solver computes the minimum gamma* when the
        online tie-break follows (:func:`camt_mpc.online.tiebreak.minimum_tolerances`): the
        relative gap tolerance of ``ipm`` is set to this value for that solve, its
        reduced-accuracy and suboptimality tolerances are raised to it (never lowered).
        gamma* sets the tie-break level ``(1 + delta) gamma*``, and the applied centre's
        torque follows a relative change of the level almost undamped (sensitivity up to about
        2.8): 1e-7 keeps the torques of two roundings of the same algorithm (numba, the
        exported C) within 1e-6 where a termination test is at its edge (docs/deploy.md; 1e-5,
        the default before, gave up to 3.5e-6). The feasibility tolerances of an ``optimal``
        answer are not changed.
    newton_tol : float
        Convergence of the tie-break's Newton method: Newton decrement ``lambda <= newton_tol``
        (the centre is then accurate to about ``lambda`` in the local norm).
    clarabel : ClarabelSettings
    ipm : IPMSettings
    """

    lmi_margin: float = 1e-6
    certify_tol: float = 0.0
    verify_rel_tol: float = 1e-7
    bisection_tol: float = 1e-3
    gamma_star_rel_tol: float = 1e-7
    newton_tol: float = 1e-7
    clarabel: ClarabelSettings = field(default_factory=ClarabelSettings)
    ipm: IPMSettings = field(default_factory=IPMSettings)


DEFAULT_TOLERANCES = Tolerances()
