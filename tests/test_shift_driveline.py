"""The [driveline] table in the shift loop (docs/shift.md section 8.1)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.model.driveline import BacklashModel
from camt_mpc.model.gearbox import EV_NONE
from camt_mpc.sim import shift_loop
from camt_mpc.sim.driveline_config import DrivelineConfig
from camt_mpc.sim.loader import load_scenario
from camt_mpc.sim.shift_controllers import shift_factory
from camt_mpc.sim.shift_dl_kernel import NX, advance_dl
from camt_mpc.sim.shift_driveline import ShiftDriveline, shift_driveline
from camt_mpc.sim.shift_loop import RECORD, build_shift, simulate_shift

PHI_LASH = 0.0648 + 0.005     # upshift's initial twist with the 0.01 rad lash closed


def _run(cfg, kind="conventional-shift"):
    setup = build_shift(cfg)
    return simulate_shift(setup, shift_factory(kind)(setup, None))


def _with(cfg, **dl):
    out = replace(cfg, driveline=DrivelineConfig(**dl))
    if dl.get("lash_rad", 0) > 0:
        out = replace(out, initial=replace(cfg.initial, state=(547.7, 39.53, PHI_LASH)))
    return out


@pytest.mark.parametrize("name", ["upshift", "downshift", "kickdown-downshift", "wltc3b-shift"])
def test_shipped_shift_scenarios_run_the_ideal_kernel(name):
    cfg = load_scenario(name)
    setup = build_shift(cfg)
    assert shift_driveline(cfg, setup.gb_plant) is None


def test_driveline_kernel_with_every_element_off_is_bit_identical(monkeypatch):
    """The driveline path forced on with nothing in it reproduces the ideal loop bit for bit
    (so a shift scenario without a [driveline] table is today's result, and the new kernel
    adds only what its elements add)."""
    cfg = load_scenario("upshift")
    ref = _run(cfg)
    monkeypatch.setattr(shift_loop, "shift_driveline", lambda c, gb: ShiftDriveline(c, gb))
    got = _run(cfg)
    assert "T_delivered" in got.data and "T_delivered" not in ref.data
    for k in RECORD:
        assert np.array_equal(ref.data[k], got.data[k], equal_nan=True), k
    assert ref.events == got.events
    assert [vars(x) for x in ref.transitions] == [vars(x) for x in got.transitions]


def _kernel_args(gear):
    cfg = load_scenario("upshift")
    setup = build_shift(cfg)
    P, ratios = setup.gb_plant.kernel_vector()
    return setup, P, ratios, setup.gears[0].observer.kernel_args()


@pytest.mark.parametrize("mode", [0, 1])
def test_lash_closes_at_the_analytic_contact_time(mode):
    """In the gap the shaft carries nothing: with no road load and the motor torque equal to
    its loss, both sides keep their speeds, so the twist closes the gap at the constant rate
    and the located contact is at (a - phi0) / rate (neutral: the output node, the sync phase
    of a shift; in gear: unload/reload)."""
    setup, P, ratios, oargs = _kernel_args(1)
    gb = setup.gb_plant
    b, phi0, rate, w = 0.01, -0.004, 0.2, 30.0
    cfg = _with(setup.config, lash_rad=b)
    dl = ShiftDriveline(cfg, gb)
    s9 = np.zeros(9)
    i = gb.total_ratio(1)
    s9[1] = w
    s9[2] = phi0
    if mode == 1:
        s9[0] = (w + rate) * i
        s9[3] = s9[0] / i
        s9[4] = gb.s_e
    else:
        s9[0] = 400.0
        s9[3] = w + rate
    s = dl.initial_state(s9, mode)
    assert s.size == NX and dl.D[7] == 0.0          # starts in the gap
    T_c = gb.c_m * s[0]
    ev = np.zeros(5)
    dt = 1e-3
    x_ref = gb.s_e if mode == 1 else 0.0
    for n in range(100):
        m = advance_dl(s, n * dt, dt, mode, 0, T_c, x_ref, 0.0, 0.0, P, ratios, dl.D, False,
                       np.zeros(1), w, *oargs, ev, dl.lev)
        assert m == mode and ev[0] == EV_NONE
        if dl.D[8] > 0:
            break
    t_exp = BacklashModel(b).contact_time(phi0, rate)
    assert t_exp == pytest.approx(0.045)
    assert dl.lev[0, 0] == pytest.approx(t_exp, abs=1e-9)
    assert dl.lev[0, 1] == 1 and dl.lev[0, 2] == pytest.approx(rate, rel=1e-9)
    assert dl.events()[0]["kind"] == "contact"


def test_lash_opens_and_closes_inside_the_upshift():
    cfg = _with(load_scenario("upshift"), lash_rad=0.01)
    run = _run(cfg)
    sh = run.shifts[0]
    assert sh.completed
    lash = [e for e in run.events if e["kind"] in ("contact", "separation")]
    contacts = [e for e in lash if e["kind"] == "contact"]
    assert len(contacts) >= 1 and len(lash) >= 2
    assert all(sh.t_start <= e["t"] <= sh.t_end for e in lash)
    # located inside the steps, not on the 1 ms grid
    assert any(abs(e["t"] / 1e-3 - round(e["t"] / 1e-3)) > 1e-3 for e in lash)
    gap = run.data["lash_mode"] == 0
    assert np.any(gap) and np.all(run.data["T_f"][gap] == 0.0)
    assert max(abs(e["impact_velocity_rad_s"]) for e in contacts) > 0


def test_motor_lag_delays_the_disengagement():
    """A lagged motor torque trails the unload ramp, so the true shaft torque is still above
    the sleeve's release torque when the ramp is done: the sleeve leaves later, by less than
    the time constant (docs/shift.md section 8.1)."""
    cfg = load_scenario("upshift")
    tau = 0.05

    def request_to_disengage(run):
        t_dis = next(e["t"] for e in run.events if e["kind"] == "disengage")
        return t_dis - run.shifts[0].t_start

    d0 = request_to_disengage(_run(cfg))
    d1 = request_to_disengage(_run(_with(cfg, motor_time_constant_s=tau)))
    assert 0.005 < d1 - d0 <= tau


def test_envelope_bounds_the_delivered_torque():
    cfg = _with(load_scenario("upshift"), motor_peak_torque_Nm=280.0,
                motor_peak_power_W=80000.0)
    run = _run(cfg)
    lim = np.minimum(280.0, 80000.0 / np.abs(run.data["omega_m"]))
    assert np.all(np.abs(run.data["T_delivered"]) <= lim * (1 + 1e-12))
    binds = np.abs(run.data["T_m"]) > lim + 1e-9
    assert np.any(binds)                 # the synchroniser asks for more than the envelope
    assert run.shifts[0].completed


def test_seeded_noise_is_reproducible():
    cfg = load_scenario("upshift")
    cfg = replace(cfg, simulation=replace(cfg.simulation, noise_std=0.02, seed=3,
                                          t_end_s=8.5))
    a, b = _run(cfg), _run(cfg)
    c = _run(replace(cfg, simulation=replace(cfg.simulation, seed=4)))
    for k in ("omega_w", "omega_m", "omega_w_meas", "T_m"):
        assert np.array_equal(a.data[k], b.data[k]), k
    assert not np.array_equal(a.data["omega_w_meas"], c.data["omega_w_meas"])
    err = a.data["omega_w_meas"] - a.data["omega_w"]
    assert 0.005 < float(np.std(err[1:])) < 0.05


def test_quantised_sensor_reads_counts_over_the_window():
    cfg = _with(load_scenario("upshift"), sensor_counts_per_rev=4096)
    run = _run(replace(cfg, simulation=replace(cfg.simulation, t_end_s=8.5)))
    res = 2 * math.pi / (4096 * 0.01)
    k = np.round(run.data["omega_w_meas"][20:] / res)
    assert np.allclose(run.data["omega_w_meas"][20:], k * res, rtol=0, atol=1e-9)
    assert run.info["driveline"]["sensor_window_s"] == 0.01


def test_command_delay_reaches_the_inverter_late_in_the_shift_loop():
    """The link of sim/network.py in the shift loop (docs/shift.md section 19): with a fixed
    10 ms command delay the inverter's request is the ECU's of 10 steps before."""
    cfg = replace(load_scenario("upshift"), driveline=DrivelineConfig(command_delay_s=0.01))
    run = _run(replace(cfg, simulation=replace(cfg.simulation, t_end_s=1.0)))
    T_ecu, T_inv = run.data["T_m"], run.data["T_delivered"]
    assert np.array_equal(T_inv[10:-1], T_ecu[:-11])
    assert not np.array_equal(T_inv[10:-1], T_ecu[10:-1])
    fr = run.info["driveline"]["frames"]
    assert fr["command"]["delay_max_s"] == pytest.approx(0.01)
    assert fr["command"]["lost"] == 0 and fr["measurement"]["delay_max_s"] == 0.0


def test_shipped_upshift_lash_has_every_element_on():
    cfg = load_scenario("upshift-lash")
    dl = cfg.driveline
    assert dl.lash_rad == 0.01 and dl.motor_time_constant_s == 0.002
    assert dl.motor_rate_limit_Nm_per_s == 2000.0 and dl.sensor_counts_per_rev == 4096
    assert (dl.motor_peak_torque_Nm, dl.motor_peak_power_W) == (280.0, 80000.0)
    assert cfg.initial.state[2] == pytest.approx(PHI_LASH)     # lash closed, drive side
    assert isinstance(shift_driveline(cfg, build_shift(cfg).gb_plant), ShiftDriveline)


@pytest.mark.slow
def test_upshift_lash_never_engages_outside_the_window():
    """With the real driveline the peer's synchroniser, planned within the rate limit
    (docs/shift.md section 17; it never synchronised in section 8.1), completes the shift and
    engages inside the window."""
    from camt_mpc.sim.shift_metrics import run_metrics

    run = _run(load_scenario("upshift-lash"))
    m = run_metrics(run)
    assert m["engagements_outside_window"] == 0
    # from the trajectory, not the event record: the sleeve's speed difference on the last
    # neutral row before each entry into a gear is inside the window
    d, gb, win = run.data, run.setup.gb_plant, run.setup.tr.speed_window_rad_s
    rows = np.flatnonzero((d["mode"][:-1] == 0) & (d["mode"][1:] > 0))
    assert len(rows) == m["engagements"]
    for k in rows:
        g = int(d["mode"][k + 1])
        assert abs(d["omega_m"][k] / gb.ratios[g - 1] - gb.i_o * d["omega_o"][k]) <= win
    assert m["shifts_aborted"] == 0 and m["shifts_completed"] >= 1
    assert m["driveline"]["lash_contacts"] >= 1
