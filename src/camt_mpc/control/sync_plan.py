"""Speed reference of the neutral-phase synchronisers under a rate-limited, lagged motor
(docs/shift.md, section 17).

The motor side in neutral is ``J_n omega_m' = T_d - c_m omega_m`` with the delivered torque
``tau_m T_d' = clip(T_c - T_d, -R tau_m, R tau_m)`` (docs/driveline.md section 2). A reference
that asks for a torque step (the first-order approach of docs/shift.md section 7) cannot be
followed: at R = 2000 N m/s a swing of 250 N m takes 0.125 s, during which the motor speed
overshoots by hundreds of rad/s. :class:`SyncPlanner` plans the reference with the actuator's
own model:

* the planned net torque ``T_p`` (the feed-forward minus the loss ``c_m omega_r``) moves by at
  most ``R_p T_s`` per sample, ``R_p = RATE_SHARE R`` (the rest of the rate is the feedback's);
* it aims at ``T* = sign(E) min(T_cap, T_brake(|E|), J_n |E| / (TAIL_SAMPLES T_s))`` with
  ``E`` the speed still to go corrected for the lag: for ``tau_m T_pd' = T_p - T_pd`` the
  delivered torque's integral until rest is the command's plus ``tau_m T_pd(now)`` (exact: the
  integral of the lag equation), so ``E = omega_sync - omega_r - tau_m T_pd / J_n``;
  ``T_brake`` is the braking curve of the sampled torque ramp: ramping ``T`` to 0 in steps
  of ``R_p T_s`` gains ``T^2 / (2 J_n R_p) + T T_s / (2 J_n)`` of speed, so
  ``T_brake(E) = R_p (sqrt(T_s^2 / 4 + 2 J_n E / R_p) - T_s / 2)``; the linear tail halves
  the rest per sample near the target (``TAIL_SAMPLES = 2``);
* the reference integrates the *lagged* planned torque ``T_pd`` exactly over a sample
  (``tau_m T_pd' = T_p - T_pd``, ``J_n omega_r' = T_pd``), so the error ``omega_m - omega_r``
  carries no systematic lag error;
* ``T_cap = min(0.8 T_max, 0.9 T_lim(omega_r)) - c_m |omega_r|`` with the envelope ``T_lim``
  of the controller's motor model (at least 10 % of ``T_max``);
* a counting speed sensor reports the mean speed over its window ``T_w``:
  :meth:`SyncPlanner.windowed` is the mean of the reference over the same window (trapezoid
  over the recorded samples), the value the measurement is compared with.

Without a rate limit (``R = inf``) the planner is not used: the synchronisers keep the
reference of docs/shift.md section 7 (results without a driveline are unchanged).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

RATE_SHARE = 0.8
"""Share of the motor's torque rate limit the planned feed-forward may use (-)."""
TAIL_SAMPLES = 2.0
"""Time constant of the linear tail of the approach, in synchroniser samples (-)."""


@dataclass
class SyncPlanner:
    """Rate-limited, lag-aware speed reference of the synchroniser (module docstring).

    Parameters
    ----------
    J_n, c_m : float
        Nominal neutral-side inertia (kg m^2) and loss (N m s/rad).
    T_s : float
        Sample period of the synchroniser (s).
    T_max : float
        Controllers' motor torque limit (N m).
    rate : float
        Motor torque rate limit R (N m/s), finite.
    tau_m : float
        Motor lag time constant (s), >= 0.
    T_peak, P_peak : float
        Envelope of the controller's motor model (N m, W; ``inf``: none).
    window_s : float
        Counting window of the motor speed sensor (s; 0: an instantaneous reading).
    """

    J_n: float
    c_m: float
    T_s: float
    T_max: float
    rate: float
    tau_m: float = 0.0
    T_peak: float = math.inf
    P_peak: float = math.inf
    window_s: float = 0.0
    w_r: float = math.nan
    T_p: float = 0.0
    T_pd: float = 0.0
    t: float = 0.0
    hist: deque = field(default_factory=lambda: deque(maxlen=64))

    def reset(self, t: float, omega_m: float, T_net: float = 0.0) -> None:
        """Start at time ``t`` (s) at the motor speed ``omega_m`` (rad/s) with the net torque
        ``T_net`` (N m) delivered (the torque in force when the sleeve left)."""
        self.t, self.w_r = t, omega_m
        self.T_p = self.T_pd = T_net
        self.hist.clear()
        self.hist.append((t, omega_m))

    def cap(self) -> float:
        """Largest planned net torque (N m) at the reference speed."""
        w = abs(self.w_r)
        lim = self.T_peak if w * self.T_peak <= self.P_peak else self.P_peak / w
        return max(min(0.8 * self.T_max, 0.9 * lim) - self.c_m * w, 0.1 * self.T_max)

    def target(self, w_sync: float) -> float:
        """Net torque (N m) the plan aims at for the synchronous speed ``w_sync`` (rad/s)."""
        E = w_sync - self.w_r - self.T_pd * self.tau_m / self.J_n
        Rp, h = RATE_SHARE * self.rate, self.T_s
        brake = Rp * (math.sqrt(0.25 * h * h + 2.0 * self.J_n * abs(E) / Rp) - 0.5 * h)
        mag = min(self.cap(), brake, self.J_n * abs(E) / (TAIL_SAMPLES * h))
        return math.copysign(mag, E)

    def step(self, t: float, w_sync: float) -> float:
        """Plan one sample from ``t`` (s): move ``T_p`` towards :meth:`target`, integrate the
        reference over ``T_s``; returns the feed-forward torque command (N m) for the sample."""
        dT = RATE_SHARE * self.rate * self.T_s
        T_star = self.target(w_sync)
        self.T_p += min(max(T_star - self.T_p, -dT), dT)
        T_ff = self.T_p + self.c_m * self.w_r
        h = self.T_s
        if self.tau_m > 0:
            e = math.exp(-h / self.tau_m)
            dw = (self.T_p * h + (self.T_pd - self.T_p) * self.tau_m * (1.0 - e)) / self.J_n
            self.T_pd = self.T_p + (self.T_pd - self.T_p) * e
        else:
            dw = self.T_p * h / self.J_n
            self.T_pd = self.T_p
        self.w_r += dw
        self.t = t + h
        self.hist.append((self.t, self.w_r))
        return T_ff

    def windowed(self, t: float) -> float:
        """The reference (rad/s) as the motor's counting sensor reports it at ``t`` (s): its
        mean over ``[t - window_s, t]`` (the reference itself for an instantaneous reading)."""
        pts = [(tk, w) for tk, w in self.hist if tk <= t + 1e-12]
        if not pts:
            return self.w_r
        if self.window_s <= 0 or len(pts) == 1:
            return pts[-1][1]
        t0 = t - self.window_s
        acc, span = 0.0, 0.0
        for (ta, wa), (tb, wb) in zip(pts[:-1], pts[1:], strict=True):
            lo, hi = max(ta, t0), min(tb, t)
            if hi <= lo:
                continue
            slope = (wb - wa) / (tb - ta)
            acc += (wa + slope * (0.5 * (lo + hi) - ta)) * (hi - lo)   # trapezoid, linear piece
            span += hi - lo
        return acc / span if span > 0 else pts[-1][1]


__all__ = ["RATE_SHARE", "TAIL_SAMPLES", "SyncPlanner"]
