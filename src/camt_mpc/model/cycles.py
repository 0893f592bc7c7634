"""Standard drive cycles as wheel-speed references (UDDS, HWFET, US06, WLTC classes, NEDC).

The traces (1 Hz, ``time_s,speed_mps``) are shipped in ``camt_mpc/data/drive_cycles`` with their
sources (the regulations, and the open-source packages the files were taken from) in
``SOURCES.md`` there. A cycle is turned into a wheel-speed reference ``omega_w*(t) = s v(t)/r_w``
by linear interpolation (``s`` a speed scale); its derivative (piecewise constant, rad/s^2) feeds
the acceleration term of the steady-state torque (see :func:`camt_mpc.model.lpv.steady_state`).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np

from camt_mpc.errors import ConfigError

CYCLES = ("udds", "hwfet", "us06", "wltc_class1", "wltc_class2", "wltc_class3a",
          "wltc_class3b", "nedc")


@dataclass(frozen=True)
class DriveCycle:
    """A speed trace.

    Attributes
    ----------
    name : str
    time_s : ndarray
        Sample times (s), strictly increasing from 0.
    speed_mps : ndarray
        Vehicle speed (m/s), >= 0.
    """

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray

    @property
    def duration_s(self) -> float:
        """Length of the trace (s)."""
        return float(self.time_s[-1])

    def speed(self, t: float) -> float:
        """Speed (m/s) at time t (s), linear interpolation, held beyond the ends."""
        return float(np.interp(t, self.time_s, self.speed_mps))

    def acceleration(self, t: float) -> float:
        """Slope (m/s^2) of the interpolated trace at t (right derivative; 0 beyond the end)."""
        k = int(np.searchsorted(self.time_s, t, side="right")) - 1
        if k < 0 or k >= len(self.time_s) - 1:
            return 0.0
        dt = self.time_s[k + 1] - self.time_s[k]
        return float((self.speed_mps[k + 1] - self.speed_mps[k]) / dt)


def load_cycle(name: str) -> DriveCycle:
    """Load a shipped cycle by name (see :data:`CYCLES`)."""
    if name not in CYCLES:
        raise ConfigError("reference.cycle", name, f"one of {', '.join(CYCLES)}", choices=CYCLES)
    path = resources.files("camt_mpc") / "data" / "drive_cycles" / f"{name}.csv"
    data = np.loadtxt(str(path), delimiter=",", skiprows=1)
    t, v = data[:, 0], data[:, 1]
    if t[0] != 0 or np.any(np.diff(t) <= 0) or np.any(v < 0):
        raise ConfigError(f"drive cycle {name}", str(path), "times from 0, increasing; v >= 0")
    return DriveCycle(name, t, v)
