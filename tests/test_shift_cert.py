"""Certified shift: per-gear designs, dwell time, synchroniser bound (docs/shift.md, 10-12)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from lti_checks import hinf_below

from camt_mpc.design import design_epsilon
from camt_mpc.design.theorem2 import theorem2
from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.paper import PAPER_L
from camt_mpc.sim.loader import load_scenario
from camt_mpc.sim.shift_design import dwell_time, gear_box, gear_certificates, gear_speed_range
from camt_mpc.sim.shift_loop import build_shift, simulate_shift
from camt_mpc.sim.shift_metrics import run_metrics
from camt_mpc.sim.sync_certificate import (
    certified_gains,
    contraction,
    sampled_box,
    sync_certificate,
)
from camt_mpc.sim.transmission import TransmissionConfig


def _run(cfg, kind="conventional-shift"):
    from camt_mpc.sim.registry import get_controller

    setup = build_shift(cfg)
    return simulate_shift(setup, get_controller(kind).factory(setup))


def test_each_gear_is_certified_on_the_box_of_its_speed_range():
    cfg = load_scenario("upshift")
    certs = gear_certificates(cfg)
    k_a = cfg.vehicle.k_a(cfg.road.nominal)
    for c in certs:
        assert c.certified and c.online_verified, c.reason
        assert c.min_margin > 0 and c.decay_rate > 0
        assert all(v > 0 for v in c.block_margins.values())
        w_lo, w_hi = gear_speed_range(cfg, c.gear)
        lo, hi = gear_box(cfg, c.gear)
        # theta = k_a (omega_w + omega_w*) at both ends of the gear's speed range is inside
        assert lo <= 2 * k_a * w_lo <= hi and lo <= 2 * k_a * w_hi <= hi
        # independent of the certificate's code (_margins, decay_rate): the gear's model built
        # here (ratio i_g, motor inertia J_m + J_in, the box), the loop of each vertex pair
        # written from (28)-(29) with the epsilon point's F* and L_j, and X = diag(X1, X2):
        # A X + X A^T <= -decay_rate X, so every pole lies left of -decay_rate / 2, and the
        # Hamiltonian test gives an L2 gain below gamma
        veh = replace(cfg.vehicle, i_g=c.ratio, J_m=cfg.vehicle.J_m + cfg.transmission.J_in)
        model = PolytopicErrorModel.from_vehicle(veh, ParameterBox(lo, hi))
        des = design_epsilon(model, theorem2(model, refine_gain=cfg.observer.refine_gain))
        F, L, X = des.epsilon_info.F_star, np.asarray(c.L), np.asarray(c.X)
        assert np.allclose(des.L, L) and np.all(np.linalg.eigvalsh(X) > 0)
        B, E, C = model.B, model.E, model.C
        for Ai in model.A_vertices:
            for j, Aj in enumerate(model.A_vertices):
                A = np.block([[Aj + B @ F, L[j] @ C], [Ai - Aj, Ai - L[j] @ C]])
                M = A @ X + X @ A.T + c.decay_rate * X
                assert np.max(np.linalg.eigvalsh(0.5 * (M + M.T))) <= 1e-9 * np.abs(M).max()
                assert np.max(np.linalg.eigvals(A).real) <= -0.5 * c.decay_rate
                assert hinf_below(A, np.vstack([np.zeros((3, E.shape[1])), E]),
                                  np.hstack([C, C]), c.gamma)
    # gear 1 ends at the highest upshift speed of the map, gear 2 starts at the lowest downshift
    r_w = cfg.vehicle.r_w
    assert gear_speed_range(cfg, 1)[1] * 3.6 * r_w == pytest.approx(90.0)
    assert gear_speed_range(cfg, 2)[0] * 3.6 * r_w == pytest.approx(40.0)


def test_dwell_time_is_ln_mu_over_lambda_and_mu_bounds_the_jump():
    cfg = load_scenario("upshift")
    certs = gear_certificates(cfg)
    d = dwell_time(certs)
    assert d["mu"] >= 1.0 and d["lambda_1_s"] == pytest.approx(min(c.decay_rate for c in certs))
    assert d["tau_d_s"] == pytest.approx(math.log(d["mu"]) / d["lambda_1_s"])
    # V_b(xi) <= mu V_a(xi) for random xi (the definition of mu)
    rng = np.random.default_rng(0)
    a, b = certs
    S = np.concatenate([a.S, a.S])
    for _ in range(200):
        xi = S * rng.standard_normal(6)
        va = xi @ np.linalg.solve(a.X, xi)
        vb = xi @ np.linalg.solve(b.X, xi)
        assert vb <= d["pairs"]["1->2"] * va * (1 + 1e-9)
        assert va <= d["pairs"]["2->1"] * vb * (1 + 1e-9)
    assert dwell_time([replace(a, certified=False), replace(b, certified=False)])["tau_d_s"] \
        is None


def test_busy_shifting_is_held_back_and_the_loop_stays_bounded():
    cfg = load_scenario("busy-shift")
    run = _run(cfg)
    m = run_metrics(run)
    tau_a, n0 = run.info["dwell"]["tau_a_s"], cfg.transmission.dwell_chatter
    asked = len(cfg.transmission.shift_commands)
    assert tau_a > 1.5                      # the demand asks faster than the certified dwell
    assert m["shifts_started"] <= n0 + cfg.simulation.t_end_s / tau_a < asked
    assert m["shifts_held"] >= 1
    assert any(t.reason.startswith("held: average dwell time") for t in run.transitions)
    assert m["engagements_outside_window"] == 0
    d = run.data
    for key in ("omega_m", "omega_w", "phi", "T_m"):
        assert np.all(np.isfinite(d[key]))
    assert np.max(np.abs(d["phi"])) < 0.2           # rad: the shaft twist stays bounded
    assert np.max(np.abs(d["T_m"])) <= cfg.transmission.motor_torque_max_Nm + 1e-9


def test_without_the_guard_the_busy_demand_shifts_every_time():
    cfg = load_scenario("busy-shift")
    cfg = replace(cfg, transmission=replace(cfg.transmission, dwell_time_s=0.0))
    m = run_metrics(_run(cfg))
    assert m["shifts_started"] == len(cfg.transmission.shift_commands)
    assert m["shifts_held"] == 0


def test_an_uncertified_gear_is_not_shifted_into():
    cfg = load_scenario("upshift")
    cfg = replace(cfg, observer=replace(cfg.observer, gains="explicit", L=PAPER_L),
                  simulation=replace(cfg.simulation, t_end_s=1.0),
                  transmission=replace(cfg.transmission, map=None, shift_commands=((0.1, 2),)))
    setup = build_shift(cfg)
    setup.allowed_gears = {1}
    from camt_mpc.sim.registry import get_controller

    run = simulate_shift(setup, get_controller("conventional-shift").factory(setup))
    m = run_metrics(run)
    assert m["shifts_started"] == 0 and m["final_gear"] == 1
    assert any("no certified design" in t.reason for t in run.transitions)


@pytest.mark.parametrize(("kw", "field"), [
    ({"dwell_time_s": -1.0}, "transmission.dwell_time_s"),
    ({"dwell_time_s": "soon"}, "transmission.dwell_time_s"),
    ({"dwell_chatter": 0}, "transmission.dwell_chatter"),
    ({"dwell_factor": 1.0}, "transmission.dwell_factor"),
])
def test_bad_dwell_input_names_the_key(kw, field):
    with pytest.raises(ConfigError) as err:
        TransmissionConfig(**kw)
    assert err.value.field == field


def test_synchroniser_gain_interval_contracts_at_every_vertex():
    box = sampled_box(0.01, 0.001, 0.002)
    lo, hi = certified_gains(box, 0.45)
    assert lo < hi
    for F in np.linspace(lo, hi, 7):
        assert contraction(F, box) <= 0.45 + 1e-12
        # the true sampled models inside the box contract too (a + b F affine in (a, b))
        for J in np.linspace(0.009, 0.015, 4):
            for c in np.linspace(0.0005, 0.002, 4):
                a = math.exp(-c * 0.002 / J)
                assert abs(a + (1 - a) / c * F) <= 0.45 + 1e-12
    assert contraction(lo - 0.5, box) > 0.45 and contraction(hi + 0.5, box) > 0.45


def test_synchroniser_bound_covers_the_simulated_sync_times():
    cfg = load_scenario("upshift")
    setup = build_shift(cfg)
    cert = sync_certificate(setup)
    assert cert["certified"] and 0 < cert["bound_s"] < cfg.transmission.timeout_sync_s
    run = _run(cfg, "conventional-shift")
    m = run_metrics(run)
    assert m["sync_certificate"]["bound_s"] == pytest.approx(cert["bound_s"])
    # the simulated time in the sync phase of each shift, read from the trajectory's phase
    # record, is within the bound
    from camt_mpc.control.shift_supervisor import PHASE_CODE, Phase

    d = run.data
    dt = float(d["t"][1] - d["t"][0])
    assert run.shifts
    for rec in run.shifts:
        sel = (d["t"] >= rec.t_start) & (d["t"] <= rec.t_end)
        t_sync = float(np.sum(d["phase"][sel] == PHASE_CODE[Phase.SYNC])) * dt
        assert 0 < t_sync <= cert["bound_s"], (t_sync, cert["bound_s"])
    # more friction than the certificate's range: no finite bound (the P synchroniser's offset)
    from camt_mpc.sim import sync_certificate as sc

    old = sc.C_RANGE
    try:
        sc.C_RANGE = (0.0, 20.0)
        assert not sync_certificate(setup)["certified"]
    finally:
        sc.C_RANGE = old


@pytest.mark.slow
def test_proposed_synchroniser_uses_certified_gains_within_the_bound():
    cfg = load_scenario("upshift")
    run = _run(cfg, "proposed-shift")
    s = run_metrics(run)["sync_certificate"]
    assert s["gains_inside"] is True and s["max_sync_time_s"] <= s["bound_s"]


def test_design_command_reports_every_gear(capsys):
    from camt_mpc.cli import main

    assert main(["design", "upshift", "--json", "--quiet"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [g["gear"] for g in rep["gears"]] == [1, 2]
    assert all(g["certified"] and g["min_margin"] > 0 for g in rep["gears"])
    assert rep["dwell"]["tau_d_s"] > 0 and rep["synchroniser"]["bound_s"] > 0


def test_verdicts_count_wins_and_ratios():
    from camt_mpc.study.compare_shift import verdicts

    base = {"scenario": "s", "gears": "1->2", "completed": True, "aborted": False}
    rows = [dict(base, controller="proposed-shift", shift=0, shift_duration_s=0.4),
            dict(base, controller="conventional-shift", shift=0, shift_duration_s=0.6),
            dict(base, controller="proposed-shift", shift=1, shift_duration_s=0.5),
            dict(base, controller="conventional-shift", shift=1, shift_duration_s=0.25)]
    for r in rows:
        for k in ("torque_gap_s", "engagement_speed_diff_rad_s", "engagement_impact_Nms",
                  "peak_jerk_m_s3", "speed_lost_kmh", "twist_estimate_err_max_rad"):
            r[k] = None
    v = [x for x in verdicts(rows) if x["metric"] == "shift_duration_s"][0]
    assert v["proposed-shift_wins"] == 1 and v["other_wins"] == 1
    assert v["mean_ratio_other_over_reference"] == pytest.approx((1.5 + 0.5) / 2)


def test_shift_campaign_draws_are_deterministic_and_resumable(tmp_path):
    from camt_mpc.study.shift_campaign import (
        ShiftCampaignSpec,
        draw_shift,
        run_shift_campaign,
        summarise_shifts,
    )

    spec = ShiftCampaignSpec(runs=2, controllers=("conventional-shift",), t_end_s=1.2)
    base = load_scenario("upshift")
    assert draw_shift(spec, base, 1)[1] == draw_shift(spec, base, 1)[1]
    rows = run_shift_campaign(spec, out_dir=tmp_path / "c")
    assert len(rows) == 2 and (tmp_path / "c" / "campaign.parquet").exists()
    again = run_shift_campaign(spec, out_dir=tmp_path / "c")    # all pairs stored: no rerun
    assert [r["shift_duration_s"] for r in again] == [r["shift_duration_s"] for r in rows]
    s = summarise_shifts(rows)["conventional-shift"]
    assert s["runs"] == 2 and 0 <= s["abort_rate"] <= 1
    assert s["inside_window_share"] in (None, 1.0)


def test_theta_outside_the_gear_box_is_reported():
    cfg = load_scenario("busy-shift")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.5))
    setup = build_shift(cfg)
    from camt_mpc.sim.registry import get_controller

    run = simulate_shift(setup, get_controller("conventional-shift").factory(setup))
    assert run_metrics(run)["theta_outside_gear_box_s"] == 0.0
    run.setup.certificates = [replace(c, box=(10.0, 11.0)) for c in setup.certificates]
    assert run_metrics(run)["theta_outside_gear_box_s"] == pytest.approx(0.5, abs=2e-3)


def test_compare_on_shift_scenarios_writes_one_row_per_shift(tmp_path, capsys):
    from camt_mpc.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--scenarios", "busy-shift", "--controllers", "baseline",
                 "--out", str(out), "--quiet"]) == 0
    rows = json.loads((out / "comparison.json").read_text())["rows"]
    assert [r["shift"] for r in rows] == [0, 1]
    assert {r["controller"] for r in rows} == {"conventional-shift"}
    assert "speed diff. at engagement" in capsys.readouterr().out


@pytest.mark.slow
def test_busy_shifting_with_the_proposed_controller_is_held_and_bounded():
    cfg = load_scenario("busy-shift")
    run = _run(cfg, "proposed-shift")
    m = run_metrics(run)
    assert m["shifts_started"] == cfg.transmission.dwell_chatter and m["shifts_held"] >= 1
    assert m["engagements_outside_window"] == 0 and m["mpc_fallback_fraction"] == 0
    assert np.max(np.abs(run.data["phi"])) < 0.2
