"""The engagement guard: the window under delay, stale readings and lag (docs/shift.md 20)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.control.engage_guard import EngageGuard
from camt_mpc.control.shift_supervisor import Measurements, Phase, ShiftSupervisor
from camt_mpc.errors import ConfigError
from camt_mpc.sim.loader import load_scenario
from camt_mpc.sim.shift_loop import gearbox_params


def _supervisor(guard: bool) -> ShiftSupervisor:
    cfg = load_scenario("upshift")
    tr = replace(cfg.transmission, engage_guard=guard)
    sup = ShiftSupervisor(tr, gearbox_params(cfg.vehicle, tr))
    sup.set_sensor_windows(0.002, 0.01)
    sup.shifts.clear()
    sup.phase, sup.target, sup.sel, sup.gear, sup.t_phase = Phase.SYNC, 2, 2, 1, 0.0
    sup.x_ref = 0.0
    if sup.engage_guard is not None:
        sup.engage_guard.restart()
    return sup


def _profile(rate: float, dw_min: float = -1.5, back: float = 20.0):
    """A speed difference (rad/s, at the sleeve) that falls from 3 rad/s at ``rate`` (rad/s^2)
    through the window to ``dw_min`` (an overshoot: a motor slower than assumed) and comes
    back at ``back`` rad/s^2 to 0."""
    t1 = (dw_min - 3.0) / rate

    def dw(t):
        if t < t1:
            return 3.0 + rate * t
        return min(0.0, dw_min + back * (t - t1))
    return dw


def _sync_until_engage(sup: ShiftSupervisor, true_dw, delay_steps: int, lost: range
                       ) -> float | None:
    """Step the supervisor in SYNC on ``true_dw(t)`` read ``delay_steps`` ms late (frames in
    ``lost`` never arrive: the last one is held) through a 2 ms motor window (the value at its
    centre); return the true speed difference at tooth contact, ``t_c`` after the engage
    command (None: it never engaged)."""
    gb, dt = sup.gb, 0.001
    i2, w_o = gb.ratios[1], 60.0
    held = 0
    for n in range(300):
        t = n * dt
        n_f = max(n - delay_steps, 0)
        if n_f not in lost:
            held = n_f
        tf = held * dt
        dw_r = true_dw(tf - 0.001)
        m = Measurements(0, 0.0, 0.0, (dw_r + gb.i_o * w_o) * i2, w_o, True, 0.0, True,
                         False, 2, 0.5, 0.0, tf)
        sup.step(t, m, dt)
        if sup.phase is Phase.ENGAGE:
            return true_dw(t + sup.t_contact)
    return None


@pytest.mark.parametrize("rate, delay_steps, lost", [(-100.0, 0, range(28, 48)),
                                                     (-65.0, 8, range(0))])
def test_stale_or_late_reading_of_a_fast_speed_difference(rate, delay_steps, lost):
    """A speed difference crossing the window fast and overshooting, read on held frames (20
    lost) or 8 ms late: the check of section 5 sends the sleeve on the stale reading and the
    teeth meet outside the window; the guard engages inside it or holds (counted)."""
    win = 0.94
    dw_old = _sync_until_engage(_supervisor(False), _profile(rate), delay_steps, lost)
    sup = _supervisor(True)
    dw_new = _sync_until_engage(sup, _profile(rate), delay_steps, lost)
    assert dw_old is not None and abs(dw_old) > win        # without the guard: outside
    assert dw_new is None or abs(dw_new) <= win
    assert sup.engage_guard.counts.stale_steps > 0
    if len(lost):
        assert dw_new is not None   # it engages once fresh frames are back


def test_guard_engages_a_slow_speed_difference_on_a_current_reading():
    """The guard is not a ban: a slowly falling speed difference, read now, engages inside
    the engage fraction of the window."""
    sup = _supervisor(True)
    dw = _sync_until_engage(sup, _profile(-20.0, dw_min=0.0), 0, range(0))
    assert dw is not None and abs(dw) <= 0.5 * 0.94
    assert sup.engage_guard.counts.stale_steps == 0


def test_prediction_covers_both_ends_of_the_slope_interval():
    g = EngageGuard(0.5, 0.005, 0.014, 0.002, 0.01)
    g.update(0.0, 0.0, 0.0)
    g.update(0.005, -0.5, 0.0)      # 100 rad/s^2 down at the motor, a = 1 over 5 ms
    assert g.r_m == pytest.approx(-100.0)
    e = g.extrapolation(0.007, 0.005, 4.0, 0.014)   # d_f 2 ms, half-window 1 ms
    assert e == pytest.approx(-100.0 * (0.002 + 0.001 + 0.014) / 4.0)    # -0.425 rad/s
    assert g.may_engage(0.007, 0.005, 0.1, 4.0, 0.47) is False   # s = 1.5: -0.54 rad/s
    assert g.counts.predicted_steps == 1
    assert g.may_engage(0.007, 0.005, 0.4, 4.0, 0.47) is True    # s = 1.5: -0.24 rad/s
    assert g.may_engage(0.007, 0.005, 0.5, 4.0, 0.47) is False   # the reading itself
    assert g.counts.predicted_steps == 1
    assert g.may_engage(0.011, 0.005, 0.4, 4.0, 0.47) is False   # 6 ms old: hold
    assert g.counts.stale_steps == 1 and g.counts.stale_episodes == 1
    g.update(0.005, 5.0, 5.0)       # the same frame again: no new slope
    assert g.r_m == pytest.approx(-100.0)


@pytest.mark.parametrize("key, value", [("engage_slope_growth", -0.1),
                                        ("engage_max_age_s", 2.0), ("engage_guard", "yes")])
def test_guard_keys_are_validated(key, value):
    tr = load_scenario("upshift").transmission
    with pytest.raises(ConfigError, match=f"transmission.{key}"):
        replace(tr, **{key: value})


def _engagements_from_trajectory(run) -> list[float]:
    """The sleeve's speed difference (rad/s) on the last neutral row before each entry into a
    gear, from the recorded plant trajectory (not the event record)."""
    d, gb = run.data, run.setup.gb_plant
    rows = np.flatnonzero((d["mode"][:-1] == 0) & (d["mode"][1:] > 0))
    return [float(d["omega_m"][k] / gb.ratios[int(d["mode"][k + 1]) - 1]
                  - gb.i_o * d["omega_o"][k]) for k in rows]


@pytest.mark.slow
@pytest.mark.parametrize("k, kind", [(16, "proposed-shift"), (17, "conventional-shift")])
def test_campaign_draw_engages_inside_the_window_only_with_the_guard(k, kind):
    """Draws of the campaign of docs/shift.md section 18 (upshift-lash, seed 0; a CAN delay of
    one step, motor lags of 2.7 and 7.7 ms) that engaged outside the window with the check of
    section 5: with the guard every engagement on the trajectory is inside it."""
    from camt_mpc.sim.shift_controllers import shift_factory
    from camt_mpc.sim.shift_design import gear_certificates
    from camt_mpc.sim.shift_loop import build_shift, simulate_shift
    from camt_mpc.study.shift_campaign import ShiftCampaignSpec, draw_shift

    base = load_scenario("upshift-lash")
    certs = gear_certificates(base)
    cfg, _ = draw_shift(ShiftCampaignSpec(base="upshift-lash", runs=k + 1, seed=0), base, k)
    win = cfg.transmission.speed_window_rad_s
    out = {}
    for guard in (False, True):
        c = replace(cfg, transmission=replace(cfg.transmission, engage_guard=guard))
        setup = build_shift(c, certs=certs, ctrl_motor=base.driveline.motor)
        out[guard] = _engagements_from_trajectory(
            simulate_shift(setup, shift_factory(kind)(setup, None)))
    assert any(abs(dw) > win for dw in out[False])      # the draw fails without the guard
    assert out[True] and all(abs(dw) <= win for dw in out[True])
