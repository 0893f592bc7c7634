"""Registration of the delay-aware proposed controller (docs/driveline.md section 4)."""

from __future__ import annotations

from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
from camt_mpc.sim.registry import register_controller


@register_controller("proposed-delay")
def proposed_delay(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """the proposed MPC on the estimate predicted over the known network delay"""
    from camt_mpc.control.delay_aware import DelayAwareMPC
    from camt_mpc.sim.builtin_controllers import _proposed_mpc

    cfg = setup.config
    return DelayAwareMPC(_proposed_mpc(setup, solver, tol), cfg.vehicle.k_a(cfg.road.nominal))
