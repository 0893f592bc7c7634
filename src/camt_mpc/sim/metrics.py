"""Scalar metrics of a closed-loop run, in groups; each run reports only the groups that apply.

============== ======================================================== ========================
group          keys (SI units)                                          applies to
============== ======================================================== ========================
tracking       IAE, settling times, final and RMS errors, oscillation   every run
input          peak / saturation of u and T_m                           every run
twist          peak twist deviation after the last reference change     every run
scheduling     range of theta, time outside the design box              every run
estimation     final estimation error of the LPV observer               controllers that use it
               (the EKF of ``nmpc`` is its own estimator: not reported here)
mpc            per-sample branches, statuses, solve times of the MPC    controllers with an MPC log
lmi            gain changes, gamma increases, tie-break of the LMI MPC  the proposed controller
compute        per-sample compute time of the control law               sampled controllers
cycle          speed error (km/h), time outside +-2 km/h, energy, jerk  drive-cycle references
============== ======================================================== ========================

For a drive cycle the settling and oscillation keys of ``tracking`` are still computed but mean
little (the reference never settles); read the ``cycle`` group instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from camt_mpc.stats import summary

if TYPE_CHECKING:
    from camt_mpc.sim.results import SimulationResult

SETTLING_BAND = 0.02
"""Relative band of the settling time (2 %)."""

TAIL_FRACTION = 0.4
"""Oscillation metrics are taken over this last fraction of the run."""


SETTLING_HOLD_MIN_S = 0.5
"""Shortest hold time (s) in the band before the run ends for a run to count as settled."""

SETTLING_HOLD_FRACTION = 0.1
"""The hold time is at least this fraction of the run's duration."""


def settling_hold_s(t: np.ndarray) -> float:
    """The hold time of :func:`settling_time` for the time grid ``t``:
    ``max(SETTLING_HOLD_MIN_S, SETTLING_HOLD_FRACTION * (t_end - t_0))`` (s)."""
    span = float(t[-1] - t[0]) if len(t) else 0.0
    return max(SETTLING_HOLD_MIN_S, SETTLING_HOLD_FRACTION * span)


def settling_time(t: np.ndarray, y: np.ndarray, ref: np.ndarray, t_from: float,
                  band: float = SETTLING_BAND, hold_s: float | None = None) -> float:
    """Settling time (s, measured from ``t_from``): the last entry into the band ``|y - ref|
    <= band |ref|``, provided the signal then stays in it for at least ``hold_s`` before the
    run ends; ``inf`` ("not settled", written as null in ``metrics.json``) otherwise. A
    non-finite sample counts as outside the band (NaN is never settled).

    Parameters
    ----------
    t, y, ref : ndarray
        Time grid (s), signal and reference (same units).
    t_from : float
        Start of the measurement (s), e.g. the last reference change.
    band : float
        Relative band (default 2 %).
    hold_s : float, optional
        Minimum time in the band before the end of the run (s); default
        :func:`settling_hold_s` of ``t`` (max(0.5 s, 10 % of the run)). A last entry later
        than ``t_end - hold_s`` is not settling: the signal may leave again after the run.

    Raises
    ------
    ValueError
        If no sample lies at or after ``t_from`` (the configuration refuses a reference step
        at or after the end of the run).
    """
    mask = t >= t_from - 1e-12
    if not np.any(mask):
        raise ValueError(f"settling_time: t_from = {t_from} s lies after the last sample "
                         f"({t[-1] if len(t) else 'none'} s)")
    hold = settling_hold_s(t) if hold_s is None else float(hold_s)
    tt, err, r = t[mask], np.abs(y[mask] - ref[mask]), np.abs(ref[mask])
    outside = np.nonzero(~(err <= band * r))[0]
    if len(outside) == 0:
        entry = tt[0]
    else:
        last = outside[-1]
        if last == len(tt) - 1:
            return math.inf
        entry = tt[last + 1]
    if tt[-1] - entry < hold - 1e-9:
        return math.inf
    return float(entry - t_from)


def json_metrics(m: dict[str, Any]) -> dict[str, Any]:
    """``m`` for ``metrics.json``: an infinite settling time (not settled) becomes ``None``
    (null), the keys of :data:`INF_ALLOWED`; every other value unchanged."""
    return {k: (None if k in INF_ALLOWED and isinstance(v, float | np.floating)
                and math.isinf(v) else v) for k, v in m.items()}


def trapezoid(y: np.ndarray, x: np.ndarray) -> float:
    """Trapezoidal integral of ``y`` over ``x``."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def tracking_metrics(r: SimulationResult) -> dict[str, Any]:
    """IAE of x1, x2 (rad), 2 % settling times after the last reference change (s; the last
    entry into the band held for ``settling_hold_s``, :func:`settling_time`), final and
    RMS errors, peak-to-peak over the tail of the run."""
    d, cfg = r.data, r.config
    t = d["t"]
    t_ref = cfg.reference.last_change_s
    tail = t >= t[-1] - TAIL_FRACTION * (t[-1] - t[0]) - 1e-12
    return {
        "iae_wheel_speed": trapezoid(np.abs(d["x2"]), t),
        "iae_motor_speed": trapezoid(np.abs(d["x1"]), t),
        "settling_time_wheel_speed_s": settling_time(t, d["omega_w"], d["omega_w_ref"], t_ref),
        "settling_time_motor_speed_s": settling_time(t, d["omega_m"], d["omega_m_ref"], t_ref),
        "settling_hold_s": settling_hold_s(t),
        "osc_p2p_wheel_speed": float(np.ptp(d["x2"][tail])),
        "osc_p2p_motor_speed": float(np.ptp(d["x1"][tail])),
        "osc_p2p_twist": float(np.ptp(d["x3"][tail])),
        "final_abs_wheel_speed_err": float(abs(d["x2"][-1])),
        "rms_wheel_speed_err": float(np.sqrt(np.mean(d["x2"] ** 2))),
        "max_abs_wheel_speed_err_after_1s": float(np.max(np.abs(d["x2"][t >= min(1.0, t[-1])]))),
        "final_abs_motor_speed_err": float(abs(d["x1"][-1])),
        "final_abs_twist_err": float(abs(d["x3"][-1])),
    }


def input_metrics(r: SimulationResult) -> dict[str, Any]:
    """Peak, peak-to-peak and RMS of u and T_m (N m), the fraction of time at the bound the
    controller applied, and the total variation of u (N m): ``sum |u(k+1) - u(k)|`` over the
    run and over its last second (for a sampled controller the sum over the samples, since u is
    held between them)."""
    d = r.data
    u, t = d["u"], d["t"]
    u_max = float(r.info["u_max"])
    last = t >= t[-1] - 1.0 - 1e-12
    return {
        "max_abs_u_Nm": float(np.max(np.abs(u))),
        "max_abs_Tm_Nm": float(np.max(np.abs(d["T_m"]))),
        "p2p_u_Nm": float(np.ptp(u)),
        "rms_u_Nm": float(np.sqrt(np.mean(u ** 2))),
        "rms_Tm_Nm": float(np.sqrt(np.mean(d["T_m"] ** 2))),
        "u_saturated_fraction": float(np.mean(np.abs(u) >= u_max * (1 - 1e-9))),
        "u_total_variation_Nm": float(np.sum(np.abs(np.diff(u)))),
        "u_total_variation_last_1s_Nm": float(np.sum(np.abs(np.diff(u[last])))),
    }


def twist_metrics(r: SimulationResult) -> dict[str, Any]:
    """Peak |x3| (rad) after the last reference change (over the whole run if it ends
    before)."""
    d = r.data
    after = d["t"] >= r.config.reference.last_change_s - 1e-12
    if not np.any(after):  # the run ends before the last reference change
        after = np.ones_like(d["t"], dtype=bool)
    return {"peak_abs_twist_dev_rad": float(np.max(np.abs(d["x3"][after])))}


def scheduling_metrics(r: SimulationResult) -> dict[str, Any]:
    """Range of the true theta and the time (s) it spends outside the design box."""
    d = r.data
    lo, hi = r.config.observer.theta_bounds
    outside = (d["theta"] < lo) | (d["theta"] > hi)
    return {"theta_min": float(np.min(d["theta"])), "theta_max": float(np.max(d["theta"])),
            "theta_outside_box_s": float(np.sum(outside[:-1]) * r.config.simulation.dt_s)}


def estimation_metrics(r: SimulationResult) -> dict[str, Any]:
    """Final norm of the estimation error x - xhat of the controller's estimator."""
    return {"estimation_error_final": float(r.data["est_err_norm"][-1])}


def mpc_metrics(r: SimulationResult) -> dict[str, Any]:
    """Counts of the MPC's per-sample branches and statuses, solve-time quantiles (ms)."""
    from camt_mpc.control.mpc import Branch
    from camt_mpc.online.solvers import SolverStatus

    recs = r.mpc_records
    u_max = float(r.info["u_max"])
    INFEASIBLE_STATUSES = {str(s) for s in SolverStatus if s.is_infeasible}  # noqa: N806
    attempted = [x for x in recs if x.branch in (Branch.SOLVED, Branch.FALLBACK)]
    return {
        "mpc_steps": len(recs),
        "mpc_solved_steps": sum(1 for x in recs if x.branch == Branch.SOLVED),
        "mpc_held_steps": sum(1 for x in recs if x.branch == Branch.HELD),
        "mpc_infeasible_steps": sum(1 for x in attempted if x.status in INFEASIBLE_STATUSES),
        "mpc_fallback_steps": sum(1 for x in recs if x.branch == Branch.FALLBACK),
        "mpc_fallback_fraction": r.fallback_fraction(),
        "mpc_time_limit_steps": sum(1 for x in recs if x.status == SolverStatus.TIME_LIMIT),
        "mpc_retry_steps": sum(1 for x in recs if x.attempts > 1),
        "mpc_nan_guard_steps": sum(1 for x in recs if x.branch == Branch.NAN_GUARD),
        "mpc_internal_error_steps": sum(1 for x in recs if x.branch == Branch.INTERNAL_ERROR),
        "mpc_coupling_active_steps": sum(1 for x in recs if x.coupling_active),
        "u_unsat_exceed_steps": sum(1 for x in recs
                                    if np.isfinite(x.u_unsat) and abs(x.u_unsat) > u_max),
        "solve_time_ms": summary([x.solve_time_ms for x in attempted]),
    }


def disturbance_change_samples(r: SimulationResult) -> np.ndarray:
    """Samples at a change of the disturbance or of the reference (a road switch, a reference
    step at time t_c): the first sample at or after t_c and the next one, whose states are the
    first the change acts on (a reference step shifts the estimate at its own sample, a road
    switch acts on the next interval)."""
    cfg = r.config
    T = cfg.controller.T
    times = list(cfg.road.switch_times)
    if cfg.reference.cycle is None:
        times += [ts for ts, _ in cfg.reference.steps[1:]]
    k_c = np.ceil(np.asarray(times, dtype=float) / T - 1e-9).astype(int)
    return np.unique(np.concatenate([k_c, k_c + 1]))


def gain_and_cost_metrics(r: SimulationResult) -> dict[str, Any]:
    """Smoothness of the gain and the decreasing-cost argument, over consecutive solved samples.

    ``max_gain_change`` is ``max_k ||F(k) - F(k-1)||_inf`` (physical units);
    ``gamma_increase_steps`` counts the samples where the minimum gamma rose above the previous
    sample's (by more than 1e-6 relative), split into those at a disturbance or reference change
    (where the paper's argument does not apply) and the others; ``tie_break_gamma_excess_max``
    is ``max_k gamma(k) / gamma_min(k) - 1`` of the applied points, and ``tie_break_failed_steps``
    counts the samples where the minimum-gamma point was applied instead of the centre;
    ``lmi_margin_min`` is the smallest relative block margin of the applied points
    (``lmi_margin`` per sample in ``mpc_steps.csv``) and ``lmi_radius_min`` the smallest
    guaranteed perturbation radius (R) of :mod:`camt_mpc.online.radius` (``lmi_radius``).
    """
    from camt_mpc.control.mpc import Branch

    solved = [x for x in r.mpc_records if x.branch == Branch.SOLVED]
    change = set(disturbance_change_samples(r).tolist())
    dF, up_change, up_other = [], 0, 0
    for a, b in zip(solved[:-1], solved[1:], strict=True):
        if b.k != a.k + 1:
            continue
        dF.append(float(np.max(np.abs(np.subtract(b.F, a.F)))))
        if b.gamma_min > a.gamma_min * (1 + 1e-6):
            if b.k in change:
                up_change += 1
            else:
                up_other += 1
    excess = [x.gamma / x.gamma_min - 1.0 for x in solved
              if np.isfinite(x.gamma) and np.isfinite(x.gamma_min) and x.gamma_min > 0]
    return {
        "max_gain_change": max(dF) if dF else None,
        "gamma_increase_steps": up_change + up_other,
        "gamma_increase_steps_at_disturbance_change": up_change,
        "gamma_increase_steps_otherwise": up_other,
        "tie_break_gamma_excess_max": max(excess) if excess else None,
        "tie_break_failed_steps": sum(1 for x in solved if x.tie_break.startswith("failed")),
        "lmi_margin_min": min((x.lmi_margin for x in solved if np.isfinite(x.lmi_margin)),
                              default=None),
        "lmi_radius_min": min((x.lmi_radius for x in solved if np.isfinite(x.lmi_radius)),
                              default=None),
    }


def compute_metrics_group(r: SimulationResult) -> dict[str, Any]:
    """Quantiles (ms) of the wall time of the controller's law per call."""
    return {"compute_time_ms": summary(1e3 * np.asarray(r.compute_times_s))}


CYCLE_BAND_KMH = 2.0
"""Speed tolerance band (km/h) of the drive-cycle regulations (+-2 km/h around the trace)."""

JERK_STEP_S = 0.1
"""Grid (s) on which the vehicle speed is differentiated twice for the peak jerk (the sampled
input's steps every T would otherwise dominate a finer difference)."""


def cycle_metrics(r: SimulationResult) -> dict[str, Any]:
    """Drive-cycle metrics: speed tracking in km/h, time outside the +-2 km/h band (s), distance
    (km), energy at the motor (``T_m omega_m``: positive part and net) and at the wheel
    (``T_f omega_w``, shaft torque times wheel speed) in kWh and Wh/km, peak jerk (m/s^3) of
    the vehicle speed on a :data:`JERK_STEP_S` grid, peak twist deviation (rad)."""
    d = r.data
    t = d["t"]
    veh = r.config.true_vehicle
    v = d["omega_w"] * veh.r_w                                  # m/s
    v_ref = d["omega_w_ref"] * r.config.reference.wheel_radius_m
    err_kmh = 3.6 * (v - v_ref)
    dt = np.diff(t)
    outside = np.abs(err_kmh) > CYCLE_BAND_KMH
    p_motor = d["T_m"] * d["omega_m"]                           # W
    T_f = veh.c_f * (d["omega_m"] / veh.i - d["omega_w"]) + veh.k_f * d["phi"]
    p_wheel = T_f * d["omega_w"]
    dist_km = trapezoid(np.abs(v), t) / 1e3
    to_kwh = 1.0 / 3.6e6

    def per_km(e_kwh: float) -> float | None:
        return 1e3 * e_kwh / dist_km if dist_km > 0 else None

    e = {"motor_energy_pos": trapezoid(np.maximum(p_motor, 0.0), t) * to_kwh,
         "motor_energy_net": trapezoid(p_motor, t) * to_kwh,
         "wheel_energy_pos": trapezoid(np.maximum(p_wheel, 0.0), t) * to_kwh,
         "wheel_energy_net": trapezoid(p_wheel, t) * to_kwh}
    tg = np.arange(t[0], t[-1] + 1e-12, JERK_STEP_S)
    jerk = (np.gradient(np.gradient(np.interp(tg, t, v), tg), tg) if len(tg) >= 3
            else np.zeros(1))
    out: dict[str, Any] = {
        "cycle": r.config.reference.cycle,
        "cycle_rms_speed_err_kmh": float(np.sqrt(np.mean(err_kmh**2))),
        "cycle_max_speed_err_kmh": float(np.max(np.abs(err_kmh))),
        "cycle_time_outside_band_s": float(np.sum(dt[outside[:-1]])),
        "cycle_band_kmh": CYCLE_BAND_KMH,
        "cycle_distance_km": dist_km,
    }
    for key, val in e.items():
        out[f"cycle_{key}_kWh"] = val
        out[f"cycle_{key}_Wh_per_km"] = per_km(val)
    out["cycle_peak_jerk_mps3"] = float(np.max(np.abs(jerk)))
    out["cycle_peak_twist_dev_rad"] = float(np.max(np.abs(d["x3"])))
    return out


#: (group, applies, metrics function): the table :func:`compute_metrics` runs through.
def _driveline_metrics(r: SimulationResult) -> dict[str, Any]:
    from camt_mpc.sim.driveline_metrics import driveline_metrics

    return driveline_metrics(r)


METRIC_GROUPS: tuple[tuple[str, Callable[[SimulationResult], bool],
                           Callable[[SimulationResult], dict[str, Any]]], ...] = (
    ("tracking", lambda r: True, tracking_metrics),
    ("input", lambda r: True, input_metrics),
    ("twist", lambda r: True, twist_metrics),
    ("scheduling", lambda r: True, scheduling_metrics),
    ("estimation", lambda r: str(r.info.get("estimator") or "").startswith("lpv-observer"),
     estimation_metrics),
    ("mpc", lambda r: bool(r.mpc_records), mpc_metrics),
    ("lmi", lambda r: any(np.isfinite(x.gamma_min) for x in r.mpc_records), gain_and_cost_metrics),
    ("compute", lambda r: len(r.compute_times_s) > 0, compute_metrics_group),
    ("cycle", lambda r: r.config.reference.cycle is not None, cycle_metrics),
    ("driveline", lambda r: "driveline" in r.info, _driveline_metrics),   # docs/driveline.md
)


INF_ALLOWED = ("settling_time_wheel_speed_s", "settling_time_motor_speed_s")
"""Metrics where ``inf`` is a value ("never settles"); any other non-finite metric is an error."""


def check_finite_metrics(m: dict[str, Any], run: str) -> None:
    """Raise :class:`~camt_mpc.errors.NonFiniteResultError` for the first metric that is NaN
    (or infinite, outside :data:`INF_ALLOWED`); ``None`` means "does not apply"."""
    from camt_mpc.errors import NonFiniteResultError

    stack = [(k, v) for k, v in m.items()]
    while stack:
        key, v = stack.pop()
        if isinstance(v, dict):
            stack += [(f"{key}.{k}", x) for k, x in v.items()]
        elif isinstance(v, float | np.floating) and not math.isfinite(v):
            if not (math.isinf(v) and v > 0 and key in INF_ALLOWED):
                raise NonFiniteResultError(run, f"metric {key!r}")


def compute_metrics(result: SimulationResult) -> dict[str, Any]:
    """The metrics of a run: every group of :data:`METRIC_GROUPS` that applies to it, plus
    ``controller``, ``scenario``, ``wall_time_s`` and ``metric_groups`` (the groups reported).

    Raises
    ------
    NonFiniteResultError
        If the trajectory or a metric is not finite (the settling times may be ``inf``:
        never settled).
    """
    result.check_finite()
    out: dict[str, Any] = {"controller": result.controller, "scenario": result.config.name}
    groups = []
    for name, applies, fn in METRIC_GROUPS:
        if applies(result):
            out.update(fn(result))
            groups.append(name)
    wall = result.info.get("wall_time_s")
    out["wall_time_s"] = None if wall is None else float(wall)
    out["metric_groups"] = groups
    check_finite_metrics(out, result.label)
    return out
