"""Per-shift metrics and the files of a shift run (docs/shift.md, section 9).

Per shift: ``shift_duration_s`` (request to torque back on the demand), ``torque_gap_s`` (time
with the wheel torque ``T_f`` below ``gap_share`` of the demand at the shift start, same sign),
``engagement_speed_diff_rad_s`` (at the sleeve, at the engage event), ``engagement_impact_Nms``
and ``engagement_energy_J`` (impulse and dissipated energy of the plastic impact),
``peak_jerk_m_s3`` (largest ``|a(t) - a(t - 10 ms)| / 10 ms`` from the request to 0.2 s after
the end), ``speed_lost_kmh`` (integral of ``a_demand - a`` over the gap) and the time in each
phase. Written as ``shifts.csv``, ``transitions.csv``, ``events.csv``, ``trajectory.csv``,
``metrics.json`` and ``config.json`` (atomically, :mod:`camt_mpc.serialize`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from camt_mpc.control.shift_supervisor import PHASES
from camt_mpc.serialize import atomic_write_json, atomic_write_text, jsonable, versions

JERK_WINDOW_S = 0.01
"""Window (s) of the jerk difference quotient."""


def jerk(data: dict[str, np.ndarray], window_s: float = JERK_WINDOW_S) -> np.ndarray:
    """``(a(t) - a(t - window)) / window`` (m/s^3) on the record grid (0 for the first rows)."""
    t, a = data["t"], data["accel"]
    dt = t[1] - t[0] if t.size > 1 else 1.0
    k = max(1, int(round(window_s / dt)))
    j = np.zeros_like(a)
    j[k:] = (a[k:] - a[:-k]) / (k * dt)
    return j


def shift_metrics(run) -> list[dict[str, Any]]:
    """One dict per shift of ``run`` (:class:`~camt_mpc.sim.shift_loop.ShiftRun`)."""
    d, tr = run.data, run.setup.tr
    t = d["t"]
    dt = t[1] - t[0]
    jk = jerk(d)
    rows = []
    for rec in run.shifts:
        t1 = rec.t_end if math.isfinite(rec.t_end) else t[-1]
        sel = (t >= rec.t_start - 1e-12) & (t <= t1 + 1e-12)
        jsel = (t >= rec.t_start - 1e-12) & (t <= t1 + 0.2)
        i0 = int(np.searchsorted(t, rec.t_start - 1e-12))
        T_dem0 = float(d["T_demand"][i0])
        sgn = 1.0 if T_dem0 >= 0 else -1.0
        gap = sel & (sgn * d["T_f"] < tr.gap_share * abs(T_dem0))
        a_dem = float(d["T_demand"][i0] - d["T_road"][i0]) * run.setup.gb.J_v ** -1 \
            * run.setup.config.vehicle.r_w
        lost = float(np.sum((a_dem - d["accel"][gap]) * dt)) * 3.6
        eng = [e for e in run.events if e["kind"] == "engage"
               and rec.t_start <= e["t"] <= t1 + 1e-9]
        e_last = eng[-1] if eng else None
        row = {"shift": rec.index, "t_start_s": rec.t_start, "t_end_s": t1,
               "gear_from": rec.gear_from, "gear_to": rec.gear_to,
               "engaged_gear": rec.engaged_gear, "completed": rec.completed,
               "aborted": rec.aborted, "abort_reasons": "; ".join(rec.abort_reasons),
               "retracts": rec.retracts, "shift_duration_s": t1 - rec.t_start,
               "torque_gap_s": float(np.sum(gap) * dt),
               "demand_wheel_torque_Nm": T_dem0,
               "engagement_speed_diff_rad_s": (abs(e_last["d_omega_rad_s"]) if e_last
                                               else math.nan),
               "engagement_impact_Nms": abs(e_last["impulse_Nms"]) if e_last else math.nan,
               "engagement_energy_J": e_last["energy_J"] if e_last else math.nan,
               "engagement_inside_window": all(e["inside_window"] for e in eng),
               "peak_jerk_m_s3": float(np.max(np.abs(jk[jsel]))) if np.any(jsel) else math.nan,
               "speed_lost_kmh": lost}
        err = np.abs(d["phi_hat"] - d["phi"]) if "phi_hat" in d else np.full(t.size, math.nan)
        ie = int(np.searchsorted(t, e_last["t"])) if e_last else -1
        row["twist_estimate_err_max_rad"] = float(np.nanmax(err[sel])) if np.any(
            np.isfinite(err[sel])) else math.nan
        row["twist_estimate_err_engage_rad"] = (float(err[min(ie, t.size - 1)])
                                                if e_last else math.nan)
        for p in PHASES:
            row[f"time_{p.value}_s"] = rec.phase_times.get(p.value, 0.0)
        rows.append(row)
    return rows


def run_metrics(run) -> dict[str, Any]:
    """Run-level metrics (``metrics.json``) with the per-shift list."""
    rows = shift_metrics(run)
    eng = [e for e in run.events if e["kind"] == "engage"]
    tr = run.setup.tr
    out = {
        "controller": run.controller,
        "shifts_completed": sum(r["completed"] for r in rows),
        "shifts_aborted": sum(r["aborted"] for r in rows),
        "shifts_started": len(rows),
        "engagements": len(eng),
        "engagements_outside_window": sum(not e["inside_window"] for e in eng),
        "speed_window_rad_s": tr.speed_window_rad_s,
        "gap_share": tr.gap_share,
        "max_engagement_speed_diff_rad_s": max((abs(e["d_omega_rad_s"]) for e in eng),
                                               default=math.nan),
        "final_gear": int(run.data["mode"][-1]),
        "peak_jerk_run_m_s3": float(np.max(np.abs(jerk(run.data)))),
        "wall_time_s": run.info["wall_time_s"],
        "compute_per_phase_ms": run.info["compute_per_phase_ms"],
        "mpc_fallbacks": run.info["mpc_fallbacks"],
        "mpc_fallback_fraction": _fallback_fraction(run.info["mpc_fallbacks"]),
        "dwell": run.info.get("dwell"),
        "shifts_held": (run.info.get("dwell") or {}).get("holds", 0),
        "gears_certified": run.info.get("gears_certified"),
        "sync_certificate": _sync_summary(run),
        "engage_guard": run.info.get("engage_guard"),   # docs/shift.md section 20
        "theta_outside_gear_box_s": _theta_outside(run),
        "shifts": rows,
    }
    if "driveline" in run.info:     # the [driveline] table of docs/shift.md section 8.1
        from camt_mpc.sim.shift_driveline import driveline_shift_metrics

        out["driveline"] = driveline_shift_metrics(run, rows)
    return out


def _theta_outside(run) -> float | None:
    """Time (s) in gear with ``theta = k_a (omega_w + omega_w*)`` (nominal k_a) outside the
    engaged gear's certified box (docs/shift.md, section 10); None without certificates."""
    certs = getattr(run.setup, "certificates", None)
    if not certs:
        return None
    d = run.data
    t = d["t"]
    k_a = run.setup.config.vehicle.k_a(run.setup.config.road.nominal)
    theta = k_a * (d["omega_w"] + np.nan_to_num(d["omega_w_ref"], nan=0.0))
    out = np.zeros(t.size, dtype=bool)
    for c in certs:
        sel = d["mode"] == c.gear
        out |= sel & ((theta < c.box[0]) | (theta > c.box[1]))
    return float(np.sum(out[:-1]) * (t[1] - t[0])) if t.size > 1 else 0.0


def _sync_summary(run) -> dict[str, Any]:
    """The synchroniser certificate's bound and whether the applied gains were certified."""
    from camt_mpc.sim.sync_certificate import sync_certificate

    syncs = [r.phase_times.get("sync", 0.0) for r in run.shifts]
    lag = run.info.get("sync_lag_certificate")
    if lag:     # motor lag / sensor window: the re-derived certificate (section 17.3)
        from camt_mpc.sim.sync_lag_certificate import gains_inside

        return {"bound_s": None, "certified": lag["certified"], "model": "lagged",
                "rho": lag["rho"] if math.isfinite(lag["rho"]) else None,
                "period_factor": lag["period_factor"], "tau_range_s": lag["tau_range_s"],
                "F_range": lag["F_range"],
                "gains_inside": gains_inside(lag, run.info.get("sync_F_range")),
                "max_sync_time_s": max(syncs, default=None)}
    c = sync_certificate(run.setup, run.info.get("sync_F_range"))
    return {"bound_s": c["bound_s"] if math.isfinite(c["bound_s"]) else None,
            "certified": c["certified"],
            "gains_inside": c.get("mpc_F_inside"), "max_sync_time_s": max(syncs, default=None)}


def _fallback_fraction(fb: dict[str, list[int]]) -> float | None:
    """Share of the online-MPC samples that kept F(k-1) (None without an MPC)."""
    total = sum(v[1] for v in fb.values())
    return sum(v[0] for v in fb.values()) / total if total else None


def _csv(rows: list[dict[str, Any]]) -> str:
    import pandas as pd

    return pd.DataFrame(rows).to_csv(index=False, float_format="%.9g")


FULL_RATE_MAX_S = 30.0
"""Runs up to this long (s) are saved at the full integration rate."""
SHIFT_MARGIN_S = 0.5
"""Around every shift the trajectory is kept at the full rate (s before and after)."""


def kept_rows(run, full_rate: bool = False) -> np.ndarray:
    """Rows of the trajectory :func:`save_shift_run` writes: all for a run up to
    :data:`FULL_RATE_MAX_S` (or ``full_rate``), else one per controller period plus every row
    within :data:`SHIFT_MARGIN_S` of a shift (metrics always use every row)."""
    t = run.data["t"]
    if full_rate or t[-1] <= FULL_RATE_MAX_S:
        return np.ones(t.size, dtype=bool)
    cfg = run.setup.config
    step = max(1, int(round(cfg.controller.T / cfg.simulation.dt_s)))
    keep = np.zeros(t.size, dtype=bool)
    keep[::step] = True
    keep[-1] = True
    for rec in run.shifts:
        t1 = rec.t_end if math.isfinite(rec.t_end) else t[-1]
        keep |= (t >= rec.t_start - SHIFT_MARGIN_S) & (t <= t1 + SHIFT_MARGIN_S)
    return keep


def save_shift_run(run, directory: str | Path, full_rate: bool = False) -> Path:
    """Write the files of a shift run into ``directory`` (see the module docstring; the
    trajectory rows: :func:`kept_rows`)."""
    import pandas as pd

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    m = run_metrics(run)
    df = pd.DataFrame(run.data)[kept_rows(run, full_rate)].set_index("t")
    atomic_write_text(out / "trajectory.csv", df.to_csv(float_format="%.9g"))
    atomic_write_text(out / "shifts.csv", _csv(m["shifts"]) if m["shifts"] else "shift\n")
    atomic_write_text(out / "transitions.csv", _csv([vars(x) for x in run.transitions])
                      if run.transitions else "t\n")
    atomic_write_text(out / "events.csv", _csv(run.events) if run.events else "t\n")
    atomic_write_json(out / "metrics.json", jsonable(m))
    cfg = {"scenario": run.setup.config.to_dict(), "controller": run.controller,
           "info": jsonable(run.info), "versions": versions(),
           "trajectory_rows": "full rate" if full_rate or run.data["t"][-1] <= FULL_RATE_MAX_S
           else "one per controller.T, full rate within 0.5 s of every shift"}
    atomic_write_json(out / "config.json", jsonable(cfg))
    return out


def summary_line(kind: str, m: dict[str, Any]) -> str:
    """One line per controller for the command line."""
    sh = m["shifts"]
    def worst(k):
        return (max((r[k] for r in sh), default=math.nan))
    return (f"{kind:18} shifts={m['shifts_completed']}/{m['shifts_started']} "
            f"aborted={m['shifts_aborted']}  outside window={m['engagements_outside_window']}  "
            f"max duration={worst('shift_duration_s'):.3g} s  max gap={worst('torque_gap_s'):.3g}"
            f" s  max |d_omega|={m['max_engagement_speed_diff_rad_s']:.3g} rad/s  "
            f"max jerk={worst('peak_jerk_m_s3'):.3g} m/s^3")


__all__ = ["jerk", "kept_rows", "run_metrics", "save_shift_run", "shift_metrics",
           "summary_line"]
