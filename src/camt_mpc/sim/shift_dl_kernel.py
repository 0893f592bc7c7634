"""Compiled stepping of the shift plant with the driveline of issue 21 (docs/shift.md, sec. 8.1).

The joint state is ``[plant (6), xhat (3), T_d, theta_w, theta_m, theta_o]``: the shift plant
of :mod:`camt_mpc.model.gearbox`, the observer (28), the delivered motor torque (the lag state
of docs/driveline.md section 2) and the angles of the wheel, the motor and the output node (rad,
for the counting sensors of docs/driveline.md section 3). The element equations are the ones of
:mod:`camt_mpc.model.driveline` (:func:`~camt_mpc.model.driveline.lash_torque`,
:func:`~camt_mpc.model.driveline.motor_torque_rate`,
:func:`~camt_mpc.model.driveline.envelope_limit`), called here, not copied.

:func:`advance_dl` is :func:`camt_mpc.sim.shift_kernel.advance` with the lash contact as one
more event function of the same locator: the step fraction is bisected (30 halvings) to the
*earliest* sign change of ``x_s - s_c`` (disengage / engage) or of the lash region of the twist
(contact / separation), the event map is applied, and the rest of the step is integrated in the
new mode (up to :data:`MAX_EVENTS` events per step). With every element off the arithmetic is
the one of :mod:`camt_mpc.sim.shift_kernel` (bit-identical, tested).

Driveline vector ``D``: ``[a (half lash, rad), tau_m (s), R (N m/s), T_peak (N m), P_peak (W),
held_y (0/1), y_held (rad/s), lash mode (-1/0/+1), events recorded]``.
"""

from __future__ import annotations

import numpy as np

from camt_mpc.control.observer import observer_rhs
from camt_mpc.jit import jit
from camt_mpc.model.driveline import envelope_limit, lash_region, lash_torque, motor_torque_rate
from camt_mpc.model.gearbox import (
    CF,
    CM,
    EV_DISENGAGE,
    EV_ENGAGE,
    EV_NONE,
    IO,
    JG,
    JN,
    JV,
    KF,
    NS,
    SC,
    SE,
    _sleeve_acc,  # the sleeve servo of the shift plant (one definition)
    gearbox_rhs,
    impact_kernel,
)
from camt_mpc.sim.shift_kernel import record_point

NX = NS + 3 + 4
"""Joint states of the driveline shift kernel."""
ID, ITW, ITM, ITO = NS + 3, NS + 4, NS + 5, NS + 6
"""Indices of the delivered torque and of the wheel, motor and output-node angles."""
DA, DTAU, DR, DTP, DPP, DHELD, DY, DLM, DNEV = range(9)
"""Indices of the driveline vector ``D``."""
MAX_EVENTS = 8
"""Events located per integration step at most (the rest of the step is then integrated)."""
_BISECT = 30


@jit
def motor_torque(s, T_c, D):
    """Torque (N m) the motor delivers to the plant: the lag state (or the command without a
    lag) clipped to the envelope at the motor speed ``s[0]``."""
    lim = envelope_limit(s[0], D[DTP], D[DPP])
    T = s[ID] if D[DTAU] > 0.0 else T_c
    return min(max(T, -lim), lim)


@jit
def twist_rate(s, mode, P, ratios):
    """``dphi/dt`` (rad/s): ``omega_m / i - omega_w`` in gear, ``omega_o - omega_w`` in neutral."""
    if mode > 0:
        return s[0] / (ratios[mode - 1] * P[IO]) - s[1]
    return s[3] - s[1]


@jit
def dl_shaft_torque(s, mode, P, ratios, D):
    """Drive-shaft torque (N m): the lash model in the frozen contact mode ``D[DLM]`` (the linear
    shaft of :func:`camt_mpc.model.gearbox.shaft_torque` without a lash)."""
    rate = twist_rate(s, mode, P, ratios)
    if D[DA] > 0.0:
        return lash_torque(s[2], rate, P[KF], P[CF], D[DA], int(D[DLM]))
    return P[CF] * rate + P[KF] * s[2]


@jit
def _plant_lash(s, mode, T_m, x_ref, ka, wl, P, ratios, D, out):
    """Right-hand side of the six plant states with the lash (docs/shift.md section 2 with
    ``T_f`` of docs/driveline.md section 1)."""
    rate = twist_rate(s, mode, P, ratios)
    T_f = lash_torque(s[2], rate, P[KF], P[CF], D[DA], int(D[DLM]))
    T_road = ka * s[1] * abs(s[1]) + wl
    out[1] = (T_f - T_road) / P[JV]
    out[2] = rate
    if mode > 0:
        i = ratios[mode - 1] * P[IO]
        out[0] = (T_m - T_f / i - P[CM] * s[0]) / (P[JN] + P[JG] / (i * i))
        out[3] = out[0] / i
    else:
        out[0] = (T_m - P[CM] * s[0]) / P[JN]
        out[3] = -T_f / P[JG]
    out[4] = s[5]
    out[5] = _sleeve_acc(s[4], s[5], x_ref, mode > 0 and s[4] > P[SC], T_f, P)


@jit
def _rhs(s, mode, T_c, x_ref, ka, wl, P, ratios, D, obs_on, u, wref, ok, lo, hi, A0, Ath, B,
         C, L, y, out):
    T_m = motor_torque(s, T_c, D)
    if D[DA] > 0.0:
        _plant_lash(s, mode, T_m, x_ref, ka, wl, P, ratios, D, out)
    else:
        gearbox_rhs(s, mode, T_m, x_ref, ka, wl, P, ratios, out)
    if obs_on:
        y[0] = (D[DY] if D[DHELD] > 0.0 else s[1]) - wref
        observer_rhs(s[NS:NS + 3], u, y, wref, ok, lo, hi, A0, Ath, B, C, L, out[NS:NS + 3])
    else:
        for j in range(NS, NS + 3):
            out[j] = 0.0
    if D[DTAU] > 0.0:
        out[ID] = motor_torque_rate(s[ID], T_c, s[0], D[DTAU], D[DR], D[DTP], D[DPP])
    else:
        out[ID] = 0.0
    out[ITW] = s[1]
    out[ITM] = s[0]
    out[ITO] = s[3]


@jit
def _rk4(s, h, mode, T_c, x_ref, ka, wl, P, ratios, D, obs_on, u, wref, ok, lo, hi, A0, Ath, B,
         C, L, out):
    """One RK4 step of length ``h`` from ``s`` into ``out`` (end stops projected)."""
    n = s.shape[0]
    k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    tmp = np.empty(n)
    y = np.empty(1)
    _rhs(s, mode, T_c, x_ref, ka, wl, P, ratios, D, obs_on, u, wref, ok, lo, hi, A0, Ath, B, C,
         L, y, k1)
    for j in range(n):
        tmp[j] = s[j] + 0.5 * h * k1[j]
    _rhs(tmp, mode, T_c, x_ref, ka, wl, P, ratios, D, obs_on, u, wref, ok, lo, hi, A0, Ath, B,
         C, L, y, k2)
    for j in range(n):
        tmp[j] = s[j] + 0.5 * h * k2[j]
    _rhs(tmp, mode, T_c, x_ref, ka, wl, P, ratios, D, obs_on, u, wref, ok, lo, hi, A0, Ath, B,
         C, L, y, k3)
    for j in range(n):
        tmp[j] = s[j] + h * k3[j]
    _rhs(tmp, mode, T_c, x_ref, ka, wl, P, ratios, D, obs_on, u, wref, ok, lo, hi, A0, Ath, B,
         C, L, y, k4)
    for j in range(n):
        out[j] = s[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    if out[4] > P[SE]:
        out[4] = P[SE]
        out[5] = min(out[5], 0.0)
    elif out[4] < -P[SC]:
        out[4] = -P[SC]
        out[5] = max(out[5], 0.0)


@jit
def _hit(x, falling, rising, P, D):
    """Whether an event has happened at state ``x`` (gear crossing or a new lash region)."""
    g = x[4] - P[SC]
    if (falling and g <= 0.0) or (rising and g >= 0.0):
        return True
    return D[DA] > 0.0 and lash_region(x[2], D[DA]) != int(D[DLM])


@jit
def _gear_event(out, mode, sel, P, ratios, ev):
    """Apply the disengage / engage map to ``out`` (as :func:`shift_kernel.advance`)."""
    if mode > 0:
        out[3] = out[0] / (ratios[mode - 1] * P[IO])
        ev[0] = EV_DISENGAGE
        ev[2] = 0.0
        return 0
    i = ratios[sel - 1] * P[IO]
    ev[0] = EV_ENGAGE
    ev[2] = out[0] / ratios[sel - 1] - P[IO] * out[3]
    wm, wo, imp, dE = impact_kernel(P[JN], P[JG], i, out[0], out[3])
    out[0] = wm
    out[3] = wo
    ev[3] = imp
    ev[4] = dE
    return sel


@jit
def advance_dl(s, t0, dt, mode, sel, T_c, x_ref, ka, wl, P, ratios, D, obs_on, u, wref, ok, lo,
               hi, A0, Ath, B, C, L, ev, lev):
    """Advance the joint state ``s`` by ``dt`` from ``t0`` (s), locating gear and lash events.

    ``ev`` (5) as in :func:`camt_mpc.sim.shift_kernel.advance` (the gear event, at most one per
    step); every lash event appends ``[t (s), new region, dphi/dt (rad/s), engaged gear]`` to
    ``lev`` (row ``D[DNEV]``, counted there; events beyond its rows are counted, not stored).
    Returns the mode after the step.
    """
    n = s.shape[0]
    out = np.empty(n)
    cur = s.copy()
    for j in range(5):
        ev[j] = 0.0
    ev[0] = EV_NONE
    ev[1] = 1.0
    rem = dt
    done = 0.0            # fraction of dt integrated
    gear_done = False
    for it in range(MAX_EVENTS + 1):
        obs = obs_on and mode > 0
        _rk4(cur, rem, mode, T_c, x_ref, ka, wl, P, ratios, D, obs, u, wref, ok, lo, hi, A0,
             Ath, B, C, L, out)
        g0, g1 = cur[4] - P[SC], out[4] - P[SC]
        falling = not gear_done and mode > 0 and g0 > 0.0 and g1 <= 0.0
        rising = not gear_done and mode == 0 and sel > 0 and g0 < 0.0 and g1 >= 0.0
        if it == MAX_EVENTS or not _hit(out, falling, rising, P, D):
            for j in range(n):
                cur[j] = out[j]
            break
        a, b = 0.0, 1.0
        for _ in range(_BISECT):   # bisect the fraction of the rest to the earliest event
            c = 0.5 * (a + b)
            _rk4(cur, c * rem, mode, T_c, x_ref, ka, wl, P, ratios, D, obs, u, wref, ok, lo, hi,
                 A0, Ath, B, C, L, out)
            if _hit(out, falling, rising, P, D):
                b = c
            else:
                a = c
        _rk4(cur, b * rem, mode, T_c, x_ref, ka, wl, P, ratios, D, obs, u, wref, ok, lo, hi, A0,
             Ath, B, C, L, out)
        g = out[4] - P[SC]
        t_ev = t0 + done * dt + b * rem
        if (falling and g <= 0.0) or (rising and g >= 0.0):
            ev[1] = done + b * (1.0 - done)
            mode = _gear_event(out, mode, sel, P, ratios, ev)
            gear_done = True
        if D[DA] > 0.0:
            r = lash_region(out[2], D[DA])
            if r != int(D[DLM]):
                k = int(D[DNEV])
                if k < lev.shape[0]:
                    lev[k, 0] = t_ev
                    lev[k, 1] = r
                    lev[k, 2] = twist_rate(out, mode, P, ratios)
                    lev[k, 3] = mode
                D[DNEV] = k + 1
                D[DLM] = r
        for j in range(n):
            cur[j] = out[j]
        rem = (1.0 - b) * rem
        done = done + b * (1.0 - done)
        if rem <= 0.0:
            break
    for j in range(n):
        s[j] = cur[j]
    return mode


@jit
def record_point_dl(rec, rx, n, s, mode, tgt, P, ratios, ka, wl, r_w, D, T_c):
    """:func:`camt_mpc.sim.shift_kernel.record_point` with the lash torque, plus the rows of
    ``rx``: delivered torque (N m), lash mode, angles of wheel, motor, output node (rad)."""
    record_point(rec, n, s, mode, tgt, P, ratios, ka, wl, r_w)
    if D[DA] > 0.0:
        T_f = dl_shaft_torque(s, mode, P, ratios, D)
        rec[6, n] = T_f
        rec[8, n] = r_w * (T_f - rec[7, n]) / P[JV]
    rx[0, n] = motor_torque(s, T_c, D)
    rx[1, n] = D[DLM]
    rx[2, n] = s[ITW]
    rx[3, n] = s[ITM]
    rx[4, n] = s[ITO]


@jit
def run_batch_dl(n_a, n_b, dt, s, mode, sel, tgt, T_c, x_ref, road, P, ratios, D, obs_on, u,
                 wref, ok, lo, hi, A0, Ath, B, C, L, r_w, rec, rx, ev, lev):
    """:func:`camt_mpc.sim.shift_kernel.run_batch` of the driveline kernel (lash events do not
    stop the batch; a gear event does)."""
    for n in range(n_a, n_b):
        record_point_dl(rec, rx, n, s, mode, tgt, P, ratios, road[2, n], road[3, n], r_w, D,
                        T_c)
        mode = advance_dl(s, n * dt, dt, mode, sel, T_c, x_ref, road[0, n], road[1, n], P,
                          ratios, D, obs_on and mode > 0, u, wref, ok, lo, hi, A0, Ath, B, C, L,
                          ev, lev)
        if ev[0] != EV_NONE:
            return n + 1, mode
    return n_b, mode


__all__ = ["MAX_EVENTS", "NX", "advance_dl", "dl_shaft_torque", "motor_torque",
           "record_point_dl", "run_batch_dl", "twist_rate"]
