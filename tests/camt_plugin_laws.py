"""A controller plugin from outside the package (the registry's test, issue 19 item 2).

Importing this module registers two controllers with :func:`camt_mpc.register_controller`:

* ``zero-torque`` -- ``u = 0`` N m at every sample (the open-loop drivetrain on the reference
  torque; its wheel-speed error is the disturbance's);
* ``fixed-gain`` -- ``u = sat(K xhat)`` with the constant gain of the paper's reference [4]
  (the scenario's ``[baseline] K``) on the LPV observer's estimate, sampled at the MPC period.

``camt-mpc simulate ... --plugin camt_plugin_laws --controllers zero-torque`` accepts them
when this folder is on ``PYTHONPATH``.
"""

from __future__ import annotations

import numpy as np

from camt_mpc import register_controller


class FixedGainLaw:
    """``u = clip(K xhat, -u_max, u_max)`` every ``period_s`` (N m)."""

    estimator = "lpv-observer (28)"

    def __init__(self, name: str, K: np.ndarray, period_s: float, u_max: float) -> None:
        self.name, self.period_s, self.u_max = name, float(period_s), float(u_max)
        self.K = np.atleast_2d(np.asarray(K, dtype=float))

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.clip(self.K @ xhat, -self.u_max, self.u_max)

    def reset(self) -> None:
        pass

    def shift_reference(self, dx: np.ndarray) -> None:
        pass


@register_controller("zero-torque", description="no correction torque: u = 0 N m")
def zero_torque(setup, solver=None, tol=None):
    c = setup.config.controller
    return FixedGainLaw("zero-torque", np.zeros((1, 3)), c.T, c.u_max)


@register_controller("fixed-gain")
def fixed_gain(setup, solver=None, tol=None):
    """the baseline's constant gain K of [4] on the observer's estimate, sampled"""
    c = setup.config.controller
    return FixedGainLaw("fixed-gain", setup.config.baseline.K, c.T, c.u_max)
