"""Compiled RK4 with contact events for the driveline plant (docs/driveline.md sections 1-2).

Joint state ``s = [omega_m, omega_w, phi, theta_w, T_d, xhat...]``: the plant (2) with the
wheel angle (for the encoder) and the delivered motor torque (the lag state), then the
observer's estimate. Each RK4 step is integrated with the contact mode of the lash frozen; a
change of region at the step's end is located by regula falsi (Illinois) on ``phi - (+-a)``
inside the step, the state advanced to the event, the mode switched and the rest of the step
integrated. With every element off the stage evaluates exactly the operations of
:func:`camt_mpc.sim.engine._stage` (bit-identical trajectories).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from camt_mpc.control.observer import observer_rhs
from camt_mpc.jit import jit
from camt_mpc.model.driveline import (
    encoder_speed,
    envelope_limit,
    lash_region,
    lash_torque,
    motor_torque_rate,
)
from camt_mpc.model.plant import plant_rhs
from camt_mpc.sim.engine import (
    _CONT,
    _DT,
    _HI,
    _KNOM,
    _LO,
    _NPAR,
    _PC,
    _TM,
    _UMAX,
    _Z0,
    RECORD_FIELDS,
    _record_point,
)

_NREC = len(RECORD_FIELDS)

NP = 5
"""Plant states in the joint state (``omega_m, omega_w, phi, theta_w, T_d``)."""

# extra entries of the parameter vector after the ideal loop's ``_NPAR``; the sensor's counts
# per revolution (0: no reading in the kernel), window (grid steps) and controller period (steps)
_A, _LASH, _TAU, _RATE, _TPK, _PPK, _LAG, _ENV, _PPR, _NW, _PER = range(_NPAR, _NPAR + 11)
NPAR = _NPAR + 11

ACC_READING = 3
"""Entry of the counters ``acc`` into which :func:`run_span` writes the sensor's reading at
its last grid point when that point is a controller sample (and ``par[_PPR] > 0``)."""

MAX_EVENTS_PER_STEP = 8
"""Events located in one RK4 step before the rest of the step is accepted as it is (counted)."""

EVENT_TOL_RAD = 1e-12
"""Regula-falsi tolerance on the switching function ``phi -+ a`` (rad)."""

_Work = namedtuple("_Work", ["k1", "k2", "k3", "k4", "tmp", "u", "y"])
"""Buffers of one RK4 step (numba accepts a namedtuple of arrays)."""

EVENT_FIELDS = ("t", "kind", "dphi", "phi")
"""Columns of the event log: time (s); kind +1 / -1 contact on the drive / coast side, +2 / -2
separation from that side; twist rate at the event (rad/s, the impact velocity at a contact);
twist (rad)."""


@jit
def _stage(s, u_obs, u_pl, par, K, ka, wl, y_noise, y_abs, mode, A0, Ath, B, C, L, out, u, y,
           zref):
    """Derivative of the joint state at one RK4 stage (into ``out``)."""
    m = u.shape[0]
    if math.isnan(y_abs):
        ym = s[1] - zref[1] + y_noise
    else:
        ym = y_abs - zref[1]
    if par[_CONT] != 0.0:
        for r in range(m):
            acc = K[r, 0] * (s[0] - zref[0]) + K[r, 1] * ym + K[r, 2] * (s[2] - zref[2])
            u[r] = min(max(acc, -par[_UMAX]), par[_UMAX])
        T_c = par[_TM] + u[0]
    else:
        for r in range(m):
            u[r] = u_obs[r]
        T_c = par[_TM] + u_pl[0]
    if par[_LAG] != 0.0:
        lim = envelope_limit(s[0], par[_TPK], par[_PPK])
        T_used = min(max(s[4], -lim), lim)
        out[4] = motor_torque_rate(s[4], T_c, s[0], par[_TAU], par[_RATE], par[_TPK],
                                   par[_PPK])
    else:
        T_used = T_c
        if par[_ENV] != 0.0:
            lim = envelope_limit(s[0], par[_TPK], par[_PPK])
            T_used = min(max(T_c, -lim), lim)
        out[4] = 0.0
    if par[_LASH] != 0.0:
        i = par[_PC]
        dphi = s[0] / i - s[1]
        T_f = lash_torque(s[2], dphi, par[_PC + 5], par[_PC + 4], par[_A], mode)
        T_road = ka * s[1] * abs(s[1]) + wl
        out[0] = (T_used - T_f / i - par[_PC + 3] * s[0]) / par[_PC + 1]
        out[1] = (T_f - T_road) / par[_PC + 2]
        out[2] = dphi
    else:
        d0, d1, d2 = plant_rhs(s[0], s[1], s[2], T_used, par[_PC], par[_PC + 1],
                               par[_PC + 2], par[_PC + 3], par[_PC + 4], par[_PC + 5], ka, wl)
        out[0] = d0
        out[1] = d1
        out[2] = d2
    out[3] = s[1]
    y[0] = ym
    observer_rhs(s[NP:], u, y, zref[1], par[_KNOM], par[_LO], par[_HI], A0, Ath, B, C, L,
                 out[NP:])


@jit
def _rk4(s, h, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, zref, w,
         res):
    """One RK4 step of length ``h`` from ``s`` in contact mode ``mode`` into ``res``; ``w`` is a
    :class:`_Work` of buffers."""
    ns = s.shape[0]
    k1, k2, k3, k4, tmp, u, y = w.k1, w.k2, w.k3, w.k4, w.tmp, w.u, w.y
    hh = 0.5 * h
    _stage(s, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k1, u, y, zref)
    for j in range(ns):
        tmp[j] = s[j] + hh * k1[j]
    _stage(tmp, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k2, u, y, zref)
    for j in range(ns):
        tmp[j] = s[j] + hh * k2[j]
    _stage(tmp, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k3, u, y, zref)
    for j in range(ns):
        tmp[j] = s[j] + h * k3[j]
    _stage(tmp, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k4, u, y, zref)
    for j in range(ns):
        res[j] = s[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@jit
def _locate(s, h, bnd, f0, f1, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L,
            zref, w, res):
    """Regula falsi (Illinois) for the time ``theta`` in (0, h] at which ``phi = bnd``; ``res``
    holds the state there. Returns ``theta``."""
    lo, hi, flo, fhi = 0.0, h, f0, f1
    side = 0
    th = h
    for _ in range(60):
        th = (lo * fhi - hi * flo) / (fhi - flo)
        if not lo < th < hi:
            th = 0.5 * (lo + hi)
        _rk4(s, th, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, zref, w,
             res)
        fc = res[2] - bnd
        if abs(fc) < EVENT_TOL_RAD or hi - lo < 1e-15 * h:
            break
        if fc * fhi > 0.0:
            hi, fhi = th, fc
            if side == -1:
                flo *= 0.5
            side = -1
        else:
            lo, flo = th, fc
            if side == 1:
                fhi *= 0.5
            side = 1
    return th


@jit
def _event_step(s, t0, dt, u_obs, u_pl, par, K, ka, wl, yn, y_abs, st, A0, Ath, B, C, L, zref,
                w, res, events, acc):
    """Advance ``s`` by one grid step ``dt`` from ``t0``, locating lash events.

    ``st[0]`` is the contact mode (kept between steps); ``events`` the log (rows as
    :data:`EVENT_FIELDS`) and ``acc`` the counters ``[n_events, time in the gap (s), capped
    steps]``.
    """
    ns = s.shape[0]
    a = par[_A]
    lash = par[_LASH] != 0.0
    rem = dt
    tloc = 0.0
    for _ in range(MAX_EVENTS_PER_STEP + 1):
        mode = int(st[0])
        _rk4(s, rem, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, zref, w,
             res)
        if not lash:
            for j in range(ns):
                s[j] = res[j]
            return
        r_new = lash_region(res[2], a)
        if r_new == mode:
            break
        if mode == 0:
            bnd = a if r_new > 0 else -a
        elif mode > 0:
            bnd = a
        else:
            bnd = -a
        f0, f1 = s[2] - bnd, res[2] - bnd
        if f0 * f1 > 0.0:     # started on the boundary: the switch happens at once
            th = 0.0
            for j in range(ns):
                res[j] = s[j]
        else:
            th = _locate(s, rem, bnd, f0, f1, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode,
                         A0, Ath, B, C, L, zref, w, res)
        if mode == 0:
            acc[1] += th
        for j in range(ns):
            s[j] = res[j]
        new_mode = (1 if bnd > 0 else -1) if mode == 0 else 0
        k = int(acc[0])
        if k < events.shape[0]:
            events[k, 0] = t0 + tloc + th
            events[k, 1] = new_mode if mode == 0 else 2 * mode
            events[k, 2] = s[0] / par[_PC] - s[1]
            events[k, 3] = s[2]
        acc[0] += 1.0
        st[0] = new_mode
        tloc += th
        rem -= th
        if rem <= 0.0:
            return
    else:
        acc[2] += 1.0    # too many events in one step: integrate the rest in the mode of s
        mode = lash_region(s[2], a)
        _rk4(s, rem, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, zref, w,
             res)
        st[0] = lash_region(res[2], a)
    if int(st[0]) == 0:
        acc[1] += rem
    for j in range(ns):
        s[j] = res[j]




EXTRA_FIELDS = ("theta_w", "T_delivered", "T_f", "u_applied", "y_meas", "lash_mode")
"""Rows recorded after :data:`camt_mpc.sim.engine.RECORD_FIELDS`: wheel angle (rad), motor
torque acting on the plant (N m; the ``T_m`` row holds it too), shaft torque (N m), input at the
inverter ``u`` (N m, after the link), measured wheel speed the observer sees (rad/s, absolute),
contact mode of the lash (-1, 0, +1)."""


@jit
def _record_extra(rec, n, s, u0, u_pl0, y_abs, yn, mode, par, zref, ka, wl, sv):
    """Write grid point ``n``: the ideal loop's rows, then :data:`EXTRA_FIELDS`."""
    sv[0], sv[1], sv[2] = s[0], s[1], s[2]
    sv[3], sv[4], sv[5] = s[NP], s[NP + 1], s[NP + 2]
    _record_point(rec, n, sv, u0, par, zref, ka, wl)
    if par[_CONT] != 0.0:
        T_c = par[_TM] + u0
    else:
        T_c = par[_TM] + u_pl0
    lim = envelope_limit(s[0], par[_TPK], par[_PPK])
    if par[_LAG] != 0.0:
        T_used = min(max(s[4], -lim), lim)
    elif par[_ENV] != 0.0:
        T_used = min(max(T_c, -lim), lim)
    else:
        T_used = T_c
    i = par[_PC]
    dphi = s[0] / i - s[1]
    if par[_LASH] != 0.0:
        T_f = lash_torque(s[2], dphi, par[_PC + 5], par[_PC + 4], par[_A], mode)
    else:
        T_f = par[_PC + 4] * dphi + par[_PC + 5] * s[2]
    nf = _NREC
    rec[14, n] = T_used
    rec[nf, n] = s[3]
    rec[nf + 1, n] = T_used
    rec[nf + 2, n] = T_f
    rec[nf + 3, n] = T_c - par[_TM]
    rec[nf + 4, n] = s[1] + yn if math.isnan(y_abs) else y_abs
    rec[nf + 5, n] = mode


@jit
def work_size(ns, m):
    """Length of the work buffer of :func:`run_span` for a joint state of ``ns`` and ``m``
    inputs."""
    return 6 * ns + 6 + m + 1


@jit
def run_segment(n_a, n_b, record_end, s, u_obs, u_pls, y_abss, par, K, road, noise, st, A0,
                Ath, B, C, L, rec, events, acc):
    """Record and integrate the grid steps ``n_a .. n_b - 1`` with the commanded input
    ``u_obs`` (observer) held, the inverter's input ``u_pls[j]`` (plant) and the observer's
    measurement ``y_abss[j]`` (rad/s absolute; NaN: the true wheel speed plus
    ``noise[n - n_a]``) on step ``n = n_a + j`` (the last row for the rest); with
    ``record_end`` also record grid point ``n_b``. Arguments as
    :func:`camt_mpc.sim.engine.run_interval`, plus the contact mode ``st`` (1,), the event log
    ``events`` (rows :data:`EVENT_FIELDS`) and the counters ``acc`` (3,). (The per-array form
    of :func:`run_span`, which the loop uses.)"""
    m = u_obs.shape[0]
    ly, lu = y_abss.shape[0], u_pls.shape[0]
    held = np.zeros((2, n_b + 1), dtype=np.int64)
    for n in range(n_a, n_b + 1):
        held[0, n] = min(n - n_a, ly - 1)
        held[1, n] = min(n - n_a, lu - 1)
    vals = np.zeros((max(ly, lu), 1 + m))
    vals[:ly, 0] = y_abss
    vals[:lu, 1:] = u_pls
    run_span(n_a, n_b, record_end, s, u_obs, held, vals, par, K, road, noise, st, A0, Ath, B,
             C, L, rec, events, acc, np.empty(work_size(s.shape[0], m)))


@jit
def run_span(n_a, n_b, record_end, s, u_obs, held, vals, par, K, road, noise, st, A0, Ath, B,
             C, L, rec, events, acc, work):
    """Record and integrate the grid steps ``n_a .. n_b - 1`` (one call per controller
    sample), the link's hold resolved here.

    ``held[0, n]`` / ``held[1, n]`` is the row of ``vals`` whose measurement (column 0, rad/s
    absolute; NaN: the true wheel speed plus ``noise[n - n_a]``) / command (columns 1:, N m,
    the inverter's input) is in force at grid point ``n``; -1 (no frame yet) is the last row.
    ``u_obs`` is the commanded input the observer uses; with ``record_end`` also record grid
    point ``n_b``. ``work`` is a buffer of :func:`work_size` (no allocation per call). Other
    arguments as :func:`camt_mpc.sim.engine.run_interval`, plus the contact mode ``st`` (1,),
    the event log ``events`` (rows :data:`EVENT_FIELDS`) and the counters ``acc`` (3,).
    """
    ns = s.shape[0]
    mu = u_obs.shape[0]
    w = _Work(work[0:ns], work[ns:2 * ns], work[2 * ns:3 * ns], work[3 * ns:4 * ns],
              work[4 * ns:5 * ns], work[6 * ns + 6:6 * ns + 6 + mu],
              work[6 * ns + 6 + mu:6 * ns + 7 + mu])
    res = work[5 * ns:6 * ns]
    sv = work[6 * ns:6 * ns + 6]
    last = vals.shape[0] - 1
    zref = par[_Z0:_Z0 + 3].copy()
    dt = par[_DT]
    h = 0.5 * dt
    cont = par[_CONT] != 0.0
    lash = par[_LASH] != 0.0
    a = par[_A]
    for n in range(n_a, n_b + 1):
        if n == n_b and not record_end:
            break
        yn = noise[n - n_a] if n - n_a < noise.shape[0] else 0.0
        km, kc = held[0, n], held[1, n]
        y_abs = vals[km if km >= 0 else last, 0]
        u_pl = vals[kc if kc >= 0 else last, 1:]
        if cont:
            ym = s[1] - zref[1] + yn if math.isnan(y_abs) else y_abs - zref[1]
            acc_u = K[0, 0] * (s[0] - zref[0]) + K[0, 1] * ym + K[0, 2] * (s[2] - zref[2])
            u0 = min(max(acc_u, -par[_UMAX]), par[_UMAX])
        else:
            u0 = u_obs[0]
        _record_extra(rec, n, s, u0, u_pl[0], y_abs, yn, int(st[0]), par, zref, road[2, n],
                      road[3, n], sv)
        if n == n_b:
            break
        # the whole step in the mode in force (the ideal loop's sequence of operations without
        # lash); with lash, a change of region at its end hands the step to the event search
        ka, wl = road[0, n], road[1, n]
        mode = int(st[0])
        k1, k2, k3, k4, tmp, u, y = w.k1, w.k2, w.k3, w.k4, w.tmp, w.u, w.y
        _stage(s, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k1, u, y,
               zref)
        for j in range(ns):
            tmp[j] = s[j] + h * k1[j]
        _stage(tmp, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k2, u, y,
               zref)
        for j in range(ns):
            tmp[j] = s[j] + h * k2[j]
        _stage(tmp, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k3, u, y,
               zref)
        for j in range(ns):
            tmp[j] = s[j] + dt * k3[j]
        _stage(tmp, u_obs, u_pl, par, K, ka, wl, yn, y_abs, mode, A0, Ath, B, C, L, k4, u, y,
               zref)
        if lash:
            for j in range(ns):
                res[j] = s[j] + (dt / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if lash_region(res[2], a) == mode:
                if mode == 0:
                    acc[1] += dt
                for j in range(ns):
                    s[j] = res[j]
            else:
                _event_step(s, n * dt, dt, u_obs, u_pl, par, K, ka, wl, yn, y_abs, st, A0,
                            Ath, B, C, L, zref, w, res, events, acc)
            continue
        for j in range(ns):
            s[j] = s[j] + (dt / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    _sensor_reading(n_a, n_b, s, par, rec, acc)


@jit
def _sensor_reading(n_a, n_b, s, par, rec, acc):
    """The encoder's count difference over its window ending at grid point ``n_b``, as a
    speed (rad/s, without noise: docs/driveline.md section 3), into ``acc[ACC_READING]``, when
    ``n_b > n_a`` is a controller sample and the sensor is on (``par[_PPR] > 0``); the wheel
    angle at the window's start is the recorded one."""
    per = int(par[_PER])
    if par[_PPR] <= 0.0 or per <= 0 or n_b <= n_a or n_b % per != 0:
        return
    n_w = int(par[_NW])
    back = n_w if n_b >= n_w else n_b
    acc[ACC_READING] = encoder_speed(s[3], rec[_NREC, n_b - back], par[_PPR], back * par[_DT])


__all__ = ["ACC_READING", "EVENT_FIELDS", "EXTRA_FIELDS", "MAX_EVENTS_PER_STEP", "NP", "NPAR",
           "run_segment", "run_span", "work_size"]
