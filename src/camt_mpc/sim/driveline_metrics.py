"""Metrics of a run with the real driveline (docs/driveline.md, group ``driveline``).

* ``lash_contacts`` (impacts), ``lash_separations``, ``impact_velocity_max_rad_s`` (largest
  ``|omega_m / i - omega_w|`` at a contact, rad/s), ``time_in_lash_s``;
* ``jerk_peak_m_s3`` and ``jerk_rms_m_s3``: longitudinal jerk ``d/dt (r_w domega_w/dt)`` with
  ``domega_w/dt = (T_f - T_road) / J_v`` from the recorded torques, differenced on the RK4 grid
  (``dt``; a contact's torque jump shows as ``c_f dphi / (J_v dt) r_w``: the peak depends on
  the grid, the RMS much less);
* ``shuffle_amplitude_m_s2``: half the peak-to-peak of the vehicle acceleration after the
  tip-in (the last upward reference step), over :data:`SHUFFLE_WINDOW_S`, after removing its
  moving average over one period of the shaft mode ``f = sqrt(k_f (1/J_v + 1/(i^2 J_mg))) /
  (2 pi)`` (what is left is the oscillation, the shuffle); ``None`` without a tip-in;
* frames lost and discarded per direction of the link (when there is one).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from camt_mpc.sim.results import SimulationResult

SHUFFLE_WINDOW_S = 1.0
"""Window after the tip-in (s) over which the shuffle amplitude is taken."""


def vehicle_acceleration(r: SimulationResult) -> np.ndarray:
    """Longitudinal acceleration ``r_w (T_f - T_road) / J_v`` (m/s^2) on the grid."""
    v = r.config.true_vehicle
    return v.r_w * (r.data["T_f"] - r.data["T_road"]) / v.J_v


def shaft_mode_hz(r: SimulationResult) -> float:
    """Frequency (Hz) of the undamped shaft mode of the plant."""
    v = r.config.true_vehicle
    return math.sqrt(v.k_f * (1.0 / v.J_v + 1.0 / (v.i**2 * v.J_mg))) / (2.0 * math.pi)


def tip_in_time(r: SimulationResult) -> float | None:
    """Time (s) of the last upward step of the reference, or None."""
    ref = r.config.reference
    if ref.cycle is not None:
        return None
    ups = [t for (t, w), (_, w0) in zip(ref.steps[1:], ref.steps[:-1], strict=True) if w > w0]
    return ups[-1] if ups else None


def shuffle_amplitude(r: SimulationResult) -> float | None:
    """Half peak-to-peak (m/s^2) of the oscillating part of the acceleration after the tip-in."""
    t0 = tip_in_time(r)
    if t0 is None:
        return None
    t, a = r.data["t"], vehicle_acceleration(r)
    dt = float(t[1] - t[0])
    n_p = max(1, int(round(1.0 / (shaft_mode_hz(r) * dt))))
    mask = (t >= t0) & (t <= t0 + SHUFFLE_WINDOW_S)
    if mask.sum() < 2 * n_p:
        return None
    seg = a[mask]
    trend = np.convolve(seg, np.ones(n_p) / n_p, mode="valid")
    lo = n_p // 2
    osc = seg[lo:lo + len(trend)] - trend
    return 0.5 * float(np.max(osc) - np.min(osc))


def driveline_metrics(r: SimulationResult) -> dict[str, Any]:
    """The ``driveline`` metric group (see the module docstring)."""
    info = r.info["driveline"]
    ev = info["events"]
    contacts = [e for e in ev if abs(e["kind"]) == 1]
    t = r.data["t"]
    jerk = np.diff(vehicle_acceleration(r)) / np.diff(t)
    shuffle = shuffle_amplitude(r)
    out: dict[str, Any] = {
        "lash_contacts": int(info["n_contacts"]),
        "lash_separations": int(info["n_separations"]),
        "impact_velocity_max_rad_s": float(info["impact_velocity_max_rad_s"]),
        "first_impact_s": contacts[0]["t"] if contacts else None,
        "time_in_lash_s": float(info["time_in_lash_s"]),
        "event_capped_steps": int(info["capped_steps"]),
        "jerk_peak_m_s3": float(np.max(np.abs(jerk))) if len(jerk) else 0.0,
        "jerk_rms_m_s3": float(np.sqrt(np.mean(jerk**2))) if len(jerk) else 0.0,
        "shuffle_amplitude_m_s2": shuffle,
        "shaft_mode_hz": shaft_mode_hz(r),
    }
    if info.get("frames"):
        out["frames"] = info["frames"]
    return out


__all__ = ["SHUFFLE_WINDOW_S", "driveline_metrics", "shaft_mode_hz", "shuffle_amplitude",
           "tip_in_time", "vehicle_acceleration"]
