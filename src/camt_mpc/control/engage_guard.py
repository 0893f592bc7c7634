"""The engagement guard: the speed difference predicted at tooth contact (docs/shift.md, 20).

The supervisor's engage check of section 5 reads a speed difference and treats it as current.
With a counting sensor the reading is the mean over its window (the speed at the window's
centre, ``T_w / 2`` old), and over the CAN link it is a frame ``d_f`` old (or older, when frames
are lost). :class:`EngageGuard` keeps, per component (motor side ``omega_m``, output side
``i_o omega_o``), the time stamp of the reading, a slope from consecutive distinct frames
(filtered over 5 ms) and predicts the sleeve's speed difference at tooth contact
``dw_read + s e`` with ``e = r_m (a_m + t_c) / i - r_o (a_o + t_c)`` for ``s`` in
``[0, 1 + kappa]``; it refuses to engage on a frame older than ``d_max``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RATE_FILTER_S = 0.005
"""Time constant (s) of the first-order filter of the slopes (the supervisor's, section 5)."""


@dataclass
class GuardCounts:
    """What the guard refused: steps and episodes on a stale frame, steps on the prediction."""

    stale_steps: int = 0
    stale_episodes: int = 0
    predicted_steps: int = 0

    def as_dict(self) -> dict[str, int]:
        """Plain data (metrics.json)."""
        return {"stale_steps": self.stale_steps, "stale_episodes": self.stale_episodes,
                "predicted_steps": self.predicted_steps}


class EngageGuard:
    """Time-stamped speed readings, their slopes and the prediction at contact.

    Parameters
    ----------
    kappa : float
        Slope growth allowed before contact (-, ``transmission.engage_slope_growth``).
    max_age_s : float
        Oldest frame the guard engages on (s, ``transmission.engage_max_age_s``).
    t_contact : float
        Sleeve travel time from a stroke command at rest to tooth contact (s).
    window_m_s, window_o_s : float
        Counting windows (s) of the motor resolver and the output-shaft sensor (0: exact).
    """

    def __init__(self, kappa: float, max_age_s: float, t_contact: float,
                 window_m_s: float = 0.0, window_o_s: float = 0.0) -> None:
        self.kappa, self.max_age = float(kappa), float(max_age_s)
        self.t_c = float(t_contact)
        self.half_m, self.half_o = 0.5 * float(window_m_s), 0.5 * float(window_o_s)
        self.counts = GuardCounts()
        self.r_m = 0.0      # d omega_m / dt (rad/s^2)
        self.r_o = 0.0      # d (i_o omega_o) / dt (rad/s^2)
        self._prev: tuple[float, float, float] | None = None
        self._stale = False

    def restart(self) -> None:
        """Forget the last frame (at the start of a neutral phase); the slopes are kept."""
        self._prev = None
        self._stale = False

    def update(self, t_frame: float, w_m: float, w_oi: float) -> None:
        """Take the reading of the frame sampled at ``t_frame`` (s): motor speed ``w_m`` and
        output side ``i_o omega_o`` (rad/s). A frame seen before changes nothing."""
        p = self._prev
        if p is not None and t_frame <= p[0] + 1e-12:
            return
        if p is not None:
            h = t_frame - p[0]
            a = min(1.0, h / RATE_FILTER_S)
            self.r_m += a * ((w_m - p[1]) / h - self.r_m)
            self.r_o += a * ((w_oi - p[2]) / h - self.r_o)
        self._prev = (t_frame, w_m, w_oi)

    def extrapolation(self, t: float, t_frame: float, ratio: float, horizon: float) -> float:
        """``r_m (a_m + horizon) / ratio - r_o (a_o + horizon)`` (rad/s): how far the sleeve's
        speed difference moves from the reading to ``horizon`` s after ``t``."""
        d_f = max(0.0, t - t_frame)
        return (self.r_m * (d_f + self.half_m + horizon) / ratio
                - self.r_o * (d_f + self.half_o + horizon))

    def may_engage(self, t: float, t_frame: float, dw: float, ratio: float, limit: float
                   ) -> bool:
        """Whether the sleeve may be sent: the frame is at most ``max_age_s`` old and
        ``|dw + s e| <= limit`` for ``s`` in ``[0, 1 + kappa]`` (both ends; an interval)."""
        if abs(dw) > limit:
            return False
        if t - t_frame > self.max_age + 1e-12:     # hold: wait for a fresh frame
            self.counts.stale_steps += 1
            if not self._stale:
                self.counts.stale_episodes += 1
            self._stale = True
            return False
        self._stale = False
        e = self.extrapolation(t, t_frame, ratio, self.t_c)
        if abs(dw + (1.0 + self.kappa) * e) > limit:
            self.counts.predicted_steps += 1
            return False
        return True

    def current(self, t: float, t_frame: float, dw: float, ratio: float) -> float:
        """The reading ``dw`` (rad/s) carried to now (the retract check)."""
        return dw + self.extrapolation(t, t_frame, ratio, 0.0)


def reading_time(t: float, t_frame: float | None) -> float:
    """The frame time (s) of a reading: ``t_frame``, or ``t`` for a current one (None/NaN)."""
    return t if t_frame is None or math.isnan(t_frame) else float(t_frame)


__all__ = ["EngageGuard", "GuardCounts", "RATE_FILTER_S", "reading_time"]
