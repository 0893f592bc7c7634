"""The offset-free proposed controller ``proposed-of``: the LPV-MPC on a disturbance-augmented
observer with a steady-state target shifted by the disturbance estimate.

The observer (28) runs on the augmented model (OF1) of :mod:`camt_mpc.design.augmented`,
``xhat_a = [xhat; dhat]`` with ``dhat`` (N m) the estimated constant load torque at the wheel,
from the same measurement ``y = omega_w - omega_w*`` and the same scheduling ``thetahat``; its
gains come from the certified augmented design (:func:`camt_mpc.design.theorem2_augmented`).
The simulator integrates it together with the plant (the controller's :attr:`own_observer`).

At sample k, with ``(N_s, N_u)`` the target maps (``N_s = [0, 0, 1/k_f]``, ``N_u = 1/i`` for the
CAMT):

1. target: ``u_s = N_u dhat`` (the shift of T_m*) and ``x_s = N_s dhat`` (the shift of the
   state reference, phi* + dhat/k_f), recomputed from the estimate at every sample. If
   ``|u_s| > target_limit * u_max`` the load cannot be held with room to spare within the input
   bound: the target is scaled back onto ``|u_s| = target_limit * u_max`` (continuously: a
   target just below the limit is kept) and the sample is counted (``target_saturated_steps``;
   during the observer's initial transient a few samples may be, and are, counted); when the
   target is still saturated at the end of the run, :meth:`result_info` carries a warning
   (``camt-mpc`` prints it) -- the remaining offset is then physical and reported, never silent;
2. the proposed MPC (:class:`~camt_mpc.control.mpc.LPVMPCController`, unchanged: same problem,
   solver, tie-break, verification and fallbacks) is applied to the shifted estimate
   ``xihat = xhat - x_s`` and returns ``v = sat(F(k-1) xihat)``;
3. the applied input is ``u = sat(u_s + v)`` (the i = 0 input of (14) is saturated in the
   proposed controller as well); the MPC's record carries the applied ``u`` and
   ``u_unsat = u_s + F(k-1) xihat``.

Why this removes the offset: at a steady state of the loop ``dhat' = L_d (y - C xhat) = 0``
gives ``C xhat = y``, and the observer's steady equations with the target identities give
``(A + B F) xihat = 0``, so ``xihat = 0`` and ``y = C N_s dhat = 0`` (docs/paper-notes.md,
"Offset-free tracking") -- whatever the true constant load, mass or stiffness.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from camt_mpc.control.mpc import LPVMPCController
from camt_mpc.control.observer import LPVObserver
from camt_mpc.design.augmented import AugmentedModel, augment
from camt_mpc.design.theorem2_augmented import AugmentedDesign, theorem2_augmented
from camt_mpc.errors import ConfigError
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

TARGET_LIMIT = 0.98
"""Fraction of u_max a saturated target is scaled back to (leaves the MPC a little room)."""


class OffsetFreeMPC:
    """``proposed-of``: the proposed LPV-MPC made offset-free (module docstring).

    Parameters
    ----------
    mpc : LPVMPCController
        The proposed controller, built with the scenario's settings (it is used as is).
    k_a_nominal : float
        Aerodynamic coefficient of the observer's thetahat (N m s^2/rad^2).
    E_d : ndarray (n, n_d), optional
        Direction of the constant disturbance; default the model's E (load torque at the
        wheel). An unobservable choice raises a ConfigError.
    design : AugmentedDesign, optional
        A certified augmented design; default :func:`theorem2_augmented` with the MPC's F(-1)
        as the design feedback.
    tol : Tolerances
    target_limit : float
        See :data:`TARGET_LIMIT`, in (0, 1).
    **design_options
        Passed to :func:`theorem2_augmented` (``rate_weight``, ``noise_weight``, ``pole_disk``,
        ``d_scale``) when ``design`` is not given.
    """

    name = "proposed-of"
    estimator = "lpv-observer (28), disturbance-augmented"

    def __init__(self, mpc: LPVMPCController, k_a_nominal: float,
                 E_d: np.ndarray | None = None, design: AugmentedDesign | None = None,
                 tol: Tolerances = DEFAULT_TOLERANCES, target_limit: float = TARGET_LIMIT,
                 **design_options: float) -> None:
        if not (isinstance(target_limit, int | float) and 0 < target_limit < 1):
            raise ConfigError("offset_free.target_limit", target_limit, "a number in (0, 1)")
        self.mpc = mpc
        self.aug: AugmentedModel = augment(mpc.model, E_d) if design is None else design.aug
        if design is None:
            design = theorem2_augmented(self.aug, mpc.F_init, tol, **design_options)
        if not design.certified:
            raise ConfigError("offset_free.design", design.certificate_margin,
                              "a certified augmented design")
        self.design = design
        self.own_observer = LPVObserver(self.aug.model, design.L, k_a_nominal)
        """The augmented observer the simulator integrates instead of the scenario's."""
        self.period_s = mpc.period_s
        self.u_max = mpc.u_max
        self.solver_name = mpc.solver_name
        self.setup_time_s = mpc.setup_time_s
        self.target_limit = float(target_limit)
        self.reset()

    @property
    def records(self) -> list:
        """The MPC's per-sample records (``u``, ``u_unsat`` are the applied totals)."""
        return self.mpc.records

    @property
    def problem_log(self) -> list:
        return self.mpc.problem_log

    def reset(self) -> None:
        """Reset the MPC and the target log."""
        self.mpc.reset()
        self.target_log: list[tuple[float, float, float, bool]] = []
        """Per sample ``(t, dhat (N m), u_s (N m), target saturated)``."""
        self.target_saturated_steps = 0

    def shift_reference(self, dx: np.ndarray) -> None:
        """A reference change: the MPC's hook (the estimate is shifted by the simulator)."""
        self.mpc.shift_reference(dx)

    def target(self, dhat: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(x_s, u_s, saturated)`` for the estimate ``dhat`` (N m), the bound applied."""
        u_s = self.aug.N_u @ dhat
        bound = self.target_limit * self.u_max
        worst = float(np.max(np.abs(u_s) / np.asarray(self.u_max, dtype=float)))
        saturated = worst > self.target_limit   # clamped continuously at target_limit u_max
        if saturated:
            dhat = dhat * (self.target_limit / worst)
            u_s = np.clip(self.aug.N_u @ dhat, -bound, bound)
        return self.aug.N_s @ dhat, u_s, saturated

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Simulator interface: ``xhat`` is the augmented estimate ``[xhat; dhat]``."""
        xhat = np.asarray(xhat, dtype=float).reshape(-1)
        n = self.aug.n
        xh, dhat = xhat[:n], xhat[n:]
        if not np.all(np.isfinite(dhat)):
            self.target_log.append((t, math.nan, 0.0, False))
            return self.mpc.step(k, t, np.full(n, np.nan))   # the MPC's NaN guard: u = 0
        x_s, u_s, sat = self.target(dhat)
        if sat:
            self.target_saturated_steps += 1
        self.target_log.append((t, float(dhat[0]), float(u_s[0]), sat))
        n_rec = len(self.mpc.records)
        v = self.mpc.step(k, t, xh - x_s)
        u = np.clip(u_s + v, -self.u_max, self.u_max)
        if len(self.mpc.records) > n_rec:
            rec = self.mpc.records[n_rec]
            self.mpc.records[n_rec] = dataclasses.replace(
                rec, u=float(u[0]), u_unsat=float(u_s[0] + rec.u_unsat))
        return u

    def result_info(self) -> dict:
        """Entries for the result's ``info``: the design, the final estimate, the target
        saturations (and a warning when there were any)."""
        info = {"offset_free": {
            "target_saturated_steps": self.target_saturated_steps,
            "dhat_final_Nm": self.target_log[-1][1] if self.target_log else None,
            "u_s_final_Nm": self.target_log[-1][2] if self.target_log else None,
            "design_gamma": self.design.gamma,
            "design_certificate_max_eig": self.design.certificate_margin,
            "L": self.design.L[:, :, 0].tolist()}}
        info["offset_free"]["target_saturated_final"] = bool(self.target_log
                                                             and self.target_log[-1][3])
        if info["offset_free"]["target_saturated_final"]:
            info["offset_free"]["warning"] = (
                f"the estimated load needed |u_s| >= u_max = {float(np.max(self.u_max)):g} N m "
                f"at the end of the run ({self.target_saturated_steps} samples in all): the "
                f"target was limited to {self.target_limit:g} u_max, so an offset remains (the "
                "load is beyond what the input bound can hold)")
        return info


__all__ = ["TARGET_LIMIT", "OffsetFreeMPC"]
