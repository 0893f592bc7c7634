"""The package's own controllers, registered by name in :mod:`camt_mpc.sim.registry`.

Each factory takes ``(setup, solver=None, tol=DEFAULT_TOLERANCES)``: a built scenario
(:class:`~camt_mpc.sim.closed_loop.ClosedLoopSetup`), an online solver that overrides the
scenario's (only the proposed MPC has one) and the numerical tolerances. The peers are imported
when their factory is called, so that a missing optional dependency of one peer does not stop
the others: ``linear-mpc`` (OSQP) and ``nmpc`` (CasADi) need the extra ``[peers]``, and without
it their factory raises a one-line :class:`~camt_mpc.errors.MissingExtraError` (exit 2).
"""

from __future__ import annotations

import numpy as np

from camt_mpc.errors import require
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
from camt_mpc.sim.registry import register_controller


def _proposed_mpc(setup, solver: str | None, tol: Tolerances):
    from camt_mpc.control.mpc import LPVMPCController

    c = setup.config.controller
    budget = None if c.time_budget_ms is None else c.time_budget_ms / 1e3
    return LPVMPCController(setup.model, setup.online_settings(), solver or c.solver,
                            alpha_retries=c.alpha_retries, gain_hold=c.gain_hold,
                            time_budget_s=budget, tol=tol, tie_break=c.tie_break)


@register_controller("proposed")
def proposed(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """the paper's observer-based LPV-MPC (Theorem 1 + (50)), sampled, certified per sample"""
    return _proposed_mpc(setup, solver, tol)


@register_controller("proposed-of")
def proposed_of(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """the proposed MPC on the disturbance-augmented observer (offset-free tracking)"""
    from camt_mpc.control.offset_free import OffsetFreeMPC

    cfg = setup.config
    return OffsetFreeMPC(_proposed_mpc(setup, solver, tol),
                         cfg.vehicle.k_a(cfg.road.nominal), tol=tol)


@register_controller("baseline")
def baseline(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """the state feedback of the paper's reference [4] (53)"""
    from camt_mpc.control.baseline import StateFeedbackBaseline

    b, c = setup.config.baseline, setup.config.controller
    return StateFeedbackBaseline(b.K, b.u_max if b.u_max is not None else c.u_max, b.period_s)


def _decay_rate(setup) -> float:
    from camt_mpc.control.peers.lqr import default_decay_rate

    c = setup.config.controller
    return default_decay_rate(setup.config.vehicle, c.u_max, c.state_scale[1])


@register_controller("lqr")
def lqr(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """certainty-equivalence discrete LQR with a prescribed decay rate, on the observer"""
    from camt_mpc.control.peers.lqr import ObserverLQR

    st, c = setup.online_settings(), setup.config.controller
    return ObserverLQR(setup.model, st.L_weight, st.R_weight, c.T, c.u_max, _decay_rate(setup))


@register_controller("pi")
def pi(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """PI on the measured wheel-speed error only"""
    from camt_mpc.control.peers.pi import SpeedPI

    return SpeedPI(setup.config.vehicle, setup.config.controller.T,
                   setup.config.controller.u_max)


@register_controller("linear-mpc", requires=(("osqp", "peers"),))
def linear_mpc(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """input-constrained linear MPC (OSQP) on the Euler LPV model frozen at theta-hat"""
    require("osqp", "peers", "controller 'linear-mpc'")
    from camt_mpc.control.peers.linear_mpc import LinearMPC

    st, cfg = setup.online_settings(), setup.config
    c = cfg.controller
    return LinearMPC(setup.model, setup.observer, cfg.reference, st.L_weight, st.R_weight,
                     c.T, c.u_max, c.state_scale, _decay_rate(setup))


@register_controller("nmpc", requires=(("casadi", "peers"),))
def nmpc(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """multiple-shooting NMPC on the nonlinear plant (CasADi + IPOPT), on an EKF"""
    require("casadi", "peers", "controller 'nmpc'")
    from camt_mpc.control.peers.ekf import default_covariances
    from camt_mpc.control.peers.nmpc import NonlinearMPC

    st, cfg = setup.online_settings(), setup.config
    c = cfg.controller
    return NonlinearMPC(
        cfg.vehicle, cfg.road.nominal, setup.model, cfg.reference, st.L_weight, st.R_weight,
        c.T, c.u_max, c.state_scale, _decay_rate(setup), np.array(cfg.initial.estimate),
        ekf_covariances=default_covariances(c.T, cfg.simulation.noise_std))

from camt_mpc.export import sil as _sil  # noqa: E402,F401  (registers proposed-c, issue 24)
from camt_mpc.sim import delay_controllers as _delay_controllers  # noqa: E402,F401  (issue 21)
from camt_mpc.sim import shift_controllers as _shift_controllers  # noqa: E402,F401  (issue 22)
