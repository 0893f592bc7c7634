"""Certificate of the neutral-phase speed synchroniser and its time bound (docs/shift.md, 12).

Neutral-phase motor side (docs/shift.md, section 2), error ``x = omega_m - omega_r`` to the
synchroniser's reference ``omega_r`` (which moves at the rate ``r = clip((omega_sync - omega_r)
/ tau, -r_max, r_max)``, ``tau = 0.01`` s, with feed-forward ``J_n,nom r + c_m,nom omega_r``):

    J_n x' = -c_m x + u + d,   |d| <= d_max(r) = |dJ| |r| + |dc| omega_max + w_max

with the true ``J_n in [J_lo, J_hi]`` and ``c_m in [c_lo, c_hi]`` (:data:`J_RANGE`,
:data:`C_RANGE`). Sampled with the hold ``T_s = sync_period_s``: ``x+ = a x + b (u + d)``,
``a = exp(-c T_s / J)``, ``b = (1 - a) / c`` (``T_s / J`` at c = 0), so ``a in [a_lo, a_hi]``,
``b in [b_lo, b_hi]`` over the box (both monotone in J and c). With ``u = F x`` the scalar LMI
of the discrete Lyapunov decrease ``[[rho^2 P, (a + b F) P], [., P]] >= 0`` (P > 0) at the four
vertices of the (a, b) box (``a + b F`` is affine in (a, b), so they bound the whole box) is
``|a + b F| <= rho``: the certified gains form the interval :func:`certified_gains`. The
online MPC's gain F(k) of every sample is checked against it in the run
(``sync_gain_outside`` in the certificate summary of a run).

The input is saturated at ``u_sat = SYNC_U_SHARE T_max`` around the feed-forward; for ``|x| <=
X`` and any certified F, ``|x+| <= max(rho X, a_hi X - b_lo u_sat) + b_hi |d|`` (linear:
contraction; saturated, ``|F x| > u_sat``: the full ``u_sat`` opposes x and ``a x - b u_sat >=
-rho u_sat / |F|``).

**Time bound.** With ``E_k >= |omega_sync - omega_r|`` and ``X_k >= |x|`` (``X_0 = 0``: the
reference starts at the motor speed) the comparison system

    E_{k+1} = max(E_k - T_s r_max, (1 - T_s / tau) E_k) + T_s S_k
    X_{k+1} = max(rho X_k, a_hi X_k - b_lo u_sat) + b_hi (dJ min(r_max, E_k / tau)
              + dc omega_max + w_max)  (w_max = W_CERT_NM)

bounds the motor-side speed difference ``|omega_m - omega_sync| <= X_k + E_k``. ``S_k`` bounds
``|omega_sync'| = i_t i_o |omega_o'|``: the coasting deceleration plus the shaft oscillation of
neutral, ``|omega_o'| <= |T_f| / J_g``, with the envelope of ``T_f`` from the exact linear
neutral shaft model started at the release torque. ``E_0`` is the largest synchronous-speed
step the map allows: ``|i_from - i_to| i_o omega_max`` with ``omega_max`` the highest shift speed
of the map. The bound is the first time after which ``X_k + E_k <= i_t engage_fraction window``
for ever (the supervisor's first condition; its contact predictor can add a few ms).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

J_RANGE = (0.9, 1.5)
"""True neutral-side inertia over the nominal ``J_m + J_in`` (-): the input shaft and pinions
the paper lumps into ``J_g`` may add up to half the motor's inertia; 10 % below."""
C_RANGE = (0.5, 2.0)
"""True motor loss coefficient over the nominal ``c_m`` (-)."""
W_CERT_NM = 0.5
"""Further unmodelled torque on the motor side in neutral (N m) the certificate covers."""
RHO_CERT = 0.45
"""Certified contraction per synchroniser sample (-)."""
TAU_REF = 0.01
"""Time constant (s) of the synchroniser reference's approach (control/shift_control.py)."""


def sampled_box(J_nom: float, c_nom: float, Ts: float) -> dict[str, float]:
    """``a, b`` ranges of the sampled motor side over :data:`J_RANGE` x :data:`C_RANGE`."""
    J_lo, J_hi = J_RANGE[0] * J_nom, J_RANGE[1] * J_nom
    c_lo, c_hi = C_RANGE[0] * c_nom, C_RANGE[1] * c_nom

    def ab(J, c):
        a = math.exp(-c * Ts / J)
        return a, (Ts / J if c == 0 else (1.0 - a) / c)

    a_lo, a_hi = ab(J_lo, c_hi)[0], ab(J_hi, c_lo)[0]   # a grows with J, falls with c
    b_lo, b_hi = ab(J_hi, c_hi)[1], ab(J_lo, c_lo)[1]   # b falls with J and with c
    return {"J_lo": J_lo, "J_hi": J_hi, "c_lo": c_lo, "c_hi": c_hi, "a_lo": a_lo, "a_hi": a_hi,
            "b_lo": b_lo, "b_hi": b_hi}


def contraction(F: float, box: dict[str, float]) -> float:
    """``max |a + b F|`` over the four vertices of the (a, b) box (-)."""
    return max(abs(a + b * F) for a in (box["a_lo"], box["a_hi"])
               for b in (box["b_lo"], box["b_hi"]))


def certified_gains(box: dict[str, float], rho: float = RHO_CERT) -> tuple[float, float]:
    """Interval ``[F_lo, F_hi]`` (N m per rad/s, u = +F x) of the gains with ``|a + b F| <= rho``
    at every vertex (empty: ``F_lo > F_hi``)."""
    lo = max((-rho - a) / b for a in (box["a_lo"], box["a_hi"]) for b in (box["b_lo"],
                                                                        box["b_hi"]))
    hi = min((rho - a) / b for a in (box["a_lo"], box["a_hi"]) for b in (box["b_lo"],
                                                                       box["b_hi"]))
    return float(lo), float(hi)


def shaft_torque_envelope(gb, T0: float, t: np.ndarray) -> np.ndarray:
    """``sup_{s >= t} |T_f(s)|`` (N m) of the neutral shaft model (docs/shift.md, section 2,
    vehicle speed frozen) from twist ``T0 / k_f`` and zero relative speed, on the grid ``t``."""
    A = np.array([[0.0, 1.0], [-gb.k_f * (1 / gb.J_g + 1 / gb.J_v),
                               -gb.c_f * (1 / gb.J_g + 1 / gb.J_v)]])   # (phi, omega_o - omega_w)
    x0 = np.array([T0 / gb.k_f, 0.0])
    dt = t[1] - t[0]
    Phi = scipy.linalg.expm(A * dt)
    x, out = x0.copy(), np.empty(len(t))
    for k in range(len(t)):
        out[k] = abs(gb.k_f * x[0] + gb.c_f * x[1])
        x = Phi @ x
    return np.maximum.accumulate(out[::-1])[::-1]


def sync_certificate(setup, sync_F: tuple[float, float] | None = None,
                     horizon_s: float = 1.0) -> dict[str, Any]:
    """Certificate and time bound of the synchroniser of a shift setup (module docstring).

    ``sync_F``: the (min, max) of the gains the MPC applied (checked against the certified
    interval); default its F(-1) range is not known here, so only the interval is reported.
    """
    tr, gb, cfg = setup.tr, setup.gb, setup.config
    Ts = tr.sync_period_s
    box = sampled_box(gb.J_n, gb.c_m, Ts)
    F_lo, F_hi = certified_gains(box)
    r_w = cfg.vehicle.r_w
    if tr.map is not None:
        v_max = max(max(max(r) for r in tr.map.upshift_kmh), max(max(r) for r in
                                                                 tr.map.downshift_kmh))
        w_max_o = v_max / 3.6 / r_w
    else:
        from camt_mpc.sim.shift_design import run_speed_range

        w_max_o = run_speed_range(cfg)[1]
    road = cfg.road.nominal
    v = setup.gears[0].vehicle
    a_coast = (v.k_a(road) * w_max_o**2 + abs(v.w_load(road))) / gb.J_v
    T_max = tr.motor_torque_max_Nm
    r_max = max(0.8 * T_max - gb.c_m * max(tr.gear_ratios) * gb.i_o * w_max_o,
                0.1 * T_max) / gb.J_n
    n = int(round(horizon_s / Ts))
    t = np.arange(n + 1) * Ts
    env = shaft_torque_envelope(gb, tr.release_torque_Nm, np.arange(n + 1) * Ts)
    dJ = max(gb.J_n - box["J_lo"], box["J_hi"] - gb.J_n)
    dc = max(abs(gb.c_m - box["c_lo"]), abs(box["c_hi"] - gb.c_m))
    from camt_mpc.sim.shift_controllers import SYNC_U_SHARE

    out: dict[str, Any] = {"w_unmodelled_Nm": W_CERT_NM, "J_n_range": [box["J_lo"], box["J_hi"]],
                           "c_m_range": [box["c_lo"], box["c_hi"]], "rho": RHO_CERT,
                           "certified_F": [F_lo, F_hi], "sync_period_s": Ts, "pairs": {}}
    ok = F_lo <= F_hi
    u_sat = SYNC_U_SHARE * T_max
    worst = 0.0
    for i in range(1, tr.n_gears + 1):
        for j in range(1, tr.n_gears + 1):
            if abs(i - j) != 1:
                continue
            it = tr.gear_ratios[j - 1]
            w_mot_max = max(tr.gear_ratios[i - 1], it) * gb.i_o * w_max_o
            E = abs(tr.gear_ratios[i - 1] - it) * gb.i_o * w_max_o
            X = X_max = 0.0
            tol_m = it * tr.engage_fraction * tr.speed_window_rad_s
            B = np.empty(n + 1)
            for k in range(n + 1):
                B[k] = X + E
                S = it * gb.i_o * (a_coast + env[k] / gb.J_g)
                d = dJ * min(r_max, E / TAU_REF) + dc * w_mot_max + W_CERT_NM
                X = max(RHO_CERT * X, box["a_hi"] * X - box["b_lo"] * u_sat) + box["b_hi"] * d
                X_max = max(X_max, X)
                E = max(E - Ts * r_max, (1.0 - Ts / TAU_REF) * E) + Ts * S
            above = np.nonzero(B > tol_m)[0]
            k_in = 0 if len(above) == 0 else int(above[-1]) + 1
            bound = math.inf if k_in > n else float(t[k_in]) if k_in <= n else math.inf
            sat_ok = max(abs(F_lo), abs(F_hi)) * X_max <= u_sat
            resid = TAU_REF * it * gb.i_o * a_coast     # lag of the coasting drift
            d_tol = max(tol_m - resid, 0.0) * (1.0 - RHO_CERT) / box["b_hi"]
            out["pairs"][f"{i}->{j}"] = {"steady_torque_tolerated_Nm": d_tol,
                                         "steady_torque_bound_Nm": dc * w_mot_max + W_CERT_NM,
                                         "delta_omega0_rad_s": abs(tr.gear_ratios[i - 1] - it)
                                         * gb.i_o * w_max_o, "tolerance_motor_rad_s": tol_m,
                                         "bound_s": bound, "max_motor_error_rad_s": X_max,
                                         "linear_region": bool(sat_ok)}
            worst = max(worst, bound)
    out["bound_s"] = worst if ok else math.inf
    out["certified"] = bool(ok and math.isfinite(worst))
    out["omega_o_max_rad_s"] = w_max_o
    if sync_F is not None:
        out["mpc_F_range"] = list(sync_F)
        out["mpc_F_inside"] = bool(F_lo <= sync_F[0] and sync_F[1] <= F_hi)
    return out


__all__ = ["C_RANGE", "J_RANGE", "RHO_CERT", "W_CERT_NM", "certified_gains", "contraction",
           "sampled_box", "shaft_torque_envelope", "sync_certificate"]
