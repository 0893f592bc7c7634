"""Robustness campaign: draws are seeded, the plant differs from the design, rows are complete."""

from __future__ import annotations

import json

import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.sim.config import load_scenario
from camt_mpc.study.campaign import CampaignSpec, draw, run_campaign, save_campaign


def test_draws_are_seeded_and_mismatched():
    spec = CampaignSpec(base="scenario1", runs=3, seed=4)
    base = load_scenario("scenario1")
    a, da = draw(spec, base, 1)
    b, db = draw(spec, base, 1)
    c, dc = draw(spec, base, 2)
    assert da == db and da != dc
    assert a.plant != a.vehicle and a.vehicle == base.vehicle        # design stays nominal
    assert a.road.nominal == base.road.nominal                        # controller's road known
    assert a.road.segments[1][1] != base.road.segments[1][1]          # true road after 1 s


def test_tiny_campaign_runs_and_saves(tmp_path):
    spec = CampaignSpec(base="scenario1", runs=2, seed=0, t_end_s=0.3)
    rows = run_campaign(spec, solver="reference")
    assert len(rows) == 4 and {r["controller"] for r in rows} == {"proposed", "baseline"}
    out = save_campaign(spec, rows, tmp_path / "mc")
    summary = json.loads((out / "campaign.json").read_text())
    assert summary["spec"]["runs"] == 2 and "proposed" in summary["summary"]
    assert (out / "campaign.csv").read_text().count("\n") == 5


def test_bad_spec():
    with pytest.raises(ConfigError, match="campaign.mass_rel"):
        CampaignSpec(mass_rel=1.5)
    with pytest.raises(ConfigError, match="campaign.runs"):
        CampaignSpec(runs=0)
