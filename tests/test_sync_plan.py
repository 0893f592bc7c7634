"""Synchronisation under a rate-limited, lagged motor and a counting sensor (docs/shift.md 17)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.control.sync_plan import RATE_SHARE, SyncPlanner
from camt_mpc.errors import ConfigError
from camt_mpc.sim.sync_certificate import contraction, sampled_box
from camt_mpc.sim.sync_lag_certificate import (
    choose_period,
    closed_loop,
    gains_inside,
    lag_certificate,
)

J, C, TS = 0.01, 0.001, 0.002


def _motor_run(pl: SyncPlanner, w0: float, w_sync: float, tau: float, R: float,
               t_end: float = 0.4, h: float = 1e-5):
    """The motor side in neutral driven by the planner's feed-forward alone, with the lag and
    the rate limit of docs/driveline.md section 2 (fine Euler steps)."""
    pl.reset(0.0, w0)
    w, T_d, t, T_c = w0, 0.0, 0.0, 0.0
    cmds, speeds = [], []
    n_per = int(round(TS / h))
    for k in range(int(round(t_end / TS))):
        T_c = pl.step(k * TS, w_sync)
        cmds.append(T_c)
        for _ in range(n_per):
            T_d += h * min(max((T_c - T_d) / tau, -R), R)
            w += h * (T_d - C * w) / J
            t += h
        speeds.append(w)
    return np.array(cmds), np.array(speeds)


@pytest.mark.parametrize("tau,R", [(0.002, 2000.0), (0.005, 1000.0), (0.001, 7000.0)])
def test_planner_reaches_the_synchronous_speed_within_the_rate_limit(tau, R):
    pl = SyncPlanner(J, C, TS, 250.0, R, tau)
    cmds, w = _motor_run(pl, 904.0, 452.0, tau, R)
    # the planned net torque moves by at most 0.8 R T_s (plus the loss term's change)
    assert np.max(np.abs(np.diff(cmds))) <= RATE_SHARE * R * TS + 0.05
    # the true motor (lag + rate limit) ends inside the engagement tolerance at the motor
    assert abs(w[-1] - 452.0) < 0.5
    assert w.min() > 452.0 - 1.0        # no overshoot (the old failure: hundreds of rad/s)


def test_planner_minimum_time_order():
    """A 452 rad/s swing at 0.8 x 2000 N m/s takes about 2 sqrt(J dw / R_p) (the bang-bang
    torque-rate optimum), far from the 0.25 s of a torque step that the rate limit smears."""
    R = 2000.0
    pl = SyncPlanner(J, C, TS, 250.0, R, 0.002)
    _, w = _motor_run(pl, 904.0, 452.0, 0.002, R)
    t_in = TS * (1 + int(np.nonzero(np.abs(w - 452.0) > 0.89)[0][-1]))
    t_opt = 2.0 * math.sqrt(J * 452.0 / (RATE_SHARE * R))
    assert 0.8 * t_opt <= t_in < 1.3 * t_opt


def test_windowed_reference_is_the_mean_over_the_sensor_window():
    pl = SyncPlanner(J, C, TS, 250.0, 2000.0, 0.0, window_s=0.002)
    pl.reset(0.0, 100.0)
    for k in range(20):
        pl.step(k * TS, 300.0)
    ts = [t for t, _ in pl.hist]
    ws = [w for _, w in pl.hist]
    t = ts[-1]
    fine = np.linspace(t - 0.002, t, 2001)
    assert pl.windowed(t) == pytest.approx(np.mean(np.interp(fine, ts, ws)), rel=1e-6)
    inst = SyncPlanner(J, C, TS, 250.0, 2000.0)
    inst.reset(0.0, 100.0)
    inst.step(0.0, 300.0)
    assert inst.windowed(TS) == inst.w_r


def test_closed_loop_without_lag_and_window_is_the_scalar_model():
    box = sampled_box(J, C, TS)
    F = -4.0
    A = closed_loop(J, C, 0.0, TS, 0.0, F)
    a = math.exp(-C * TS / J)
    b = (1 - a) / C
    assert max(abs(np.linalg.eigvals(A))) == pytest.approx(abs(a + b * F), abs=1e-9)
    assert contraction(F, box) >= abs(a + b * F) - 1e-12


def test_deadbeat_gain_is_not_certified_with_the_lag_and_the_slower_period_is():
    a = math.exp(-C * TS / J)
    F_db = -a / ((1 - a) / C)
    c = lag_certificate(J, C, 0.002, TS, 0.002, (1.15 * F_db, 0.85 * F_db))
    assert not c["certified"]
    k, cert = choose_period(J, C, 0.002, TS, 0.002)
    assert k > 1 and cert["certified"] and cert["rho"] < 1.0
    assert cert["tau_range_s"] == [pytest.approx(0.001), pytest.approx(0.004)]
    lo, hi = cert["F_range"]
    assert gains_inside(cert, (0.5 * (lo + hi),) * 2)
    assert not gains_inside(cert, (F_db, F_db))


def test_motor_sensor_fields_are_validated():
    from camt_mpc.sim.loader import load_scenario
    from camt_mpc.sim.shift_driveline import motor_sensor
    from camt_mpc.sim.transmission import TransmissionConfig

    with pytest.raises(ConfigError, match="transmission.motor_sensor_counts_per_rev"):
        TransmissionConfig(motor_sensor_counts_per_rev=-3)
    with pytest.raises(ConfigError, match="transmission.motor_sensor_window_s"):
        TransmissionConfig(motor_sensor_window_s=0.0)
    cfg = load_scenario("upshift-lash")
    enc = motor_sensor(cfg)
    assert enc.counts_per_rev == 16384 and enc.window_s == pytest.approx(0.002)
    bad = replace(cfg, transmission=replace(cfg.transmission, motor_sensor_window_s=0.0025))
    with pytest.raises(ConfigError, match="motor_sensor_window_s"):
        motor_sensor(bad)


@pytest.mark.slow
def test_upshift_with_the_real_driveline_completes_for_both_controllers():
    """upshift-lash (lash, 2 ms lag, 2000 N m/s, envelope, counting sensors): both shifts
    complete inside the window; the proposed synchroniser's lagged certificate holds for the
    gains it applied (before docs/shift.md section 17 neither ever synchronised)."""
    from camt_mpc.sim.loader import load_scenario
    from camt_mpc.sim.shift_metrics import run_metrics
    from camt_mpc.study.shift import run_shift_scenario

    runs = run_shift_scenario(load_scenario("upshift-lash"),
                              ("proposed-shift", "conventional-shift"))
    for kind, run in runs.items():
        m = run_metrics(run)
        sh = m["shifts"][0]
        assert sh["completed"] and m["shifts_aborted"] == 0, kind
        assert m["engagements_outside_window"] == 0
        assert sh["engagement_speed_diff_rad_s"] <= run.setup.tr.speed_window_rad_s
        assert sh["time_sync_s"] < 0.25
    cert = run_metrics(runs["proposed-shift"])["sync_certificate"]
    assert cert["model"] == "lagged" and cert["certified"] and cert["gains_inside"]
