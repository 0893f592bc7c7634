"""Phase controllers of the shift loop, registered by name (docs/shift.md, section 7).

``proposed-shift`` (the paper's LPV-MPC per gear + a Theorem-1 MPC of the motor side in
neutral) and ``conventional-shift`` (PI in gear, open-loop torque ramps, PI synchroniser). Their
factories take a :class:`~camt_mpc.sim.shift_loop.ShiftSetup`; in a shift scenario ``camt-mpc
simulate`` runs ``proposed`` as ``proposed-shift`` and ``baseline`` as ``conventional-shift``.
"""

from __future__ import annotations

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.online.problem import OnlineProblemSettings
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
from camt_mpc.sim.registry import register_controller

SHIFT_ALIASES = {"proposed": "proposed-shift", "baseline": "conventional-shift"}
"""Names of the one-speed loop mapped to their shift-loop counterparts."""

SHIFT_FLAG = "shift_loop"
"""Attribute (True) of a factory that builds a shift-loop controller from a
:class:`~camt_mpc.sim.shift_loop.ShiftSetup` (a plugin sets it on its own factory)."""


def shift_factory(name: str):
    """The factory of the registered shift controller ``name`` (aliases applied), or a
    :class:`ConfigError` naming the controller and the shift controllers there are."""
    from camt_mpc.sim.registry import controller_names, get_controller

    real = SHIFT_ALIASES.get(name, name)
    entry = get_controller(real)
    if not getattr(entry.factory, SHIFT_FLAG, False):
        ok = [n for n in controller_names() if getattr(get_controller(n).factory, SHIFT_FLAG,
                                                       False)]
        raise ConfigError("--controllers", name, "a shift controller for a shift scenario: "
                          f"{', '.join(ok)} (proposed and baseline stand for "
                          "proposed-shift and conventional-shift)", choices=ok)
    return entry.factory

SYNC_W_MAX_NM = 5.0
"""Disturbance bound (N m) of the neutral-phase model: unmodelled motor loss and torque error."""
SYNC_U_SHARE = 0.2
"""Input bound of the synchroniser MPC around its feed-forward, as a share of the motor limit."""


def _need_shift(setup, name: str) -> None:
    if not hasattr(setup, "gb"):
        raise ConfigError("--controllers", name, "a controller of the one-speed loop: "
                          f"{name} needs a shift scenario ([transmission] or "
                          "vehicle.gear_ratios)")


def gear_settings(setup, gear) -> OnlineProblemSettings:
    """Online problem settings of one gear (the scenario's, epsilon of that gear)."""
    c = setup.config.controller
    R = c.R_weight if c.R_weight is not None else 1.0 / c.u_max**2
    return OnlineProblemSettings(
        T=c.T, u_max=[c.u_max], w_max=[c.w_max], L_weight=np.diag(c.L_weight_diag),
        R_weight=np.array([[R]]), alpha=c.alpha, eps=gear.eps, q_min=c.q_min,
        state_scale=c.state_scale)


def sync_model(gb) -> PolytopicErrorModel:
    """The neutral-phase motor-side model ``J_n x' = -c_m x + u + d`` (1 state, one vertex
    repeated: no scheduling parameter)."""
    A0 = np.array([[-gb.c_m / gb.J_n]])
    return PolytopicErrorModel.from_affine(A0, np.zeros((1, 1, 1)), np.array([[1.0 / gb.J_n]]),
                                           np.array([[1.0 / gb.J_n]]), np.array([[1.0]]),
                                           ParameterBox(0.0, 1.0))


def sync_settings(setup) -> OnlineProblemSettings:
    """Theorem-1 settings of the synchroniser: period ``sync_period_s``, Bryson weights on
    1 rad/s of motor-speed error and the input bound, no coupling (50): the state is measured."""
    tr = setup.tr
    u_max = SYNC_U_SHARE * tr.motor_torque_max_Nm
    return OnlineProblemSettings(
        T=tr.sync_period_s, u_max=[u_max], w_max=[SYNC_W_MAX_NM], L_weight=np.diag([1.0]),
        R_weight=np.array([[1.0 / u_max**2]]), alpha=setup.config.controller.alpha, eps=None,
        q_min=0.0, state_scale=[10.0])


def sync_period_factor(setup) -> tuple[int, dict | None]:
    """The synchroniser MPC's period as a multiple of ``sync_period_s`` and its certificate
    with the controller's motor lag and the motor sensor's window
    (:func:`camt_mpc.sim.sync_lag_certificate.choose_period`, docs/shift.md section 17.3);
    ``(1, None)`` without a lag and with an instantaneous reading (the certificate of
    section 12 then holds as it is)."""
    motor = getattr(setup, "ctrl_motor", None)
    tau = motor.time_constant_s if motor is not None else 0.0
    Tw = getattr(setup, "motor_window_s", 0.0)
    if tau == 0 and Tw == 0:
        return 1, None
    from camt_mpc.sim.sync_lag_certificate import choose_period

    return choose_period(setup.gb.J_n, setup.gb.c_m, tau, setup.tr.sync_period_s, Tw)


@register_controller("proposed-shift")
def proposed_shift(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """the proposed LPV-MPC per gear in unload/reload, a Theorem-1 MPC synchroniser in neutral"""
    from camt_mpc.control.mpc import LPVMPCController
    from camt_mpc.control.shift_control import ProposedShiftController

    _need_shift(setup, "proposed-shift")
    c = setup.config.controller
    budget = None if c.time_budget_ms is None else c.time_budget_ms / 1e3
    for g in setup.gears:
        g.mpc = LPVMPCController(g.model, gear_settings(setup, g), solver or c.solver,
                                 alpha_retries=c.alpha_retries, gain_hold=c.gain_hold,
                                 time_budget_s=budget, tol=tol, tie_break=c.tie_break)
    k, lag_cert = sync_period_factor(setup)
    st = sync_settings(setup)
    if k > 1:
        from dataclasses import replace

        st = replace(st, T=k * st.T)
    sync = LPVMPCController(sync_model(setup.gb), st, solver or c.solver,
                            alpha_retries=c.alpha_retries, tol=tol, tie_break=c.tie_break)
    ctrl = ProposedShiftController(setup.gears, setup.tr, setup.gb, setup.config.road.nominal,
                                   c.T, sync)
    ctrl.sync_every, ctrl.sync_lag_cert = k, lag_cert
    ctrl.configure_sync(getattr(setup, "ctrl_motor", None), getattr(setup, "motor_window_s", 0.0))
    return ctrl


proposed_shift.shift_loop = True


@register_controller("conventional-shift")
def conventional_shift(setup, solver: str | None = None,
                       tol: Tolerances = DEFAULT_TOLERANCES):
    """open-loop torque ramps + PI speed synchroniser, PI on the wheel speed in gear"""
    from camt_mpc.control.shift_control import ConventionalShiftController

    _need_shift(setup, "conventional-shift")
    for g in setup.gears:
        g.mpc = None
    c = setup.config.controller
    ctrl = ConventionalShiftController(setup.gears, setup.tr, setup.gb,
                                       setup.config.road.nominal, c.T, c.u_max)
    ctrl.configure_sync(getattr(setup, "ctrl_motor", None), getattr(setup, "motor_window_s", 0.0))
    return ctrl


conventional_shift.shift_loop = True
