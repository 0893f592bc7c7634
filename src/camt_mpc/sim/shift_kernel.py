"""Compiled stepping of the shift plant with the observer (28) alongside, and event location.

:func:`advance` integrates one step of ``dt`` of the joint state ``[plant (6), xhat (3)]`` with
RK4 (inputs held), evaluates the event function ``x_s - s_c`` and, on a sign change, bisects the
step fraction (30 halvings), applies the event map (disengage: continuous; engage: the plastic
impact of :func:`camt_mpc.model.gearbox.engagement_impact`) and integrates the rest of the step
in the new mode (docs/shift.md, section 3). The observer is integrated only while a gear is
engaged (its model is the in-gear error model (7)).
"""

from __future__ import annotations

import numpy as np

from camt_mpc.control.observer import observer_rhs
from camt_mpc.jit import jit
from camt_mpc.model.gearbox import (
    EV_DISENGAGE,
    EV_ENGAGE,
    EV_NONE,
    IO,
    NS,
    SC,
    SE,
    gearbox_rhs,
    impact_kernel,
)

_BISECT = 30
"""Halvings of the step fraction when an event is located (``dt / 2^30``)."""
_JN, _JG = 0, 1
_IO, _SC, _SE = IO, SC, SE
_impact = impact_kernel


@jit
def _joint_rhs(s, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath,
               B, C, L, y, out):
    gearbox_rhs(s, mode, T_m, x_ref, ka, wl, P, ratios, out)
    n = s.shape[0]
    if obs_on:
        y[0] = s[1] - wref
        observer_rhs(s[NS:], u, y, wref, ok, lo, hi, A0, Ath, B, C, L, out[NS:])
    else:
        for j in range(NS, n):
            out[j] = 0.0


@jit
def _rk4(s, h, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath, B,
         C, L, out):
    """One RK4 step of length ``h`` from ``s`` into ``out`` (end stops projected)."""
    n = s.shape[0]
    k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    tmp = np.empty(n)
    y = np.empty(1)
    _joint_rhs(s, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath, B,
               C, L, y, k1)
    for j in range(n):
        tmp[j] = s[j] + 0.5 * h * k1[j]
    _joint_rhs(tmp, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath,
               B, C, L, y, k2)
    for j in range(n):
        tmp[j] = s[j] + 0.5 * h * k2[j]
    _joint_rhs(tmp, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath,
               B, C, L, y, k3)
    for j in range(n):
        tmp[j] = s[j] + h * k3[j]
    _joint_rhs(tmp, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath,
               B, C, L, y, k4)
    for j in range(n):
        out[j] = s[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    if out[4] > P[_SE]:
        out[4] = P[_SE]
        out[5] = min(out[5], 0.0)
    elif out[4] < -P[_SC]:    # the opposite gear's teeth: a stop (no engagement there)
        out[4] = -P[_SC]
        out[5] = max(out[5], 0.0)


@jit
def _event_sign(s, mode, P):
    """Event function: ``x_s - s_c`` (positive while the teeth overlap)."""
    return s[4] - P[_SC]


@jit
def advance(s, dt, mode, sel, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0,
            Ath, B, C, L, ev):
    """Advance the joint state ``s`` (plant + observer) by ``dt``, locating one event.

    ``mode`` is the engaged gear, ``sel`` the gear the sleeve works on. Returns the mode after
    the step. ``ev`` (5) receives ``[code, fraction of dt, speed difference at the sleeve
    (rad/s), impulse P (N m s), dissipated energy (J)]`` (code :data:`EV_NONE` without event).
    """
    n = s.shape[0]
    out = np.empty(n)
    ev[0] = EV_NONE
    ev[1] = 1.0
    ev[2] = 0.0
    ev[3] = 0.0
    ev[4] = 0.0
    _rk4(s, dt, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath, B, C,
         L, out)
    g0 = _event_sign(s, mode, P)
    g1 = _event_sign(out, mode, P)
    falling = mode > 0 and g0 > 0.0 and g1 <= 0.0
    rising = mode == 0 and sel > 0 and g0 < 0.0 and g1 >= 0.0
    if not (falling or rising):
        for j in range(n):
            s[j] = out[j]
        return mode
    a, b = 0.0, 1.0
    for _ in range(_BISECT):   # bisect the step fraction to the sign change
        c = 0.5 * (a + b)
        _rk4(s, c * dt, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0,
             Ath, B, C, L, out)
        gc = _event_sign(out, mode, P)
        if (falling and gc > 0.0) or (rising and gc < 0.0):
            a = c
        else:
            b = c
    _rk4(s, b * dt, mode, T_m, x_ref, ka, wl, P, ratios, obs_on, u, wref, ok, lo, hi, A0, Ath,
         B, C, L, out)
    ev[1] = b
    if falling:
        i = ratios[mode - 1] * P[_IO]
        out[3] = out[0] / i
        ev[0] = EV_DISENGAGE
        ev[2] = 0.0
        new_mode = 0
    else:
        i = ratios[sel - 1] * P[_IO]
        ev[0] = EV_ENGAGE
        ev[2] = out[0] / ratios[sel - 1] - P[_IO] * out[3]
        wm, wo, imp, dE = _impact(P[_JN], P[_JG], i, out[0], out[3])
        out[0] = wm
        out[3] = wo
        ev[3] = imp
        ev[4] = dE
        new_mode = sel
    rest = (1.0 - b) * dt
    obs2 = obs_on and new_mode > 0
    if rest > 0.0:
        _rk4(out, rest, new_mode, T_m, x_ref, ka, wl, P, ratios, obs2, u, wref, ok, lo, hi, A0,
             Ath, B, C, L, s)
    else:
        for j in range(n):
            s[j] = out[j]
    return new_mode



PLANT_FIELDS = ("omega_m", "omega_w", "phi", "omega_o", "x_s", "v_s", "T_f", "T_road", "accel",
                "omega_sync", "d_omega", "xhat1", "xhat2", "xhat3")
"""Rows of the record array :func:`record_point` writes (the plant-derived fields)."""


@jit
def record_point(rec, n, s, mode, tgt, P, ratios, ka, wl, r_w):
    """Write the :data:`PLANT_FIELDS` of state ``s`` at grid point ``n`` into ``rec``."""
    for j in range(6):
        rec[j, n] = s[j]
    if mode > 0:
        rate = s[0] / (ratios[mode - 1] * P[_IO]) - s[1]
    else:
        rate = s[3] - s[1]
    T_f = P[4] * rate + P[5] * s[2]
    T_road = ka * s[1] * abs(s[1]) + wl
    rec[6, n] = T_f
    rec[7, n] = T_road
    rec[8, n] = r_w * (T_f - T_road) / P[2]
    rec[9, n] = ratios[tgt - 1] * P[_IO] * s[3]
    rec[10, n] = s[0] / ratios[tgt - 1] - P[_IO] * s[3]
    rec[11, n] = s[6]
    rec[12, n] = s[7]
    rec[13, n] = s[8]


@jit
def run_batch(n_a, n_b, dt, s, mode, sel, tgt, T_m, x_ref, road, P, ratios, obs_on, u, wref, ok,
              lo, hi, A0, Ath, B, C, L, r_w, rec, ev):
    """Record and advance the steps ``n_a .. n_b - 1`` with every input held; stops after the
    first step with an event. ``road`` holds ``k_a, w_load`` at mid-step and at the grid point
    (4 rows). Returns ``(next step, mode)``."""
    for n in range(n_a, n_b):
        record_point(rec, n, s, mode, tgt, P, ratios, road[2, n], road[3, n], r_w)
        mode = advance(s, dt, mode, sel, T_m, x_ref, road[0, n], road[1, n], P, ratios,
                       obs_on and mode > 0, u, wref, ok, lo, hi, A0, Ath, B, C, L, ev)
        if ev[0] != EV_NONE:
            return n + 1, mode
    return n_b, mode


__all__ = ["PLANT_FIELDS", "advance", "record_point", "run_batch"]
