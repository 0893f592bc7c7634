"""Claims are computed from runs: a table of small functions over a typed set of runs (issue 7
item 5, issue 8 item 5). Changing a run changes the verdict; a missing run is reported."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.study.claims import (
    CLAIM_TABLE,
    ReproductionRuns,
    evaluate_claims,
    format_claims_table,
)
from camt_mpc.study.reproduce import paper_box, without_aero_change


@pytest.fixture(scope="module")
def runs():
    out = {}
    for s, t_end in (("1", 2.5), ("2", 3.0)):
        cfg = paper_box(load_scenario(f"scenario{s}"))     # as reproduce(): the paper's box
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end))
        setup = build(cfg)
        for kind in ("proposed", "baseline"):
            out[f"s{s}_{kind}"] = simulate(setup, kind)
        if s == "1":
            out["s1_proposed_no_aero"] = simulate(build(without_aero_change(cfg)), "proposed")
    return out


def _by_id(claims):
    return {c.id: c for c in claims}


def test_the_table_has_every_claim_once():
    ids = [spec.id for spec in CLAIM_TABLE]
    assert len(ids) == len(set(ids))
    assert {"G-1", "G-2a", "G-2b", "S1-3", "S1-8", "S2-4", "S2-6"} <= set(ids)
    for spec in CLAIM_TABLE:
        assert spec.criterion and spec.why and spec.needs


def test_a_mistyped_run_name_raises():
    with pytest.raises(ConfigError, match="did you mean 's1_proposed'") as exc:
        ReproductionRuns.from_mapping({"s1_propsed": None})
    assert exc.value.field == "runs.s1_propsed"
    with pytest.raises(ConfigError, match="did you mean"):
        evaluate_claims({"s2_baseline_": None}, model=None)
    with pytest.raises(ConfigError, match="SimulationResult"):
        ReproductionRuns(s1_proposed="not a run")


def test_missing_runs_are_listed_not_dropped():
    claims = evaluate_claims(ReproductionRuns(), model=None)
    assert [c.id for c in claims] == [spec.id for spec in CLAIM_TABLE]
    assert not any(c.evaluated or c.passed for c in claims)
    s13 = _by_id(claims)["S1-3"]
    assert s13.verdict == "NOT EVALUATED"
    assert set(s13.missing) == {"s1_proposed", "s1_proposed_no_aero"}
    text = format_claims_table(claims)
    assert "0 of 0 evaluated claims pass" in text and "not evaluated (" in text
    assert "observer_certificate" in _by_id(claims)["G-1"].missing


@pytest.mark.slow
def test_all_claims_evaluated(runs, paper_model):
    """Every claim with its runs is evaluated; the verdicts checked here are recomputed from
    the runs' data by other means than the claim functions: G-1 with the real numpy
    certificate of the paper's gains, S1-7 with the law F(k-1) xhat(kT) rebuilt from the
    trajectory and the gains, S1-8 from the per-sample log, S1-9 from theta(t)."""
    from camt_mpc.design import certify_observer_gains
    from camt_mpc.paper import PAPER_L

    cert = certify_observer_gains(paper_model, np.array(PAPER_L))
    certificate = {"certified": bool(cert.certified),
                   "max_eig_41": float(np.max(cert.certificate_max_eig))}
    assert certificate["certified"] and certificate["max_eig_41"] < 0
    claims = _by_id(evaluate_claims(runs, paper_model, certificate))
    not_run = {"S2-5", "S2-6"}                     # their extra runs are not in the fixture
    assert all(c.evaluated for k, c in claims.items() if k not in not_run)
    assert all(not claims[k].evaluated for k in not_run)
    # G-1: the error poles of the run's gains, recomputed
    L = np.asarray(runs["s1_proposed"].info["observer_L"])
    re = max(np.linalg.eigvals(Ai - L[j][:, None] @ paper_model.C).real.max()
             for Ai in paper_model.A_vertices for j in range(paper_model.p))
    assert claims["G-1"].passed == (re < 0) and re < 0
    assert claims["G-2a"].passed
    assert claims["G-2b"].passed and claims["G-2b"].baseline["spectral_radius_at_T"] > 1
    # S1-9: theta(t) against the design box, from the trajectory
    lo, hi = runs["s1_proposed"].config.observer.theta_bounds
    theta = runs["s1_proposed"].data["theta"]
    assert claims["S1-9"].passed == bool(np.all((theta >= lo) & (theta <= hi)))
    assert not claims["S1-9"].passed and theta.max() > 0.58   # 0.5815 after t = 1 s (note)
    # S1-7: the unsaturated law F(k-1) xhat(kT), rebuilt from the trajectory and the gains
    # the controller applied (F_init before the first solve), never the clipped output
    r = runs["s1_proposed"]
    d, recs = r.data, r.mpc_records
    per = int(round(r.config.controller.T / r.config.simulation.dt_s))
    F_prev = np.asarray(recs[0].F)       # k = 0 (no information) records F(0) = F(-1)
    u_law = []
    for k in range(len(recs)):
        n = k * per
        xhat = np.array([d["xhat1"][n], d["xhat2"][n], d["xhat3"][n]])
        if k > 0:
            F_prev = np.asarray(recs[k - 1].F)
        u_law.append(float(F_prev.reshape(-1) @ xhat))
    u_law = np.array(u_law)
    np.testing.assert_allclose(u_law, [x.u_unsat for x in recs], rtol=1e-9, atol=1e-9)
    ub = float(r.info["u_max"])
    exceed = int(np.sum(np.abs([x.u_unsat for x in recs]) > ub))
    assert claims["S1-7"].proposed["exceed_samples"] == exceed
    assert claims["S1-7"].passed == (exceed == 0)
    # S1-8: from the per-sample log of both runs
    sol = [x for k in ("s1_proposed", "s2_proposed") for x in runs[k].mpc_records
           if x.branch in ("solved", "fallback")]
    # the verdict uses the machine-independent cost model of the solves (attempts, IPM and
    # tie-break iterations), not their wall-clock times (camt_mpc.study.compute_cost)
    from camt_mpc.study.compute_cost import load_cost_model

    cost = load_cost_model()
    model_ms = max(cost.predict_ms(x.attempts, x.ipm_iterations_total, x.tie_break_iterations)
                   for x in sol)
    T_ms = 1e3 * runs["s1_proposed"].config.controller.T
    ok = (all(x.branch == "solved" for x in sol)
          and not any(x.status.startswith("infeasible") or x.status == "time_limit"
                      for x in sol)
          and model_ms < T_ms)
    s18 = claims["S1-8"].proposed
    assert s18["solves"] == len(sol)
    assert s18["max_model_ms"] == pytest.approx(model_ms)
    assert s18["info_max_wall_ms"] == pytest.approx(max(x.solve_time_ms for x in sol))
    assert claims["S1-8"].passed == ok
    text = format_claims_table(list(claims.values()))
    assert "evaluated claims pass" in text and "why:" in text


@pytest.mark.slow
def test_s1_3_uses_the_run_without_the_change(runs, paper_model):
    c = _by_id(evaluate_claims(runs, paper_model))["S1-3"]
    assert c.passed
    diff = np.max(np.abs(runs["s1_proposed"].data["x2"][runs["s1_proposed"].data["t"] >= 1.0]
                         - runs["s1_proposed_no_aero"].data["x2"][
                             runs["s1_proposed_no_aero"].data["t"] >= 1.0]))
    assert c.proposed["max_abs_x2_diff_after_1s"] == pytest.approx(diff)
    shifted = copy.deepcopy(runs["s1_proposed_no_aero"])     # as if the change moved x2 by 1
    shifted.data["x2"] = shifted.data["x2"] + np.where(shifted.data["t"] >= 1.0, 1.0, 0.0)
    c2 = _by_id(evaluate_claims(dict(runs, s1_proposed_no_aero=shifted), paper_model))["S1-3"]
    assert not c2.passed
    assert c2.proposed["max_abs_x2_diff_after_1s"] == pytest.approx(1.0, abs=0.05)


@pytest.mark.slow
def test_verdicts_follow_the_data(runs, paper_model):
    base = _by_id(evaluate_claims(runs, paper_model))
    assert base["S1-5"].passed
    quiet = copy.deepcopy(runs["s1_baseline"])
    t = quiet.data["t"]
    for i in (1, 2, 3):   # make the baseline as quiet as the proposed loop after 1.5 s
        quiet.data[f"x{i}"] = np.where(t >= 1.5, runs["s1_proposed"].data[f"x{i}"],
                                       quiet.data[f"x{i}"])
    assert not _by_id(evaluate_claims(dict(runs, s1_baseline=quiet), paper_model))["S1-5"].passed
    # S2-3: halving the baseline's torque deviation takes it off the bound -> verdict flips
    low = copy.deepcopy(runs["s2_baseline"])
    low.data["u"] = 0.5 * low.data["u"]
    low.data["T_m"] = low.data["T_m_ref"] + low.data["u"]
    c = _by_id(evaluate_claims(dict(runs, s2_baseline=low), paper_model))["S2-3"]
    assert base["S2-3"].passed and not c.passed
    assert c.baseline["u_saturated_fraction_after_0p1s"] == 0
    # S2-4 reads the road torque of the run, not only the schedule
    flat = copy.deepcopy(runs["s2_proposed"])
    flat.data["T_road"] = np.full_like(flat.data["T_road"], flat.data["T_road"][0])
    assert base["S2-4"].passed
    assert not _by_id(evaluate_claims(dict(runs, s2_proposed=flat), paper_model))["S2-4"].passed
    # S1-7 counts the unsaturated law of the MPC log
    big = copy.deepcopy(runs["s1_proposed"])
    ub = big.info["u_max"]
    big.mpc_records = [replace(x, u_unsat=2 * ub) if k == 30 else replace(x, u_unsat=0.0)
                       for k, x in enumerate(big.mpc_records)]
    c7 = _by_id(evaluate_claims(dict(runs, s1_proposed=big), paper_model))["S1-7"]
    assert not c7.passed and c7.proposed["exceed_samples"] == 1
    big.mpc_records = [replace(x, u_unsat=0.0) for x in big.mpc_records]
    assert _by_id(evaluate_claims(dict(runs, s1_proposed=big), paper_model))["S1-7"].passed


@pytest.mark.slow
def test_general_claims_use_either_scenario(runs, paper_model):
    only2 = {k: v for k, v in runs.items() if k.startswith("s2_")}
    cert = {"certified": True, "max_eig_41": -1e-6}   # an input here: which runs G-1 reads
    claims = _by_id(evaluate_claims(only2, paper_model, cert))
    assert claims["G-1"].passed and claims["G-2a"].passed and claims["G-2b"].evaluated
    assert not claims["S1-1"].evaluated and claims["S1-1"].missing == ("s1_proposed",
                                                                       "s1_baseline")
    assert claims["S1-8"].missing == ("s1_proposed",)
