"""The CAN link in the shift loop (docs/shift.md, section 19).

The measurement frames (the three speed readings, sensor -> ECU) and the command frames (the
motor torque request, ECU -> inverter) pass the link of :mod:`camt_mpc.sim.network` (fixed
delay, seeded uniform jitter, frame loss that holds the last value, newest frame wins, lost and
late frames counted), the same model and the same random streams (``default_rng((seed, 21,
direction))``) as the driveline engine of docs/driveline.md section 4: reused here, not copied.

During a shift the ECU reads and commands at every integration step, so both directions carry
one frame per step (``dt``, 1 ms: a 1 kHz frame, CAN FD class); with a link the in-gear steps
are integrated one by one as well (no batching), so a command that arrives between two
controller samples takes effect at its arrival step. Before the first measurement frame has
arrived the ECU holds the reading of t = 0 (the steady state the run starts in); before the
first command frame the inverter holds the torque in force at t = 0. The sleeve actuator is
driven by the transmission controller directly (not over the link).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from camt_mpc.sim.network import COMMAND, LOST, MEASUREMENT, Link, held_frames


class ShiftLink:
    """Both directions of the link of one shift run.

    Parameters
    ----------
    config : ScenarioConfig
        The shift scenario (``driveline`` delays, jitters, loss; ``simulation`` seed, dt,
        t_end).
    T0 : float
        Torque request (N m) the inverter holds before the first command frame.
    """

    def __init__(self, config, T0: float) -> None:
        dl, sim = config.driveline, config.simulation
        self.dt = sim.dt_s
        n = int(round(sim.t_end_s / self.dt))
        t = np.arange(n + 1) * self.dt
        self.arr_m = Link(dl.measurement_delay_s, dl.measurement_jitter_s, dl.frame_loss,
                          self.dt, sim.seed, MEASUREMENT).schedule(t)
        self.arr_c = Link(dl.command_delay_s, dl.command_jitter_s, dl.frame_loss, self.dt,
                          sim.seed, COMMAND).schedule(t)
        self.held_m, self.late_m = held_frames(self.arr_m, n)
        self.held_c, self.late_c = held_frames(self.arr_c, n)
        self.readings = np.full((3, n + 1), np.nan)
        self.cmds = np.full(n + 1, np.nan)
        self.T0 = float(T0)

    def receive(self, n: int, reading: tuple[float, float, float]
                ) -> tuple[float, float, float]:
        """Send the sensor reading taken at grid point ``n`` and return the one in force at
        the ECU at ``n`` (the newest frame arrived; the reading of t = 0 before any)."""
        self.readings[:, n] = reading
        m = int(self.held_m[n])
        v = self.readings[:, m if m >= 0 else 0]
        return float(v[0]), float(v[1]), float(v[2])

    def frame_time(self, n: int) -> float:
        """Time stamp (s) of the reading in force at the ECU at grid point ``n`` (the sample
        time of the newest frame arrived; 0, the reading of t = 0, before any)."""
        m = int(self.held_m[n])
        return max(m, 0) * self.dt

    def command(self, n: int, T_c: float) -> float:
        """Send the torque request ``T_c`` (N m) of grid point ``n``; returns the request in
        force at the inverter at ``n``."""
        self.cmds[n] = T_c
        m = int(self.held_c[n])
        return self.T0 if m < 0 else float(self.cmds[m])

    def counts(self, n_end: int) -> dict[str, Any]:
        """Frames sent, lost and late per direction up to grid point ``n_end``, and the
        delays (s) of the frames that arrived."""
        out = {}
        for name, arr in (("measurement", self.arr_m), ("command", self.arr_c)):
            a = arr[:n_end + 1]
            ok = a != LOST
            d = (a[ok] - np.nonzero(ok)[0]) * self.dt
            _, late = held_frames(a, n_end)
            out[name] = {"sent": int(a.size), "lost": int(np.sum(~ok)), "late": int(late),
                         "delay_mean_s": float(np.mean(d)) if d.size else None,
                         "delay_max_s": float(np.max(d)) if d.size else None}
        return out


def shift_link(config, dl) -> ShiftLink | None:
    """The link of a shift run with the driveline ``dl`` (None: no delay, jitter or loss)."""
    if dl is None or not config.driveline.has_network:
        return None
    return ShiftLink(config, dl.T_c)


__all__ = ["ShiftLink", "shift_link"]
