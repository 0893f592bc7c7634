"""The metrics of :mod:`camt_mpc.sim.metrics` on synthetic runs with hand-computed answers
(no simulation): every key of the groups tracking, input, twist, scheduling, mpc and lmi, and
the finiteness rules. The mutation-testing target of docs/testing.md."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from test_figures import fake_run

from camt_mpc.control.mpc import Branch, MPCStepRecord
from camt_mpc.errors import NonFiniteResultError
from camt_mpc.sim import metrics as M


def _rec(k, branch=Branch.SOLVED, status="optimal", attempts=1, F=(0.0, 0.0, 0.0),
         gamma=2.0, gamma_min=1.0, u_unsat=0.0, solve_time_ms=1.0, tie_break="centre",
         coupling=False):
    return MPCStepRecord(k=k, t=0.01 * k, branch=branch, status=status, attempts=attempts,
                         alpha=0.05, iterations=3, solve_time_ms=solve_time_ms, gamma=gamma,
                         beta=0.1, max_violation=0.0, coupling_active=coupling,
                         u_unsat=u_unsat, u=u_unsat, F=F, gamma_min=gamma_min,
                         tie_break=tie_break)


def test_settling_time_rules():
    t = np.arange(11) * 0.1
    ref = np.full(11, 10.0)
    y = np.array([0, 5, 9, 9.9, 10.1, 10.5, 10.1, 10.0, 10.0, 10.0, 10.0])
    # last sample outside the 2 % band (|err| <= 0.2) is t = 0.5: last entry at t = 0.6,
    # followed by 0.4 s in the band before the run ends at t = 1.0
    assert M.settling_time(t, y, ref, 0.0, hold_s=0.0) == pytest.approx(0.6)
    assert M.settling_time(t, y, ref, 0.0, hold_s=0.4) == pytest.approx(0.6)
    assert M.settling_time(t, y, ref, 0.0, hold_s=0.41) == math.inf   # held too briefly
    # default hold: max(0.5 s, 10 % of the run) = 0.5 s > 0.4 s: not settled
    assert M.settling_hold_s(t) == pytest.approx(0.5)
    assert M.settling_time(t, y, ref, 0.0) == math.inf
    assert M.settling_time(t, y, ref, 0.3, hold_s=0.0) == pytest.approx(0.3)   # from t_from
    assert M.settling_time(t, ref, ref, 0.0) == 0.0                   # never outside
    assert M.settling_time(t, y, ref, 0.0, band=0.06, hold_s=0.0) == pytest.approx(0.3)
    y2 = y.copy()
    y2[-1] = 11.0
    assert M.settling_time(t, y2, ref, 0.0, hold_s=0.0) == math.inf   # outside at the end
    y3 = y.copy()
    y3[7] = np.nan
    assert M.settling_time(t, y3, ref, 0.0, hold_s=0.0) == pytest.approx(0.8)  # NaN: outside
    edge = ref.copy()
    edge[4] = 10.2                                                    # exactly on the band
    assert M.settling_time(t, edge, ref, 0.0) == 0.0
    with pytest.raises(ValueError, match="after the last sample"):
        M.settling_time(t, y, ref, 1.5)


def test_settling_hold_of_an_empty_or_shifted_grid():
    """The hold reads the grid's span t_end - t_0 (not t_end + t_0), and an empty grid has the
    minimum hold; a last entry exactly the hold (to its 1e-9 s tolerance) before the end is
    settled."""
    assert M.settling_hold_s(np.array([])) == pytest.approx(M.SETTLING_HOLD_MIN_S)
    t = np.linspace(10.0, 30.0, 2001)                  # a 20 s run that starts at t = 10 s
    assert M.settling_hold_s(t) == pytest.approx(M.SETTLING_HOLD_FRACTION * 20.0)
    t2 = np.array([0.0, 0.5 - 1e-9])                   # in the band from t = 0, for hold - 1e-9
    assert M.settling_time(t2, np.ones(2), np.ones(2), 0.0, hold_s=0.5) == 0.0
    assert M.settling_time(t2, np.ones(2), np.ones(2), 0.0, hold_s=0.5 + 1e-8) == math.inf


def test_settling_hold_is_ten_percent_of_a_long_run():
    t = np.arange(0, 20.001, 0.01)
    assert M.settling_hold_s(t) == pytest.approx(2.0)
    ref = np.full(len(t), 10.0)
    y = ref.copy()
    y[t < 17.5] = 0.0                               # enters the band at t = 17.5 s, 2.5 s held
    assert M.settling_time(t, y, ref, 0.0) == pytest.approx(17.5)
    y[t < 18.5] = 0.0                               # 1.5 s held < 2 s: not settled
    assert M.settling_time(t, y, ref, 0.0) == math.inf


def test_trapezoid():
    x = np.array([0.0, 1.0, 3.0])
    assert M.trapezoid(np.array([1.0, 3.0, 5.0]), x) == pytest.approx(2.0 + 8.0)


def _synthetic():
    r = fake_run("proposed", t_end=2.0, dt=0.001)
    d, t = r.data, r.data["t"]
    d["x1"] = np.where(t < 1.0, -2.0, 0.5)
    d["x2"] = np.sin(2 * np.pi * t)                 # period 1 s
    d["x3"] = 0.1 * t
    d["u"] = np.where(t < 0.5, 100.0, np.where(t < 1.9, -30.0, 20.0))
    d["T_m"] = d["T_m_ref"] + d["u"]
    lo, hi = r.config.observer.theta_bounds          # the box computed from scenario 1
    d["theta"] = np.where(t < 1.0, 0.5 * (lo + hi), hi + 0.1)   # outside the box for 1 s
    d["est_err_norm"] = np.exp(-t)
    return r


def test_tracking_input_twist_scheduling_by_hand():
    r = _synthetic()
    d, t = r.data, r.data["t"]
    m = M.tracking_metrics(r)
    assert m["iae_wheel_speed"] == pytest.approx(4 / np.pi, rel=1e-5)   # 2 periods of |sin|
    assert m["iae_motor_speed"] == pytest.approx(2.0 + 0.5, abs=2e-3)
    assert m["osc_p2p_motor_speed"] == 0.0            # tail = last 40 %: x1 = 0.5
    assert m["osc_p2p_wheel_speed"] == pytest.approx(2.0, abs=1e-4)
    assert m["osc_p2p_twist"] == pytest.approx(0.1 * 0.8, rel=1e-6)
    assert m["final_abs_wheel_speed_err"] == pytest.approx(abs(math.sin(4 * math.pi)), abs=1e-9)
    assert m["final_abs_motor_speed_err"] == 0.5 and m["final_abs_twist_err"] == pytest.approx(0.2)
    assert m["rms_wheel_speed_err"] == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    assert m["max_abs_wheel_speed_err_after_1s"] == pytest.approx(1.0, abs=1e-5)
    assert m["settling_time_wheel_speed_s"] == 0.0    # omega_w = omega_w_ref in fake_run
    u = M.input_metrics(r)
    assert u["max_abs_u_Nm"] == 100.0 and u["p2p_u_Nm"] == 130.0
    assert u["max_abs_Tm_Nm"] == pytest.approx(150.0)
    assert u["rms_u_Nm"] == pytest.approx(np.sqrt(np.mean(d["u"] ** 2)))
    assert u["rms_Tm_Nm"] == pytest.approx(np.sqrt(np.mean(d["T_m"] ** 2)))
    assert u["u_saturated_fraction"] == pytest.approx(500 / len(t))
    assert u["u_total_variation_Nm"] == pytest.approx(130.0 + 50.0)
    assert u["u_total_variation_last_1s_Nm"] == pytest.approx(50.0)
    tw = M.twist_metrics(r)
    assert tw["peak_abs_twist_dev_rad"] == pytest.approx(0.2)
    s = M.scheduling_metrics(r)
    lo, hi = r.config.observer.theta_bounds
    assert s == {"theta_min": pytest.approx(0.5 * (lo + hi)), "theta_max": pytest.approx(hi + 0.1),
                 "theta_outside_box_s": pytest.approx(1.0, abs=1e-9)}
    assert M.estimation_metrics(r) == {"estimation_error_final": pytest.approx(math.exp(-2))}


def test_mpc_and_lmi_counts_by_hand():
    r = _synthetic()
    ub = 100.0
    r.mpc_records = [
        _rec(0, Branch.INITIAL, status="", attempts=0, u_unsat=0.0),
        _rec(1, F=(1.0, 0.0, 0.0), gamma_min=1.0, solve_time_ms=2.0, u_unsat=120.0),
        _rec(2, F=(1.5, 0.0, 0.0), gamma_min=2.0, attempts=2, solve_time_ms=4.0,
             coupling=True),
        _rec(3, Branch.FALLBACK, status="infeasible", attempts=3, solve_time_ms=6.0),
        _rec(4, Branch.HELD, status=""),
        _rec(5, Branch.FALLBACK, status="time_limit", solve_time_ms=8.0),
        _rec(6, Branch.NAN_GUARD, status="", u_unsat=float("nan")),
        _rec(7, F=(1.0, 0.0, 0.0), gamma=1.5, gamma_min=1.0, tie_break="failed: x"),
        _rec(8, F=(3.0, 0.0, 0.0), gamma=3.0, gamma_min=1.0 + 1e-7),
        _rec(9, Branch.INTERNAL_ERROR, status="internal_error: TypeError: bug"),
    ]
    m = M.mpc_metrics(r)
    assert m["mpc_steps"] == 10 and m["mpc_solved_steps"] == 4 and m["mpc_held_steps"] == 1
    assert m["mpc_infeasible_steps"] == 1 and m["mpc_fallback_steps"] == 2
    assert m["mpc_time_limit_steps"] == 1 and m["mpc_retry_steps"] == 2
    assert m["mpc_nan_guard_steps"] == 1 and m["mpc_coupling_active_steps"] == 1
    assert m["mpc_internal_error_steps"] == 1
    assert m["u_unsat_exceed_steps"] == 1 and ub == r.info["u_max"]
    assert m["mpc_fallback_fraction"] == pytest.approx(3 / 10)    # fallbacks + NaN guard
    assert m["solve_time_ms"]["max"] == 8.0 and m["solve_time_ms"]["median"] == pytest.approx(
        np.median([2.0, 4.0, 6.0, 8.0, 1.0, 1.0]))
    g = M.gain_and_cost_metrics(r)
    # consecutive solved pairs: (1, 2) and (7, 8); gamma_min rose at 2 (x2) and not at 8
    assert g["max_gain_change"] == pytest.approx(2.0)
    assert g["gamma_increase_steps"] == 1
    assert g["gamma_increase_steps_at_disturbance_change"] + g[
        "gamma_increase_steps_otherwise"] == 1
    assert g["tie_break_gamma_excess_max"] == pytest.approx(3.0 / (1 + 1e-7) - 1)   # k = 8
    assert g["tie_break_failed_steps"] == 1


def test_disturbance_change_samples_are_the_change_and_the_next():
    r = _synthetic()
    T = r.config.controller.T
    ks = M.disturbance_change_samples(r)
    for ts in r.config.road.switch_times:
        k = math.ceil(ts / T - 1e-9)
        assert k in ks and k + 1 in ks


def test_finiteness_rules_and_groups():
    M.check_finite_metrics({"settling_time_wheel_speed_s": math.inf, "a": None, "b": 1.0},
                           "run")
    with pytest.raises(NonFiniteResultError, match="'osc_p2p_twist'"):
        M.check_finite_metrics({"osc_p2p_twist": math.inf}, "run")
    with pytest.raises(NonFiniteResultError, match="'settling_time_wheel_speed_s'"):
        M.check_finite_metrics({"settling_time_wheel_speed_s": -math.inf}, "run")
    with pytest.raises(NonFiniteResultError, match="'q.x'"):
        M.check_finite_metrics({"q": {"x": float("nan")}}, "run")
    r = _synthetic()
    m = M.compute_metrics(r)
    assert m["metric_groups"] == ["tracking", "input", "twist", "scheduling"]
    assert m["controller"] == "proposed" and m["scenario"] == r.config.name
    assert m["wall_time_s"] is None
    r.info["estimator"] = "lpv-observer (28)"
    r.info["wall_time_s"] = 2
    r.compute_times_s = np.array([0.001, 0.003])
    m = M.compute_metrics(r)
    assert m["metric_groups"] == ["tracking", "input", "twist", "scheduling", "estimation",
                                  "compute"]
    assert m["compute_time_ms"]["max"] == pytest.approx(3.0) and m["wall_time_s"] == 2.0


def test_boundaries_of_the_windows_and_bands():
    t = np.arange(11) / 10
    ref = np.full(11, 50.0)                         # band 2 % of 50 = 1.0, exact
    y = ref.copy()
    y[5] = 52.0
    assert M.settling_time(t, y, ref, 0.5, hold_s=0.0) == pytest.approx(0.1)  # t_from counts
    y[5] = 51.0                                     # exactly on the band: inside
    assert M.settling_time(t, y, ref, 0.0) == 0.0
    with pytest.raises(ValueError, match=r"\(1.0 s\)"):
        M.settling_time(t, y, ref, 2.0)
    with pytest.raises(ValueError, match=r"\(none s\)"):
        M.settling_time(np.array([]), np.array([]), np.array([]), 0.0)
    r = _synthetic()
    d, t = r.data, r.data["t"]
    d["x2"] = np.where(t < 0.5, 3.0, 0.1)           # larger before 1 s than after
    d["x1"][-1] = 0.25                              # the last sample, not the one before
    m = M.tracking_metrics(r)
    assert m["max_abs_wheel_speed_err_after_1s"] == pytest.approx(0.1)
    assert m["final_abs_motor_speed_err"] == 0.25
    half = fake_run("proposed", t_end=0.5)            # shorter than 1 s: the last sample only
    half.data["x2"] = np.zeros_like(half.data["t"])
    half.data["x2"][-2], half.data["x2"][-1] = 5.0, 0.5
    assert M.tracking_metrics(half)["max_abs_wheel_speed_err_after_1s"] == 0.5
    u = np.zeros_like(t)
    u[1000] = 10.0                                  # t = 1.0: the first sample of the last 1 s
    u[-1] = 100.0 * (1 - 1e-9)                      # exactly at the saturation threshold
    d["u"] = u
    d["T_m"] = d["T_m_ref"] + u
    i = M.input_metrics(r)
    # from t = 1.0 on: 10 -> 0 at t = 1.001, 0 -> 100 at the end (not the jump into t = 1.0)
    assert i["u_total_variation_last_1s_Nm"] == pytest.approx(10.0 + 100.0 * (1 - 1e-9))
    assert i["u_saturated_fraction"] == pytest.approx(1 / len(t))
    lo, hi = r.config.observer.theta_bounds
    d["theta"] = np.where(t < 1.0, lo, hi)          # on the box edges: inside
    assert M.scheduling_metrics(r)["theta_outside_box_s"] == 0.0
    r.mpc_records = [_rec(1, u_unsat=100.0), _rec(2, u_unsat=-100.0 - 1e-9)]
    assert M.mpc_metrics(r)["u_unsat_exceed_steps"] == 1            # |u| = u_max is allowed


def test_twist_after_the_last_reference_change():
    r = fake_run("proposed", t_end=3.0)
    from dataclasses import replace

    r.config = replace(r.config, reference=replace(r.config.reference,
                                                   steps=((0.0, 18.0), (2.0, 25.0))))
    d, t = r.data, r.data["t"]
    d["x3"] = np.where(t < 2.0, 0.5, 0.2)
    d["x3"][2000] = 0.3                             # t = 2.0: the change's own sample counts
    assert M.twist_metrics(r)["peak_abs_twist_dev_rad"] == pytest.approx(0.3)
    short = fake_run("proposed", t_end=1.0)
    short.config = replace(short.config, simulation=replace(short.config.simulation,
                                                            t_end_s=3.0),
                           reference=r.config.reference)
    short.data["x3"] = np.linspace(0.0, 0.4, len(short.data["t"]))
    assert M.twist_metrics(short)["peak_abs_twist_dev_rad"] == pytest.approx(0.4)
    ks = M.disturbance_change_samples(r)
    assert {200, 201} <= set(ks.tolist())          # the reference step at t = 2 s (T = 10 ms)
    assert all(isinstance(k, int | np.integer) for k in ks)


def test_gamma_increases_are_split_and_edge_records():
    r = _synthetic()
    T = r.config.controller.T
    k_sw = math.ceil(r.config.road.switch_times[0] / T - 1e-9)    # the aerodynamic change
    g0 = 1.0
    r.mpc_records = [_rec(k, gamma=1.001 * gm, gamma_min=gm) for k, gm in (
        (10, g0), (11, g0 * (1 + 1e-6)),                                # not "above" 1e-6
        (12, 2.0), (13, 3.0), (14, 4.0),                                # three others
        (k_sw - 1, 1.0), (k_sw, 5.0), (k_sw + 1, 6.0))] + [             # two at the change
        _rec(k_sw + 5, gamma=float("nan"), gamma_min=1.0),
        _rec(k_sw + 7, gamma=1.0, gamma_min=0.0),
        _rec(k_sw + 9, gamma=0.75, gamma_min=0.5),
    ]
    g = M.gain_and_cost_metrics(r)
    assert g["gamma_increase_steps_otherwise"] == 3     # 3 against 2: a swapped split shows
    assert g["gamma_increase_steps_at_disturbance_change"] == 2
    assert g["tie_break_gamma_excess_max"] == pytest.approx(0.5)   # 0.75 / 0.5 - 1; others out
    r.mpc_records = [_rec(1), _rec(3)]                               # no consecutive samples
    g = M.gain_and_cost_metrics(r)
    assert g["max_gain_change"] is None
    r.mpc_records = [_rec(1, gamma=float("nan"))]
    assert M.gain_and_cost_metrics(r)["tie_break_gamma_excess_max"] is None


def test_finiteness_errors_name_the_run_and_see_every_key():
    with pytest.raises(NonFiniteResultError, match="'a'"):
        M.check_finite_metrics({"a": float("nan"), "q": {"x": 1.0}}, "run")
    with pytest.raises(NonFiniteResultError, match="^my-run"):
        M.check_finite_metrics({"a": float("nan")}, "my-run")
    r = _synthetic()
    r.info["wall_time_s"] = float("nan")
    with pytest.raises(NonFiniteResultError, match=r"^short|^scenario1|proposed"):
        M.compute_metrics(r)


def test_cycle_metrics_by_hand():
    """Constant motor power, a shaft torque k_f phi at omega_m = i omega_w, a quadratic speed
    (d^2 v / dt^2 = 2a), a band offset: every cycle key against its formula."""
    r = fake_run("proposed", cycle=True, t_end=20.0, dt=0.002)
    d, t = r.data, r.data["t"]
    veh = r.config.true_vehicle
    a = 0.05
    v = 1.0 + a * t**2                                 # m/s
    d["omega_w"] = v / veh.r_w
    d["omega_w_ref"] = d["omega_w"] - (1.0 / 3.6) / veh.r_w * (t >= 10.0)   # 1 km/h late
    d["omega_w_ref"][t >= 15.0] = d["omega_w"][t >= 15.0] - (3.0 / 3.6) / veh.r_w
    d["omega_m"] = veh.i * d["omega_w"]
    d["phi"] = np.full_like(t, 0.01)
    d["T_m"] = 2000.0 / d["omega_m"]                   # 2 kW at the motor
    d["x3"] = np.where(t < 5, 0.02, -0.05)
    m = M.cycle_metrics(r)
    err = 3.6 * (d["omega_w"] - d["omega_w_ref"]) * veh.r_w
    assert m["cycle"] == "udds" and m["cycle_band_kmh"] == 2.0
    assert m["cycle_rms_speed_err_kmh"] == pytest.approx(np.sqrt(np.mean(err**2)))
    assert m["cycle_max_speed_err_kmh"] == pytest.approx(3.0)
    assert m["cycle_time_outside_band_s"] == pytest.approx(5.0, abs=0.003)
    dist = (20.0 + a * 20.0**3 / 3) / 1e3
    assert m["cycle_distance_km"] == pytest.approx(dist, rel=1e-4)
    e_motor = 2000.0 * 20.0 / 3.6e6
    assert m["cycle_motor_energy_pos_kWh"] == pytest.approx(e_motor, rel=1e-12)
    assert m["cycle_motor_energy_net_kWh"] == pytest.approx(e_motor, rel=1e-12)
    p_wheel = veh.k_f * 0.01 * d["omega_w"]            # T_f = k_f phi at omega_m = i omega_w
    e_wheel = float(np.sum(0.5 * (p_wheel[1:] + p_wheel[:-1]) * np.diff(t))) / 3.6e6
    assert m["cycle_wheel_energy_pos_kWh"] == pytest.approx(e_wheel, rel=1e-12)
    assert m["cycle_wheel_energy_net_kWh"] == pytest.approx(e_wheel, rel=1e-12)
    assert m["cycle_wheel_energy_net_Wh_per_km"] == pytest.approx(1e3 * e_wheel / dist,
                                                                   rel=1e-4)
    assert m["cycle_motor_energy_pos_Wh_per_km"] == pytest.approx(1e3 * e_motor / dist,
                                                                   rel=1e-4)
    assert m["cycle_peak_jerk_mps3"] == pytest.approx(2 * a, rel=1e-6)
    assert m["cycle_peak_twist_dev_rad"] == pytest.approx(0.05)
    # braking (negative power) counts in the net energy only; a vehicle at rest has no per-km
    d["T_m"] = np.where(t < 10.0, 1.0, -1.0) * 2000.0 / d["omega_m"]
    d["phi"] = np.where(t < 10.0, 0.01, -0.01)
    m = M.cycle_metrics(r)
    p_m = d["T_m"] * d["omega_m"]
    p_w = veh.k_f * d["phi"] * d["omega_w"]
    for key, p in (("motor_energy_pos", np.maximum(p_m, 0)), ("wheel_energy_pos",
                                                             np.maximum(p_w, 0))):
        assert m[f"cycle_{key}_kWh"] == pytest.approx(np.trapezoid(p, t) / 3.6e6, rel=1e-9)
    assert m["cycle_motor_energy_pos_kWh"] == pytest.approx(e_motor / 2, rel=1e-3)
    assert abs(m["cycle_motor_energy_net_kWh"]) < 1e-3 * e_motor
    assert m["cycle_wheel_energy_pos_kWh"] < e_wheel and m["cycle_wheel_energy_net_kWh"] < 0
    d["omega_w"] = np.zeros_like(t)
    d["omega_m"] = np.zeros_like(t)
    m = M.cycle_metrics(r)
    assert m["cycle_distance_km"] == 0.0
    assert all(m[f"cycle_{k}_Wh_per_km"] is None
               for k in ("motor_energy_pos", "motor_energy_net", "wheel_energy_pos",
                         "wheel_energy_net"))


def test_cycle_jerk_grid():
    """The jerk is differentiated on the 0.1 s grid: a 0.2 Hz speed oscillation of amplitude
    A has a peak d^2 v / dt^2 of A (0.4 pi)^2 (0.7 % low on that grid, far more on a 1 s
    grid); a cycle shorter than three grid points has none."""
    r = fake_run("proposed", cycle=True, t_end=20.0, dt=0.002)
    t = r.data["t"]
    A = 0.5
    v = 5.0 + A * np.sin(2 * np.pi * 0.2 * t)
    r.data["omega_w"] = v / r.config.true_vehicle.r_w
    assert M.cycle_metrics(r)["cycle_peak_jerk_mps3"] == pytest.approx(A * (0.4 * np.pi)**2,
                                                                       rel=1.5e-2)
    for t_end, expect in ((0.2, 0.05), (0.04, 0.0)):   # 3 grid points: a; 1 point: none
        short = fake_run("proposed", cycle=True, t_end=t_end, dt=0.002)
        ts = short.data["t"]
        short.data["omega_w"] = (1.0 + 0.05 * ts**2) / short.config.true_vehicle.r_w
        assert M.cycle_metrics(short)["cycle_peak_jerk_mps3"] == pytest.approx(expect,
                                                                               abs=1e-9)


def test_json_metrics_nulls_only_an_unsettled_time():
    inf = math.inf
    m = {"settling_time_wheel_speed_s": inf, "settling_time_motor_speed_s": 1.5,
         "other_s": inf, "count": 3}
    assert M.json_metrics(m) == {"settling_time_wheel_speed_s": None,
                                 "settling_time_motor_speed_s": 1.5, "other_s": inf,
                                 "count": 3}
    assert M.json_metrics({"settling_time_motor_speed_s": np.float64(inf)}) == {
        "settling_time_motor_speed_s": None}


def test_the_hold_margin_and_radius_keys_are_reported():
    r = _synthetic()
    assert M.tracking_metrics(r)["settling_hold_s"] == pytest.approx(0.5)
    r.mpc_records = [replace(_rec(k), lmi_margin=0.1 * (k + 1), lmi_radius=0.2 * (k + 1))
                     for k in range(3)]
    g = M.gain_and_cost_metrics(r)
    assert g["lmi_margin_min"] == pytest.approx(0.1) and g["lmi_radius_min"] == pytest.approx(0.2)
