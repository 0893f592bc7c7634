"""Claims are computed from runs: changing a run changes the verdict (issue 3, item 9)."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.study.claims import evaluate_claims, format_claims_table


@pytest.fixture(scope="module")
def runs():
    out = {}
    for s, t_end in (("1", 2.5), ("2", 3.0)):
        cfg = load_scenario(f"scenario{s}")
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end))
        setup = build(cfg)
        for kind in ("proposed", "baseline"):
            out[f"s{s}_{kind}"] = simulate(setup, kind, solver="reference")
    return out


def _by_id(claims):
    return {c.id: c for c in claims}


def test_all_claims_evaluated(runs, paper_model):
    claims = _by_id(evaluate_claims(runs, paper_model))
    expected = {"G-1", "G-2", "S1-1", "S1-2", "S1-3", "S1-4", "S1-5", "S1-6", "S1-7", "S1-8",
                "S1-9", "S2-1", "S2-2", "S2-3", "S2-4"}
    assert expected <= set(claims)
    assert claims["G-1"].passed and claims["G-2"].passed
    assert claims["S1-7"].passed          # |u| <= ub by construction (saturation)
    assert not claims["S1-9"].passed      # theta = 0.5815 > 0.58 after t = 1 s (note)
    assert claims["S1-9"].proposed["theta_max"] > 0.58
    assert "claims pass" in format_claims_table(list(claims.values()))


def test_verdicts_follow_the_data(runs, paper_model):
    base = _by_id(evaluate_claims(runs, paper_model))
    assert base["S1-5"].passed
    tampered = dict(runs)
    quiet = copy.deepcopy(runs["s1_baseline"])
    t = quiet.data["t"]
    for i in (1, 2, 3):   # make the baseline as quiet as the proposed loop after 1.5 s
        quiet.data[f"x{i}"] = np.where(t >= 1.5, runs["s1_proposed"].data[f"x{i}"],
                                       quiet.data[f"x{i}"])
    tampered["s1_baseline"] = quiet
    assert not _by_id(evaluate_claims(tampered, paper_model))["S1-5"].passed
    low = copy.deepcopy(runs["s2_baseline"])
    low.data["u"] = 0.5 * low.data["u"]
    tampered = dict(runs, s2_baseline=low)
    c = _by_id(evaluate_claims(tampered, paper_model))["S2-3"]
    assert c.baseline["max_abs_u_Nm"] == pytest.approx(0.5 * base["S2-3"].baseline["max_abs_u_Nm"])
