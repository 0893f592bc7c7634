"""Hybrid closed loop (issue 3, items 2, 3, 9): convergence, saturation, reference step."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


@pytest.fixture(scope="module")
def s1_runs():
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=3.0))
    setup = build(cfg)
    return {kind: simulate(setup, kind) for kind in ("proposed", "baseline")}


def test_scenario1_converges_and_observer_decays(s1_runs):
    r = s1_runs["proposed"]
    d = r.data
    m = r.metrics()
    assert abs(d["x2"][-1]) < 0.05                       # rad/s, 0.3 % of 18 rad/s
    assert m["settling_time_wheel_speed_s"] < 1.5
    e = d["est_err_norm"]
    assert e[-1] < 1e-3 * e[0]                            # observer error decays
    assert m["mpc_fallback_steps"] == 0
    assert m["mpc_steps"] == 300


def test_input_bound_at_every_sample(s1_runs):
    for r in s1_runs.values():
        ub = r.config.controller.u_max
        assert np.max(np.abs(r.data["u"])) <= ub + 1e-12
        assert np.allclose(r.data["T_m"], r.data["T_m_ref"] + r.data["u"])
    # the paper's claim (18): the unsaturated law F(k-1) xhat(k) itself respects the bound in
    # scenario 1 (the clip is never what enforces it); the applied u is its clip, held
    r = s1_runs["proposed"]
    recs, ub = r.mpc_records, r.config.controller.u_max
    u_unsat = np.array([rec.u_unsat for rec in recs])
    assert np.all(np.isfinite(u_unsat)) and np.max(np.abs(u_unsat)) <= ub
    assert np.max(np.abs(u_unsat)) > 0.5 * ub          # the bound is approached, not idle
    np.testing.assert_array_equal([rec.u for rec in recs], np.clip(u_unsat, -ub, ub))
    per = int(round(r.config.controller.T / r.config.simulation.dt_s))
    np.testing.assert_array_equal(r.data["u"][::per][:len(recs)], [rec.u for rec in recs])


def test_zero_order_hold_between_samples(s1_runs):
    d = s1_runs["proposed"].data
    u = d["u"][:-1].reshape(-1, 10)                       # 10 RK4 steps per sample
    assert np.allclose(u, u[:, :1])


def test_baseline_oscillates_more(s1_runs):
    mp = s1_runs["proposed"].metrics()
    mb = s1_runs["baseline"].metrics()
    assert mb["osc_p2p_wheel_speed"] > 10 * mp["osc_p2p_wheel_speed"]


def test_reference_step_shifts_estimate_consistently():
    cfg = load_scenario("scenario2")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=2.5))
    r = simulate(build(cfg), "proposed", solver="ipm")
    d = r.data
    i = int(np.searchsorted(d["t"], 2.0 - 1e-9))
    # the estimated absolute state z* + xhat is continuous across the step
    for k, ref in ((1, "omega_m_ref"), (2, "omega_w_ref"), (3, "phi_ref")):
        before = d[ref][i - 1] + d[f"xhat{k}"][i - 1]
        after = d[ref][i] + d[f"xhat{k}"][i]
        assert after == pytest.approx(before, abs=1e-2 * max(1.0, abs(before)))
    assert d["omega_w_ref"][i] == 25.0 and d["omega_w_ref"][i - 1] == 18.0
    assert d["T_m_ref"][i] > d["T_m_ref"][i - 1]


def test_noise_is_seeded():
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.2, noise_std=0.05, seed=7))
    setup = build(cfg)
    a = simulate(setup, "baseline")
    b = simulate(setup, "baseline")
    assert np.array_equal(a.data["xhat2"], b.data["xhat2"])
    cfg2 = replace(cfg, simulation=replace(cfg.simulation, seed=8))
    c = simulate(build(cfg2), "baseline")
    assert not np.array_equal(a.data["xhat2"], c.data["xhat2"])


@pytest.mark.slow
def test_ipm_and_reference_give_the_same_gains_and_trajectory():
    """The tailored path (IPM + numba analytic centre) and the reference path (CVXPY + Clarabel
    for both stages) give the same gain at every solved sample (1e-3 relative) and the same
    trajectory, because the tie-break makes the applied point unique."""
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.4))
    setup = build(cfg)
    a = simulate(setup, "proposed", solver="ipm")
    b = simulate(setup, "proposed", solver="reference")
    assert a.info["solver"] == "ipm" and b.info["solver"] == "reference"
    assert [r.branch for r in a.mpc_records] == [r.branch for r in b.mpc_records]
    solved = [(ra, rb) for ra, rb in zip(a.mpc_records, b.mpc_records, strict=True)
              if ra.branch == "solved"]
    assert len(solved) == len(a.mpc_records) - 1          # every sample but k = 0
    for ra, rb in solved:
        Fa, Fb = np.asarray(ra.F), np.asarray(rb.F)
        assert np.max(np.abs(Fa - Fb)) <= 1e-3 * np.max(np.abs(Fb)), (ra.k, Fa, Fb)
        assert ra.tie_break == rb.tie_break == "centre"
        assert ra.gamma <= 1.01 * ra.gamma_min * (1 + 1e-9)
    for key in ("omega_m", "omega_w", "phi"):   # relative to the trajectory's own size
        assert np.max(np.abs(a.data[key] - b.data[key])) < 1e-4 * np.max(np.abs(b.data[key]))
