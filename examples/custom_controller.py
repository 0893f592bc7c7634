"""Plug your own controller into the closed loop.

A controller is any object with the attributes ``name``, ``period_s``, ``u_max``,
``estimator`` and the methods ``control(k, t, xhat, x)``, ``reset()`` and
``shift_reference(dx)`` (the :class:`camt_mpc.sim.closed_loop.Controller` protocol; see
docs/controllers.md). Here: a sampled proportional-integral law on the observer's wheel-speed
error estimate, compared with the paper's two controllers.

    python examples/custom_controller.py
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


class EstimatePI:
    """``u = -(kp xhat2 + ki int xhat2)``, sampled every ``period_s``, saturated at ``u_max``.

    It uses the LPV observer's estimate ``xhat`` (so it declares ``estimator``); the true
    state ``x`` is passed too, for laws that assume full state feedback.
    """

    name = "estimate-pi"
    estimator = "lpv_observer"

    def __init__(self, kp: float = 40.0, ki: float = 60.0, period_s: float = 0.01,
                 u_max: float = 100.0) -> None:
        self.kp, self.ki, self.period_s, self.u_max = kp, ki, period_s, u_max
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def shift_reference(self, dx: np.ndarray) -> None:
        pass  # the law works on the error coordinates, which the simulator already shifted

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        e = float(xhat[1])                      # estimated wheel-speed error (rad/s)
        u = -(self.kp * e + self.ki * self.integral)
        if abs(u) < self.u_max:                 # anti-windup: integrate only when unsaturated
            self.integral += e * self.period_s
        return np.array([np.clip(u, -self.u_max, self.u_max)])


def main() -> None:
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.5))
    setup = build(cfg)
    for ctrl in (EstimatePI(u_max=cfg.controller.u_max), "proposed", "baseline"):
        res = simulate(setup, ctrl)
        m = res.metrics()
        print(f"{res.controller:12} rms wheel-speed error {m['rms_wheel_speed_err']:.3g} rad/s, "
              f"saturated {100 * m['u_saturated_fraction']:.0f} % of the time, "
              f"groups {', '.join(m['metric_groups'])}")


if __name__ == "__main__":
    main()
