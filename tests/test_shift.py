"""Two-speed shift: plant, events, supervisor, map, configuration (docs/shift.md)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camt_mpc.control.shift_supervisor import Measurements, Phase, ShiftSupervisor
from camt_mpc.errors import ConfigError
from camt_mpc.model.gearbox import EV_DISENGAGE, EV_ENGAGE, engagement_impact, gearbox_rhs
from camt_mpc.model.plant import plant_constants, plant_rhs
from camt_mpc.paper import PAPER_L
from camt_mpc.sim.loader import load_scenario, scenario_from_dict
from camt_mpc.sim.shift_kernel import advance
from camt_mpc.sim.shift_loop import build_shift, gearbox_params, simulate_shift
from camt_mpc.sim.shift_metrics import run_metrics
from camt_mpc.sim.transmission import TransmissionConfig

_OBS = (0.0, -1.0, 1.0, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 1)),
        np.zeros((1, 3)), np.zeros((2, 3, 1)))


def _gb(**kw):
    cfg = load_scenario("upshift")
    return replace(gearbox_params(cfg.vehicle, cfg.transmission), **kw)


def _step(gb, s, mode, sel, T_m, x_ref, dt=1e-3):
    P, ratios = gb.kernel_vector()
    ev = np.zeros(5)
    mode = advance(s, dt, mode, sel, T_m, x_ref, 0.0, 0.0, P, ratios, False, np.zeros(1), 0.0,
                   *_OBS, ev)
    return int(mode), ev.copy()


def test_synchronous_speed_of_each_gear():
    gb = _gb()
    for g, ratio in enumerate(gb.ratios, start=1):
        w_o = 50.0
        w_sync = gb.synchronous_speed(g, w_o)
        assert w_sync == pytest.approx(ratio * gb.i_o * w_o)
        # at the synchronous speed the sleeve speed difference is zero and the impact is nil
        wm, wo, P, dE = engagement_impact(gb.J_n, gb.J_g, gb.total_ratio(g), w_sync, w_o)
        assert (wm, wo) == pytest.approx((w_sync, w_o)) and abs(P) < 1e-12 and dE < 1e-12
    assert gb.total_ratio(1) > gb.total_ratio(2)


def test_in_gear_equations_are_the_papers_for_gear_1():
    cfg = load_scenario("scenario1")
    gb = _gb(c_m=cfg.vehicle.c_m, ratios=(cfg.vehicle.i_g, 1.889))
    s = np.array([400.0, 28.0, 0.02, 400.0 / gb.total_ratio(1), gb.s_e, 0.0])
    out = np.empty(6)
    P, ratios = gb.kernel_vector()
    gearbox_rhs(s, 1, 80.0, gb.s_e, 0.01, 45.0, P, ratios, out)
    ref = plant_rhs(400.0, 28.0, 0.02, 80.0, *plant_constants(cfg.vehicle), 0.01, 45.0)
    assert out[:3] == pytest.approx(np.array(ref), rel=1e-12)


def test_ideal_shift_matches_hand_computed_sequence():
    """Zero lash, no loads, lossless motor, ideal servo (no saturation, c_s = 0): disengage at
    the critically damped crossing time, free motor acceleration, engage event time, speeds."""
    gb = _gb(c_m=0.0, c_s=0.0, mu=0.0, F_max=1e6)
    w = gb.w_s
    tau = 1.0                               # 1 - (1 + tau) e^-tau = s_c / s_e
    for _ in range(60):
        tau -= (1 - (1 + tau) * math.exp(-tau) - gb.s_c / gb.s_e) / (tau * math.exp(-tau))
    t_cross = tau / w
    wm0 = 600.0
    s = np.array([wm0, 600.0 / gb.total_ratio(1), 0.0, 600.0 / gb.total_ratio(1), gb.s_e, 0.0,
                  0, 0, 0])
    mode, t, T_m, dt = 1, 0.0, 0.0, 1e-3
    t_dis = None
    while mode == 1:
        mode, ev = _step(gb, s, mode, 1, T_m, 0.0)
        if ev[0] == EV_DISENGAGE:
            t_dis = t + ev[1] * dt
        t += dt
    assert t_dis == pytest.approx(t_cross, abs=2e-6)
    # neutral, motor alone: omega_m' = T_m / J_n exactly (RK4 is exact for a ramp)
    T_m = -15.0
    wm_a = s[0]
    n = 40
    for _ in range(n):
        mode, _ = _step(gb, s, mode, 1, T_m, 0.0)
    assert s[0] == pytest.approx(wm_a + T_m / gb.J_n * n * dt, rel=1e-12)
    s[4], s[5] = 0.0, 0.0
    wm_cmd, wo_cmd = s[0], s[3]
    t, t_eng, ev_eng = 0.0, None, None
    while mode == 0:
        mode, ev = _step(gb, s, mode, 2, T_m, gb.s_e)
        if ev[0] == EV_ENGAGE:
            t_eng, ev_eng = t + ev[1] * dt, ev
        t += dt
    assert mode == 2 and t_eng == pytest.approx(t_cross, abs=2e-6)
    wm_c = wm_cmd + T_m / gb.J_n * t_eng            # free motor at contact
    wo_c = wo_cmd                                    # output node: no torque on the shaft
    i2 = gb.total_ratio(2)
    assert ev_eng[2] == pytest.approx(wm_c / gb.ratios[1] - gb.i_o * wo_c, rel=1e-6)
    H = gb.J_g * wo_c + i2 * gb.J_n * wm_c
    wo_plus = H / (gb.J_g + i2**2 * gb.J_n)
    assert ev_eng[3] == pytest.approx(gb.J_g * (wo_plus - wo_c), rel=1e-5)


@given(wm=st.floats(1.0, 1500.0), wo=st.floats(0.0, 120.0), gear=st.sampled_from([1, 2]))
def test_engagement_balances_momentum_and_energy(wm, wo, gear):
    gb = _gb()
    i = gb.total_ratio(gear)
    wm1, wo1, P, dE = engagement_impact(gb.J_n, gb.J_g, i, wm, wo)
    H0, H1 = gb.J_g * wo + i * gb.J_n * wm, gb.J_g * wo1 + i * gb.J_n * wm1
    assert H1 == pytest.approx(H0, rel=1e-12, abs=1e-9)
    assert wm1 == pytest.approx(i * wo1, rel=1e-12)
    E0 = 0.5 * gb.J_n * wm**2 + 0.5 * gb.J_g * wo**2
    E1 = 0.5 * gb.J_n * wm1**2 + 0.5 * gb.J_g * wo1**2
    assert E0 - E1 == pytest.approx(dE, rel=1e-6, abs=1e-6 * max(E0, 1.0))
    assert dE >= -1e-12 and P == pytest.approx(gb.J_g * (wo1 - wo), rel=1e-9, abs=1e-12)


def _meas(**kw):
    base = dict(mode=0, x_s=0.0, v_s=0.0, omega_m=0.0, omega_o=0.0, sensor_ok=True,
                shaft_torque_hat=0.0, unload_done=True, reload_done=False, map_gear=2,
                demand=0.1)
    base.update(kw)
    return Measurements(**base)


@given(dw=st.floats(-20.0, 20.0), rate=st.floats(-500.0, 500.0))
@settings(max_examples=200)
def test_supervisor_never_sends_the_sleeve_outside_the_window(dw, rate):
    cfg = load_scenario("upshift")
    tr, gb = cfg.transmission, gearbox_params(cfg.vehicle, cfg.transmission)
    sup = ShiftSupervisor(tr, gb)
    sup.phase, sup.target, sup.sel, sup.gear = Phase.SYNC, 2, 2, 1
    wo, dt = 40.0, 1e-3
    for k in range(3):   # a speed difference moving at `rate`
        d_k = dw + rate * dt * (k - 2)
        wm = (d_k + gb.i_o * wo) * gb.ratios[1]
        cmd = sup.step(0.01 + k * dt, _meas(omega_m=wm, omega_o=wo), dt)
        if cmd.phase is Phase.ENGAGE:
            assert abs(d_k) <= tr.engage_fraction * tr.speed_window_rad_s + 1e-12
            assert cmd.x_ref == tr.stroke_m
            break


def _short(profile, **tr_kw):
    cfg = load_scenario("upshift")
    cfg = replace(cfg, observer=replace(cfg.observer, gains="explicit", L=PAPER_L),
                  simulation=replace(cfg.simulation, t_end_s=1.5),
                  transmission=replace(cfg.transmission, accel_profile=profile, map=None,
                                       shift_commands=((0.1, 2),), **tr_kw))
    return cfg


def _run(cfg, kind="conventional-shift"):
    from camt_mpc.sim.registry import get_controller

    setup = build_shift(cfg)
    return simulate_shift(setup, get_controller(kind).factory(setup))


def _assert_engaged_inside_the_window(run, m):
    """The speed difference at the sleeve, omega_m / i_g - i_o omega_o, read from the recorded
    trajectory on the last neutral row before each entry into a gear (not the kernel's event
    record that ``engagements_outside_window`` counts), is inside the window every time."""
    d, gb, win = run.data, run.setup.gb_plant, run.setup.tr.speed_window_rad_s
    mode = d["mode"]
    rows = np.flatnonzero((mode[:-1] == 0) & (mode[1:] > 0))
    dw = [abs(d["omega_m"][k] / gb.ratios[int(mode[k + 1]) - 1] - gb.i_o * d["omega_o"][k])
          for k in rows]
    assert len(dw) == m["engagements"]
    assert m["engagements_outside_window"] == 0 and all(x <= win for x in dw), (dw, win)


@pytest.mark.slow
@given(v_kmh=st.floats(40.0, 90.0), a=st.floats(0.3, 1.5))
@settings(max_examples=6, deadline=None)
def test_no_engagement_outside_the_window_random_speeds(v_kmh, a):
    cfg = _short(((0.0, a),))
    w = v_kmh / 3.6 / cfg.vehicle.r_w
    cfg = replace(cfg, reference=replace(cfg.reference, steps=((0.0, w),)),
                  initial=replace(cfg.initial, state=(w * 13.854, w, 0.05)))
    run = _run(cfg)
    m = run_metrics(run)
    assert m["engagements"] >= 1
    _assert_engaged_inside_the_window(run, m)


def test_abort_on_demand_reversal_returns_to_the_gear():
    run = _run(_short(((0.0, 1.0), (0.15, -1.0))))
    m = run_metrics(run)
    assert m["shifts_aborted"] == 1 and m["final_gear"] == 1 and m["engagements"] == 0
    assert any("demand reversal" in tr.reason for tr in run.transitions)
    assert np.all(run.data["mode"] == 1)     # the trajectory: the sleeve never left gear 1


def test_abort_on_sensor_fault_and_on_sync_timeout():
    run = _run(_short(((0.0, 1.0),), sensor_fault_at_s=0.12))
    assert run_metrics(run)["shifts_aborted"] == 1
    assert any("sensor" in tr.reason for tr in run.transitions)
    run = _run(_short(((0.0, 1.0),), timeout_sync_s=0.005))
    m = run_metrics(run)
    assert m["shifts_aborted"] == 1 and m["final_gear"] == 1
    _assert_engaged_inside_the_window(run, m)
    assert any("sync timeout" in tr.reason for tr in run.transitions)


def test_transitions_are_logged_with_time_and_reason():
    run = _run(_short(((0.0, 1.0),)))
    names = [(tr.source, tr.target_phase) for tr in run.transitions]
    assert names[:5] == [("in_gear", "unload"), ("unload", "disengage"),
                         ("disengage", "sync"), ("sync", "engage"), ("engage", "reload")]
    assert all(tr.reason and tr.t >= 0.1 for tr in run.transitions)
    assert run_metrics(run)["shifts_completed"] == 1


# ------------------------------------------------------------------ configuration
def _data(**tr):
    d = {"scenario": {"base": "upshift"}, "vehicle": {}, "transmission": {}}
    for k, v in tr.items():
        if k == "gear_ratios":
            d["vehicle"]["gear_ratios"] = v
        elif k == "map":
            d["transmission"]["map"] = v
        else:
            d["transmission"][k] = v
    return d


@pytest.mark.parametrize(("kw", "field"), [
    ({"gear_ratios": [3.778, -1.0]}, "vehicle.gear_ratios[1]"),
    ({"gear_ratios": [3.778, float("nan")]}, "vehicle.gear_ratios[1]"),
    ({"gear_ratios": [1.889, 3.778]}, "vehicle.gear_ratios[1]"),
    ({"speed_window_rad_s": 0.0}, "transmission.speed_window_rad_s"),
    ({"speed_window_rad_s": -1.0}, "transmission.speed_window_rad_s"),
    ({"map": {"upshift_kmh": [[60.0, 75.0, 90.0]], "downshift_kmh": [[60.0, 65.0, 80.0]]}},
     "transmission.map.downshift_kmh[0][0]"),
    ({"map": {"hysteresis_kmh": 0.0}}, "transmission.map.hysteresis_kmh"),
])
def test_bad_transmission_input_names_the_key(kw, field):
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(_data(**kw))
    assert err.value.field == field


def test_bad_transmission_input_exits_2(tmp_path, capsys):
    from camt_mpc.cli import main

    p = tmp_path / "bad.toml"
    p.write_text('[scenario]\nbase = "upshift"\n[vehicle]\ngear_ratios = [1.0, 2.0]\n')
    assert main(["simulate", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "vehicle.gear_ratios[1]" in err[0]


def test_one_speed_scenarios_are_unchanged():
    for name in ("scenario1", "scenario2", "udds"):
        cfg = load_scenario(name)
        assert cfg.transmission is None and "transmission" not in cfg.to_dict()
    assert TransmissionConfig().n_gears == 2


def test_shipped_shift_scenarios_load():
    for name in ("upshift", "downshift", "kickdown-downshift", "wltc3b-shift"):
        cfg = load_scenario(name)
        tr = cfg.transmission
        assert tr is not None and cfg.vehicle.i_g == tr.gear_ratios[tr.initial_gear - 1]


def test_sensor_fault_in_neutral_returns_to_the_original_gear_inside_the_window():
    run = _run(_short(((0.0, 1.0),), sensor_fault_at_s=0.27))   # just after the disengage
    m = run_metrics(run)
    assert m["shifts_aborted"] == 1 and m["final_gear"] == 1
    assert m["engagements"] == 1
    _assert_engaged_inside_the_window(run, m)
    assert any("sensor" in tr.reason and tr.source == "sync" for tr in run.transitions)


def test_engage_retracts_when_the_speed_difference_leaves_the_window():
    cfg = load_scenario("upshift")
    tr, gb = cfg.transmission, gearbox_params(cfg.vehicle, cfg.transmission)
    sup = ShiftSupervisor(tr, gb)
    sup.phase, sup.target, sup.sel, sup.gear, sup.x_ref = Phase.ENGAGE, 2, 2, 1, tr.stroke_m
    wo = 40.0
    dw = 1.01 * tr.retract_fraction * tr.speed_window_rad_s
    cmd = sup.step(0.01, _meas(omega_m=(dw + gb.i_o * wo) * gb.ratios[1], omega_o=wo,
                               x_s=0.5 * tr.overlap_m), 1e-3)
    assert cmd.phase is Phase.SYNC and cmd.x_ref == 0.0
    assert "retract" in sup.log[-1].reason


def test_loaded_teeth_hold_the_sleeve_until_the_torque_is_low():
    gb = _gb()
    i1 = gb.total_ratio(1)
    T_rel = gb.release_torque(gb.m_s * gb.w_s**2 * gb.s_e)   # the servo's stall force
    for T_f, leaves in ((2.0 * T_rel, False), (0.2 * T_rel, True)):
        s = np.array([500.0, 500.0 / i1, T_f / gb.k_f, 500.0 / i1, gb.s_e, 0.0, 0, 0, 0])
        mode = 1
        for _ in range(100):       # 0.1 s of pull-out force, shaft twist held by the state
            mode, _ = _step(gb, s, mode, 1, 0.0, 0.0)
            s[2] = T_f / gb.k_f
            if mode == 0:
                break
        assert (mode == 0) is leaves


def test_shift_map_thresholds_hysteresis_and_time_in_gear():
    from camt_mpc.control.shift_map import ShiftMap

    cfg = load_scenario("upshift")
    smap = ShiftMap(cfg.transmission.map, 2)
    up, down = smap.thresholds(1, 0.15)
    assert up == pytest.approx(67.5) and down == pytest.approx(52.5) and up - down >= 5.0
    assert smap.desired(1, up + 0.1, 0.15) == 2 and smap.desired(1, up - 0.1, 0.15) == 1
    assert smap.desired(2, down - 0.1, 0.15) == 1 and smap.desired(2, down + 0.1, 0.15) == 2
    assert smap.target(1, 100.0, 0.15, time_in_gear_s=0.5) == 1      # min time in gear
    assert smap.target(1, 100.0, 0.15, time_in_gear_s=1.5) == 2
    assert smap.desired(1, 300.0, 0.15) == 2 and smap.desired(2, 300.0, 0.15) == 2


def test_three_speeds_shift_through_every_gear():
    cfg = _short(((0.0, 1.0),))
    tr = replace(cfg.transmission, gear_ratios=(3.778, 2.6, 1.889),
                 shift_commands=((0.1, 2), (0.9, 3)))
    cfg = replace(cfg, transmission=tr)
    run = _run(cfg)
    m = run_metrics(run)
    assert m["shifts_completed"] == 2 and m["final_gear"] == 3
    _assert_engaged_inside_the_window(run, m)


def test_three_speed_map_needs_increasing_upshift_rows():
    d = _data(gear_ratios=[3.778, 2.6, 1.889],
              map={"upshift_kmh": [[60.0, 75.0, 90.0], [50.0, 95.0, 110.0]],
                   "downshift_kmh": [[40.0, 65.0, 80.0], [40.0, 80.0, 95.0]]})
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(d)
    assert err.value.field == "transmission.map.upshift_kmh[1][0]"


@pytest.mark.slow
def test_cli_runs_a_shift_scenario(tmp_path):
    import json

    from camt_mpc.cli import main

    p = tmp_path / "s.toml"
    p.write_text('[scenario]\nbase = "upshift"\nname = "short-up"\n'
                 "[transmission]\nshift_commands = [[0.2, 2]]\nmap = false\n"
                 "[simulation]\nt_end_s = 1.0\n")
    out = tmp_path / "o"
    assert main(["simulate", str(p), "--out", str(out), "--no-figures"]) == 0
    m = json.loads((out / "proposed-shift" / "metrics.json").read_text())
    assert m["shifts_completed"] == 1 and m["engagements_outside_window"] == 0
    import csv

    with open(out / "conventional-shift" / "shifts.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1 and rows[0]["completed"] == "True" and rows[0]["gear_to"] == "2"
    assert float(rows[0]["engagement_speed_diff_rad_s"]) <= m["speed_window_rad_s"]
    assert (out / "proposed-shift" / "transitions.csv").read_text().count("\n") >= 6


def test_a_one_speed_controller_on_a_shift_scenario_is_refused(tmp_path, capsys):
    from camt_mpc.cli import main

    assert main(["simulate", "upshift", "--controllers", "lqr", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "conventional-shift" in err[0] and "lqr" in err[0]
