"""Driveline elements (issue 21, docs/driveline.md): lash events, motor lag, sensor, network."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.cli import main
from camt_mpc.errors import ConfigError
from camt_mpc.model.driveline import (
    BacklashModel,
    EncoderModel,
    MotorTorqueModel,
    encoder_speed,
    lash_torque,
)
from camt_mpc.model.params import VehicleParams
from camt_mpc.model.plant import plant_constants
from camt_mpc.sim import driveline_kernel as dk
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario, scenario_from_dict
from camt_mpc.sim.driveline_config import DrivelineConfig
from camt_mpc.sim.driveline_engine import FIELDS
from camt_mpc.sim.engine import _DT, _HI, _LO, _PC, _TM
from camt_mpc.sim.network import COMMAND, LOST, MEASUREMENT, frame_sequence, link_counts, winners


# ----------------------------------------------------------------------------- kernel harness
def _short(name: str, t_end: float):
    cfg = load_scenario(name)
    return replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end),
                   reference=replace(cfg.reference, steps=((0.0, 18.0), (0.1, 14.0))))


def _kernel_run(z0, n_steps, dt=1e-3, T_m=0.0, lash=0.0, tau=0.0, rate=math.inf, c_m=0.0,
                k_f=6000.0, c_f=42.0):
    """Plant only (a 3-state observer with zero matrices), no road load, constant torque."""
    v = VehicleParams(c_m=c_m, k_f=k_f, c_f=c_f)
    par = np.zeros(dk.NPAR)
    par[_DT] = dt
    par[_TM] = T_m
    par[_LO], par[_HI] = -1.0, 1.0   # the (unused) observer's box
    par[_PC:_PC + 6] = plant_constants(v)
    par[dk._A], par[dk._LASH] = 0.5 * lash, float(lash > 0)
    par[dk._TAU], par[dk._RATE] = (tau if tau > 0 else 1.0), rate
    par[dk._TPK] = par[dk._PPK] = math.inf
    par[dk._LAG] = float(tau > 0)
    s = np.zeros(dk.NP + 3)
    s[:len(z0)] = z0
    region = 1 if z0[2] > 0.5 * lash else (-1 if z0[2] < -0.5 * lash else 0)
    st = np.array([float(region if lash > 0 else 0)])
    rec = np.empty((len(FIELDS), n_steps + 1))
    events = np.zeros((100, 4))
    acc = np.zeros(3)
    z33 = np.zeros((3, 3))
    dk.run_segment(0, n_steps, True, s, np.zeros(1), np.zeros((1, 1)), np.full(1, math.nan), par,
                   np.zeros((1, 3)), np.zeros((4, n_steps + 1)), np.zeros(n_steps + 1), st, z33,
                   z33, np.zeros((3, 1)), np.zeros((1, 3)), np.zeros((2, 3, 1)), rec, events,
                   acc)
    return v, dict(zip(FIELDS, rec, strict=True)), events[:int(acc[0])], acc


def test_free_gap_contact_time_is_analytic():
    """Constant speeds in the gap (no torque, no load): contact at (a - phi0) / rate, off the
    grid, with the impact velocity equal to the twist rate."""
    v = VehicleParams()
    rate = 0.3                                   # rad/s twist rate
    z0 = [v.i * (10.0 + rate), 10.0, 0.0]        # omega_m / i - omega_w = rate
    _, rec, ev, _ = _kernel_run(z0, 40, lash=0.01)
    t_c = BacklashModel(0.01).contact_time(0.0, rate)          # 16.67 ms
    assert ev.shape[0] >= 1 and ev[0, 1] == 1.0
    assert ev[0, 0] == pytest.approx(t_c, abs=1e-10)
    assert ev[0, 2] == pytest.approx(rate, rel=1e-9)
    assert ev[0, 3] == pytest.approx(0.005, abs=1e-11)
    k = int(t_c / 1e-3)
    assert np.all(rec["T_f"][:k + 1] == 0.0) and rec["T_f"][k + 1] > 0


def test_accelerating_gap_contact_time_is_the_quadratic_root():
    """Constant motor torque in the gap: phi is quadratic in t (RK4 is exact for it), so the
    located contact time is the root of phi0 + r0 t + q t^2 / 2 = -a (coast side)."""
    v = VehicleParams()
    T = -20.0
    z0 = [v.i * 10.0, 10.0, 0.002]               # start at rest relative, inside the gap
    _, _, ev, acc = _kernel_run(z0, 200, T_m=T, lash=0.01)
    q = T / (v.J_mg * v.i)                       # d^2 phi / dt^2 (rad/s^2)
    t_c = math.sqrt(2.0 * (-0.005 - 0.002) / q)
    assert ev[0, 1] == -1.0
    assert ev[0, 0] == pytest.approx(t_c, rel=1e-9)
    assert ev[0, 2] == pytest.approx(q * t_c, rel=1e-7)
    assert acc[1] == pytest.approx(t_c, rel=1e-9)               # time in the gap


def test_lash_torque_is_clipped_while_separating():
    k, c, a = 6000.0, 42.0, 0.005
    assert lash_torque(0.006, -1.0, k, c, a, 1) == 0.0          # k 0.001 - 42 < 0: clipped
    assert lash_torque(0.006, 0.01, k, c, a, 1) == pytest.approx(6.42)
    assert lash_torque(-0.006, 1.0, k, c, a, -1) == 0.0
    assert lash_torque(0.0, 5.0, k, c, a, 0) == 0.0
    assert BacklashModel(0.0).torque(0.01, 0.1, k, c) == pytest.approx(64.2)


def test_lag_step_response():
    """A torque step through the first-order lag: 1 - exp(-t / tau)."""
    tau, T = 0.005, 50.0
    _, rec, _, _ = _kernel_run([0.0, 0.0, 0.0, 0.0, 0.0], 40, T_m=T, tau=tau, c_m=0.0)
    t = rec["t"]
    np.testing.assert_allclose(rec["T_delivered"], T * (1 - np.exp(-t / tau)), rtol=0,
                               atol=2e-4 * T)


def test_rate_limit_gives_a_ramp():
    tau, rate, T = 0.002, 2000.0, 50.0
    _, rec, _, _ = _kernel_run([0.0] * 5, 40, T_m=T, tau=tau, rate=rate)
    t = rec["t"]
    ramp = t < (T - rate * tau) / rate - 1e-3         # where (T - T_d) / tau > rate
    np.testing.assert_allclose(rec["T_delivered"][ramp], rate * t[ramp], rtol=1e-12, atol=1e-9)
    assert rec["T_delivered"][-1] == pytest.approx(T, rel=1e-3)
    assert MotorTorqueModel(tau, rate).rate(0.0, T, 0.0) == rate


def test_envelope_constant_power_above_base_speed():
    m = MotorTorqueModel(peak_torque_Nm=280.0, peak_power_W=80000.0)
    assert m.limit(100.0) == 280.0
    assert m.limit(400.0) == pytest.approx(200.0)
    assert m.limit(-400.0) == pytest.approx(200.0)


def test_quantisation_of_a_known_speed():
    N, Tw = 4096, 0.01
    enc = EncoderModel(N, Tw)
    res = enc.resolution
    assert res == pytest.approx(2 * math.pi / (N * Tw))
    omega = 18.0
    for t0 in (0.0, 0.0123, 1.0):
        y = enc.speed(omega * (t0 + Tw), omega * t0)
        assert abs(y - omega) < res
        assert (y / res) == pytest.approx(round(y / res), abs=1e-9)
    # exactly 7 counts per window: 7 resolutions
    assert encoder_speed(7.5 * 2 * math.pi / N, 0.5 * 2 * math.pi / N, N, Tw) \
        == pytest.approx(7 * res)


def test_sensor_in_the_loop_measures_multiples_of_the_resolution():
    cfg = _short("tipin", 0.2)
    res = simulate(build(cfg), "pi")
    T, dt = cfg.controller.T, cfg.simulation.dt_s
    y = res.data["y_meas"][::int(round(T / dt))][1:-1]
    q = cfg.driveline.encoder(T).resolution
    np.testing.assert_allclose(y / q, np.round(y / q), atol=1e-6)
    assert np.max(np.abs(y - res.data["omega_w"][::10][1:-1])) < 2 * q


def test_delay_and_loss_sequences_reproducible_from_the_seed():
    times = np.arange(200) * 0.01
    a = frame_sequence(0.01, 0.004, 0.2, 1e-3, 5, MEASUREMENT, times)
    b = frame_sequence(0.01, 0.004, 0.2, 1e-3, 5, MEASUREMENT, times)
    c = frame_sequence(0.01, 0.004, 0.2, 1e-3, 6, MEASUREMENT, times)
    d = frame_sequence(0.01, 0.004, 0.2, 1e-3, 5, COMMAND, times)
    assert a == b and a != c and a != d
    got = [x for x in a if x is not None]
    assert 0.1 < 1 - len(got) / len(a) < 0.3                  # about 20 % lost
    for x, t in zip(a, times, strict=True):
        if x is not None:
            assert t + 0.01 - 1e-9 <= x * 1e-3 <= t + 0.014 + 1e-3 + 1e-9
    fixed = frame_sequence(0.0105, 0.0, 0.0, 1e-3, 0, COMMAND, times[:3])
    assert fixed == [11, 21, 31]                                # rounded up to the grid


def test_lost_frame_holds_and_late_frame_is_discarded():
    """Newest frame wins: frame 1 is lost (frame 0 stays in force), frame 3 overtakes frame 2
    (2 is discarded as late), frames 4 and 5 arrive together (5 takes effect)."""
    arrival = np.array([3, LOST, 25, 24, 45, 45])
    win, late = winners(arrival)
    assert win == {3: 0, 24: 3, 45: 5}
    assert late == 2
    assert link_counts(arrival) == {"sent": 6, "lost": 1, "late": 2}


def test_network_run_is_reproducible_and_counts_frames():
    cfg = _short("tipin-can", 0.5)
    setup = build(cfg)
    a, b = simulate(setup, "pi"), simulate(setup, "pi")
    np.testing.assert_array_equal(a.data["omega_w"], b.data["omega_w"])
    fr = a.info["driveline"]["frames"]
    assert fr == b.info["driveline"]["frames"]
    assert fr["measurement"]["sent"] == 50 and fr["command"]["sent"] == 50


@pytest.mark.parametrize("name,kind", [("scenario1", "proposed"), ("scenario1", "baseline"),
                                       ("scenario2", "proposed"), ("scenario2", "lqr")])
def test_driveline_off_is_bit_identical(name, kind):
    """The event loop with every element off (and a [driveline] table with lash 0) gives the
    ideal loop's trajectories bit for bit."""
    cfg = load_scenario(name)
    steps = ((0.0, 18.0), (0.5, 25.0)) if name == "scenario2" else cfg.reference.steps
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=1.0, noise_std=0.01),
                  reference=replace(cfg.reference, steps=steps),
                  driveline=DrivelineConfig(lash_rad=0.0))
    assert not cfg.driveline.active
    setup = build(cfg)
    ideal = simulate(setup, kind)
    event = simulate(setup, kind, engine="driveline")
    assert ideal.info["engine"] == "compiled" and event.info["engine"] == "driveline"
    for key in ideal.data:
        np.testing.assert_array_equal(ideal.data[key], event.data[key], err_msg=key)
    assert event.info["driveline"]["n_events"] == 0


@pytest.mark.parametrize("key,value,needle", [
    ("lash_rad", -0.001, "in [0, 0.5] rad"),
    ("frame_loss", 1.0, "[0, 1)"),
    ("frame_loss", -0.1, "[0, 1]"),
    ("measurement_delay_s", float("nan"), "finite"),
    ("command_delay_s", float("inf"), "finite"),
    ("command_delay_s", -0.01, "[0, 1] s"),
    ("sensor_counts_per_rev", 0.5, "integer"),
    ("sensor_counts_per_rev", -3, "integer"),
    ("motor_rate_limit_Nm_per_s", 100.0, "motor_time_constant_s"),   # with tau = 0 below
    ("motor_time_constant_s", 1e-4, "dt_s"),
    ("sensor_window_s", 0.0105, "multiple"),
])
def test_bad_values_rejected(key, value, needle):
    with pytest.raises(ConfigError) as err:
        extra = {"motor_time_constant_s": 0.0} if key == "motor_rate_limit_Nm_per_s" else {}
        scenario_from_dict({"scenario": {"base": "tipin"}, "driveline": {key: value, **extra}})
    msg = str(err.value)
    assert f"driveline.{key}" in msg and needle in msg


def test_unknown_key_and_cli_exit_2(tmp_path, capsys):
    with pytest.raises(ConfigError, match="lash_rad"):
        scenario_from_dict({"driveline": {"lash": 0.01}})
    scen = tmp_path / "bad.toml"
    scen.write_text('[scenario]\nbase = "tipin"\n[driveline]\nframe_loss = 1.5\n')
    assert main(["simulate", str(scen), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "driveline.frame_loss" in err and "1.5" in err


def test_off_by_default_and_listed_when_on():
    assert not load_scenario("scenario1").driveline.active
    assert "driveline" not in load_scenario("scenario2").to_dict()
    d = load_scenario("tipin").to_dict()["driveline"]
    assert d["lash_rad"] == 0.01 and d["sensor_counts_per_rev"] == 4096


def test_tip_scenario_metrics():
    """The shipped tip-in scenario opens and closes the lash: contacts, impact velocity, jerk,
    shuffle and time in the gap are reported, and agree with the recorded trajectory (the gap
    |phi| < a / 2, the twist rate omega_m / i - omega_w, the acceleration from T_f)."""
    cfg = load_scenario("tipin")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=3.0))
    r = simulate(build(cfg), "pi")
    m = r.metrics()
    assert "driveline" in m["metric_groups"]
    d, v, half = r.data, cfg.true_vehicle, 0.5 * cfg.driveline.lash_rad
    t = d["t"]
    dt = float(t[1] - t[0])
    gap = np.abs(d["phi"]) < half
    enter = np.flatnonzero(gap[:-1] & ~gap[1:])          # the grid step of each contact
    assert m["lash_contacts"] == len(enter) >= 2
    assert m["lash_separations"] == int(np.sum(~gap[:-1] & gap[1:]))
    # each separation and contact located inside a step: the gap's time to the grid's
    assert abs(m["time_in_lash_s"] - gap.sum() * dt) <= 2 * dt * (len(enter) + 1)
    rate = np.abs(d["omega_m"] / v.i - d["omega_w"])
    at_contact = [(min(rate[k], rate[k + 1]), max(rate[k], rate[k + 1])) for k in enter]
    worst = max(at_contact, key=lambda ab: ab[1])
    assert 0.95 * worst[0] <= m["impact_velocity_max_rad_s"] <= 1.05 * worst[1]
    assert m["first_impact_s"] == pytest.approx(t[enter[0]], abs=dt)
    acc = v.r_w * (d["T_f"] - d["T_road"]) / v.J_v
    jerk = np.diff(acc) / dt
    assert m["jerk_peak_m_s3"] == pytest.approx(np.max(np.abs(jerk)), rel=1e-9)
    assert m["jerk_rms_m_s3"] == pytest.approx(np.sqrt(np.mean(jerk**2)), rel=1e-9)
    after = acc[t >= cfg.reference.steps[-1][0]]           # from the tip-in (2.5 s)
    assert 0 < m["shuffle_amplitude_m_s2"] <= 0.5 * np.ptp(after)


def test_degradation_study_rows_breakdown_and_files(tmp_path):
    from camt_mpc.study import degradation as dg

    cfg = dg.fault_config(load_scenario("tipin"), "delay", 0.02)
    assert cfg.driveline.measurement_delay_s == cfg.driveline.command_delay_s == 0.02
    assert dg.fault_config(cfg, "resolution", 44).driveline.sensor_counts_per_rev == 44
    with pytest.raises(ConfigError, match="dimension"):
        dg.fault_config(cfg, "wind", 1.0)
    rows = [dict.fromkeys(dg.COLUMNS) | {"dimension": "loss", "size": s, "controller": "pi",
                                         "iae_wheel_speed": iae, "settled": True}
            for s, iae in ((0.0, 1.0), (0.1, 1.5), (0.2, 2.5), (0.4, 1.2))]
    dg._judge(rows)
    assert [r["works"] for r in rows] == [True, True, False, True]
    assert dg.breakdown(rows) == {"loss": {"pi": 0.2}}
    dg.write(tmp_path, rows, cfg, "test", figures=False)
    assert (tmp_path / "degradation.md").read_text().count("| loss |") == 5
    assert "breakdown" in (tmp_path / "degradation.json").read_text()


def test_campaign_fault_dimensions_drawn_and_off_by_default():
    from camt_mpc.study.campaign import CampaignSpec, draw

    base = load_scenario("tipin")
    plain = CampaignSpec(base="tipin", runs=2)
    faulty = CampaignSpec(base="tipin", runs=2, lash_range_rad=(0.0, 0.04),
                          delay_range_s=(0.0, 0.05), loss_range=(0.0, 0.2),
                          counts_per_rev_choices=(44, 4096))
    c0, d0 = draw(plain, base, 1)
    c1, d1 = draw(faulty, base, 1)
    assert c0.driveline == base.driveline and "lash_rad" not in d0
    assert {k: d1[k] for k in d0} == d0                  # the other draws are unchanged
    assert 0 <= d1["lash_rad"] <= 0.04 and c1.driveline.lash_rad == d1["lash_rad"]
    assert c1.driveline.command_delay_s == c1.driveline.measurement_delay_s == d1["delay_s"]
    assert d1["counts_per_rev"] in (44, 4096)
    assert "lash_range_rad" not in plain.to_dict() and "lash_range_rad" in faulty.to_dict()
    with pytest.raises(ConfigError, match="campaign.loss_range"):
        CampaignSpec(loss_range=(0.0, 1.0))


def test_delay_aware_prediction_and_certificate(monkeypatch):
    """No delay: the plain MPC's input; a known delay: x_pred is the ZOH propagation of the
    error model over age + d_c with the command history; every sample is still certified."""
    from scipy.linalg import expm

    from camt_mpc.sim.driveline_engine import Measurement

    setup = build(_short("tipin-can", 0.3))
    ctrl = setup.make_controller("proposed-delay")
    xhat = np.array([1.0, -0.5, 0.001])
    x = np.array([0.0, -0.4, 0.0])
    ctrl.receive(Measurement(0.0, 17.6, 0.0, 0.0))
    np.testing.assert_array_equal(ctrl.predict(0.0, xhat, x), xhat)
    ctrl.receive(Measurement(0.09, 17.6, 0.01, 0.01))
    ctrl._history = [(0.08, np.array([5.0])), (0.09, np.array([-3.0]))]
    xp = ctrl.predict(0.1, xhat, x)
    m = ctrl.model
    from camt_mpc.model.lpv import theta_hat_clipped
    th = theta_hat_clipped(-0.4, 18.0, ctrl.k_a_nominal, m.box.lo[0], m.box.hi[0])
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3:] = m.A0 + th * m.A_theta[0], m.B
    E = expm(M * 0.01)       # [0.09, 0.10]: the command of 0.08; [0.10, 0.11]: that of 0.09
    x1 = E[:3, :3] @ xhat + E[:3, 3:] @ [5.0]
    np.testing.assert_allclose(xp, E[:3, :3] @ x1 + E[:3, 3:] @ [-3.0], rtol=1e-9)
    from camt_mpc.control.mpc import LPVMPCController
    from camt_mpc.online.problem import lmi_blocks
    from camt_mpc.settings import DEFAULT_TOLERANCES

    applied, inner = [], LPVMPCController._applied_point

    def spy(self, att, xs, Fs_prev, z_star):
        out = inner(self, att, xs, Fs_prev, z_star)
        if out[0] is not None:
            applied.append(min(float(np.linalg.eigvalsh(0.5 * (G + G.T))[0])
                               / max(1.0, np.linalg.norm(G, 2))
                               for G in lmi_blocks(att.prob, xs, Fs_prev, out[0])))
        return out

    monkeypatch.setattr(LPVMPCController, "_applied_point", spy)
    res = simulate(setup, "proposed-delay")
    assert res.info["delay_aware"]["predictions"] == 30
    m = res.metrics()
    assert m["mpc_solved_steps"] >= 29 and m["mpc_fallback_steps"] == 0
    # certified: every applied point's LMI blocks, from numpy, are positive semidefinite
    assert len(applied) >= m["mpc_solved_steps"]
    assert min(applied) >= -DEFAULT_TOLERANCES.verify_rel_tol
