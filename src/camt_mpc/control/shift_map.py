"""Shift map: up- and downshift speeds against the driver demand, hysteresis, time in gear.

docs/shift.md, section 6. The demand ``d`` is the wheel-torque demand over the largest wheel
torque of gear 1 (``T_max i_1 i_o``), so that one map serves every gear; the map uses it clipped
to [0, 1], the supervisor its sign (a reversal).
"""

from __future__ import annotations

import numpy as np


class ShiftMap:
    """Piecewise-linear thresholds of a validated
    :class:`~camt_mpc.sim.transmission.ShiftMapConfig`.

    Parameters
    ----------
    config : ShiftMapConfig
    n_gears : int
    """

    def __init__(self, config, n_gears: int) -> None:
        self.config = config
        self.n_gears = int(n_gears)
        self._d = np.asarray(config.demand, dtype=float)
        self._up = np.asarray(config.upshift_kmh, dtype=float).reshape(-1, self._d.size)
        self._down = np.asarray(config.downshift_kmh, dtype=float).reshape(-1, self._d.size)

    def thresholds(self, boundary: int, demand: float) -> tuple[float, float]:
        """``(v_up, v_down)`` (km/h) of boundary ``boundary`` -> ``boundary + 1`` (1-based)."""
        d = min(max(float(demand), 0.0), 1.0)
        k = boundary - 1
        if self._d.size == 1:
            return float(self._up[k, 0]), float(self._down[k, 0])
        return (float(np.interp(d, self._d, self._up[k])),
                float(np.interp(d, self._d, self._down[k])))

    def desired(self, gear: int, v_kmh: float, demand: float) -> int:
        """The gear the map asks for from ``gear`` at speed ``v_kmh`` and ``demand`` (one step
        at a time, time in gear not considered)."""
        if gear < self.n_gears and v_kmh > self.thresholds(gear, demand)[0]:
            return gear + 1
        if gear > 1 and v_kmh < self.thresholds(gear - 1, demand)[1]:
            return gear - 1
        return gear

    def target(self, gear: int, v_kmh: float, demand: float, time_in_gear_s: float) -> int:
        """:meth:`desired`, once the gear has been held ``min_time_in_gear_s``."""
        if time_in_gear_s < self.config.min_time_in_gear_s:
            return gear
        return self.desired(gear, v_kmh, demand)


__all__ = ["ShiftMap"]
