"""Driveline elements beyond the paper's ideal plant: backlash, motor torque dynamics, encoder.

Equations, defaults and their sources, and limits: ``docs/driveline.md``. The compiled
functions are the one definition of each element; the dataclasses hold their parameters (and
are reusable by other loops, e.g. a shift plant).

* :func:`lash_torque` -- dead-zone shaft torque with internal damping (Nordin and Gutman),
  in the twist coordinate ``phi`` with total lash ``b`` (``|phi| <= b/2`` is the gap).
* :func:`envelope_limit`, :func:`motor_torque_rate` -- torque-speed envelope (constant torque
  below base speed, constant power above) and first-order lag with a rate limit.
* :func:`encoder_speed` -- speed from counts of a position sensor over a window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from camt_mpc.jit import jit


@jit
def lash_region(phi, a):
    """Contact mode of twist ``phi`` (rad) with half lash ``a`` (rad): ``+1`` drive-side
    contact (``phi > a``), ``-1`` coast-side contact (``phi < -a``), ``0`` in the gap."""
    if phi > a:
        return 1
    if phi < -a:
        return -1
    return 0


@jit
def lash_torque(phi, dphi, k, c, a, mode):
    """Shaft torque (N m) of the dead-zone model in contact mode ``mode``.

    Parameters
    ----------
    phi : float
        Total twist (rad), gap included.
    dphi : float
        Twist rate ``omega_m / i - omega_w`` (rad/s).
    k, c : float
        Shaft stiffness (N m/rad) and damping (N m s/rad).
    a : float
        Half lash ``b / 2`` (rad).
    mode : int
        ``+1``, ``-1`` or ``0`` (:func:`lash_region` at the start of the step: the mode is
        frozen over an integration step, events switch it).

    Returns
    -------
    float
        ``max(0, k (phi - a) + c dphi)`` in mode +1, ``min(0, k (phi + a) + c dphi)`` in mode
        -1, 0 in the gap.
    """
    if mode > 0:
        return max(0.0, k * (phi - a) + c * dphi)
    if mode < 0:
        return min(0.0, k * (phi + a) + c * dphi)
    return 0.0


@jit
def envelope_limit(omega_m, T_peak, P_peak):
    """Torque limit (N m) of the envelope at motor speed ``omega_m`` (rad/s): ``T_peak`` up to
    the base speed ``P_peak / T_peak``, ``P_peak / |omega_m|`` above (``inf`` values: none)."""
    w = abs(omega_m)
    if w * T_peak > P_peak:
        return P_peak / w
    return T_peak


@jit
def motor_torque_rate(T_d, T_c, omega_m, tau, rate, T_peak, P_peak):
    """``dT_d/dt`` (N m/s) of the delivered torque: ``clip((T_t - T_d) / tau, -rate, rate)``
    with ``T_t = clip(T_c, +-envelope_limit(omega_m))`` (``tau > 0`` s)."""
    lim = envelope_limit(omega_m, T_peak, P_peak)
    T_t = min(max(T_c, -lim), lim)
    d = (T_t - T_d) / tau
    return min(max(d, -rate), rate)


@jit
def encoder_speed(theta_now, theta_then, counts_per_rev, window):
    """Speed (rad/s) from the counts ``floor(N theta / 2 pi)`` of a sensor with ``N`` counts per
    revolution at the end and the start of a window of ``window`` s."""
    scale = counts_per_rev / (2.0 * math.pi)
    dc = math.floor(theta_now * scale) - math.floor(theta_then * scale)
    return dc / (scale * window)


@dataclass(frozen=True)
class BacklashModel:
    """Dead-zone shaft (docs/driveline.md section 1).

    Attributes
    ----------
    lash_rad : float
        Total backlash ``b`` (rad) in the twist coordinate; 0: the linear shaft.
    """

    lash_rad: float = 0.0

    @property
    def half(self) -> float:
        """``a = b / 2`` (rad)."""
        return 0.5 * self.lash_rad

    def torque(self, phi: float, dphi: float, k: float, c: float) -> float:
        """Shaft torque (N m) at twist ``phi`` (rad) and rate ``dphi`` (rad/s) with the mode of
        ``phi`` (the linear shaft when the lash is 0)."""
        if self.lash_rad == 0:
            return c * dphi + k * phi
        return lash_torque(phi, dphi, k, c, self.half, lash_region(phi, self.half))

    def contact_time(self, phi0: float, rate: float) -> float:
        """Time (s) for the twist to reach the far side of the gap from ``phi0`` inside it at a
        constant twist rate ``rate`` (rad/s): the analytic contact time of a free gap."""
        if rate > 0:
            return (self.half - phi0) / rate
        if rate < 0:
            return (-self.half - phi0) / rate
        return math.inf


@dataclass(frozen=True)
class MotorTorqueModel:
    """Delivered motor torque (docs/driveline.md section 2).

    Attributes
    ----------
    time_constant_s : float
        ``tau_m`` (s); 0: no lag.
    rate_limit_Nm_per_s : float
        ``R`` (N m/s); ``inf``: none.
    peak_torque_Nm, peak_power_W : float
        Envelope (N m, W); ``inf``: none.
    """

    time_constant_s: float = 0.0
    rate_limit_Nm_per_s: float = math.inf
    peak_torque_Nm: float = math.inf
    peak_power_W: float = math.inf

    @property
    def has_lag(self) -> bool:
        """Whether the delivered torque is a state (a lag)."""
        return self.time_constant_s > 0

    def limit(self, omega_m: float) -> float:
        """Envelope torque limit (N m) at ``omega_m`` (rad/s)."""
        return envelope_limit(omega_m, self.peak_torque_Nm, self.peak_power_W)

    def rate(self, T_d: float, T_c: float, omega_m: float) -> float:
        """``dT_d/dt`` (N m/s); needs a lag."""
        return motor_torque_rate(T_d, T_c, omega_m, self.time_constant_s,
                                 self.rate_limit_Nm_per_s, self.peak_torque_Nm,
                                 self.peak_power_W)


@dataclass(frozen=True)
class EncoderModel:
    """Counting speed sensor (docs/driveline.md section 3).

    Attributes
    ----------
    counts_per_rev : int
        ``N``; 0: the ideal measurement.
    window_s : float
        ``T_w`` (s).
    """

    counts_per_rev: int = 0
    window_s: float = 0.01

    @property
    def resolution(self) -> float:
        """Speed resolution ``2 pi / (N T_w)`` (rad/s)."""
        return 2.0 * math.pi / (self.counts_per_rev * self.window_s)

    def speed(self, theta_now: float, theta_then: float, window: float | None = None) -> float:
        """Measured speed (rad/s) from the angles (rad) at the window's end and start."""
        return encoder_speed(theta_now, theta_then, float(self.counts_per_rev),
                             self.window_s if window is None else window)


__all__ = ["BacklashModel", "EncoderModel", "MotorTorqueModel", "encoder_speed",
           "envelope_limit", "lash_region", "lash_torque", "motor_torque_rate"]
