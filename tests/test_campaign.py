"""Robustness campaign: seeded draws, resumable output, identical rows whatever the executor."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.sim.config import load_scenario
from camt_mpc.study.campaign import (
    TIMING_COLUMNS,
    CampaignSpec,
    draw,
    format_summary,
    run_campaign,
    run_pair,
    save_campaign,
    summarise,
)

SPEC = CampaignSpec(base="scenario1", runs=3, seed=5, t_end_s=0.3)


def _table(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows).drop(columns=list(TIMING_COLUMNS)).reset_index(drop=True)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    return out, run_campaign(SPEC, out_dir=out)


def test_draws_are_seeded_and_mismatched():
    spec = CampaignSpec(base="scenario1", runs=3, seed=4)
    base = load_scenario("scenario1")
    a, da = draw(spec, base, 1)
    b, db = draw(spec, base, 1)
    c, dc = draw(spec, base, 2)
    assert da == db and da != dc
    assert da["seed"] == 5 and a.simulation.seed == 5
    assert a.plant != a.vehicle and a.vehicle == base.vehicle        # design stays nominal
    assert a.road.nominal == base.road.nominal                        # controller's road known
    assert a.road.segments[1][1] != base.road.segments[1][1]          # true road after 1 s


@pytest.mark.slow
def test_campaign_files_and_summary(uninterrupted, tmp_path):
    out, rows = uninterrupted
    assert [(r["run"], r["controller"]) for r in rows] == [
        (k, c) for k in range(3) for c in ("proposed", "baseline")]
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["status"] == "complete" and meta["spec"]["runs"] == 3 and meta["seed"] == 5
    assert "numpy" in meta["versions"] and meta["summary"]["proposed"]["runs"] == 3
    assert not list((out / "parts").glob("*.parquet"))               # merged
    df = pd.read_parquet(out / "campaign.parquet")
    assert len(df) == 6 and {"seed", "m_v", "converged", "iae_wheel_speed"} <= set(df.columns)
    assert (out / "campaign.csv").read_text().count("\n") == 7
    save_campaign(SPEC, rows, tmp_path / "mem")
    assert len(pd.read_parquet(tmp_path / "mem" / "campaign.parquet")) == 6


def test_summary_counts_non_settled_runs():
    rows = [{"controller": "a", "run": k, "settling_time_wheel_speed_s": v,
             "final_abs_wheel_speed_err": 0.1 * k, "mpc_fallback_steps": None}
            for k, v in enumerate([0.5, float("inf"), 1.5, float("inf")])]
    s = summarise(rows)["a"]
    assert s["settled_runs"] == 2 and s["settled_fraction"] == 0.5
    st = s["settling_time_s_settled_runs_only"]
    assert st["n"] == 2 and st["max"] == 1.5 and st["median"] == 1.0
    assert s["estimation_error_final"] is None
    text = format_summary(summarise(rows))
    assert "2 (50.0 %)" in text and "settled only" in text


@pytest.mark.slow
def test_interrupted_campaign_resumes_to_the_same_table(uninterrupted, tmp_path):
    _, full = uninterrupted
    out = tmp_path / "mc"

    def stop_after_three(done: int, total: int) -> None:
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(SPEC, out_dir=out, progress=stop_after_three)
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["status"] == "interrupted" and meta["pairs_done"] == 3
    assert len(pd.read_parquet(out / "campaign.parquet")) == 3       # consistent partial file
    seen: list[int] = []
    rows = run_campaign(SPEC, out_dir=out, progress=lambda d, t: seen.append(d))
    assert seen[0] == 3 and seen[-1] == 6 and len(seen) == 4         # only 3 pairs recomputed
    pd.testing.assert_frame_equal(_table(rows), _table(full))
    pd.testing.assert_frame_equal(_table(pd.read_parquet(out / "campaign.parquet")
                                         .to_dict("records")), _table(full))
    with pytest.raises(ConfigError, match="spec.runs 3 \\(now 4\\)"):
        run_campaign(CampaignSpec(base="scenario1", runs=4, seed=5, t_end_s=0.3), out_dir=out)


@pytest.mark.slow
def test_reused_controller_gives_the_row_of_a_fresh_one(uninterrupted):
    _, full = uninterrupted
    base = load_scenario("scenario1")
    cfg, drawn = draw(SPEC, base, 2)
    fresh = run_pair(cfg, drawn, "proposed", reuse_controller=False)
    reused = [r for r in full if r["run"] == 2 and r["controller"] == "proposed"][0]
    pd.testing.assert_frame_equal(_table([fresh]), _table([reused]))


@pytest.mark.slow
def test_dask_and_process_pool_give_identical_rows(uninterrupted):
    _, full = uninterrupted
    pool = run_campaign(SPEC, jobs=2)
    dask = run_campaign(SPEC, jobs=2, executor="dask")
    pd.testing.assert_frame_equal(_table(pool), _table(full))
    pd.testing.assert_frame_equal(_table(dask), _table(full))


def test_bad_spec():
    with pytest.raises(ConfigError, match="campaign.mass_rel"):
        CampaignSpec(mass_rel=1.5)
    with pytest.raises(ConfigError, match="campaign.runs"):
        CampaignSpec(runs=0)
    with pytest.raises(ConfigError, match="--executor"):
        run_campaign(SPEC, executor="slurm")


@pytest.mark.slow
def test_cli_campaign_resumes_and_refuses_another_spec(tmp_path, capsys):
    from camt_mpc.cli import main

    args = ["campaign", "--base", "scenario1", "--runs", "1", "--t-end", "0.1", "--jobs", "1",
            "--controllers", "baseline", "--out", str(tmp_path / "mc")]
    assert main([*args, "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "settled (2 % band)" in out and "1 rows" in out
    assert main(args) == 0                                  # resumed: nothing left to compute
    assert (tmp_path / "mc" / "campaign.png").stat().st_size > 0
    capsys.readouterr()
    assert main([*args[:3], "--runs", "2", *args[5:], "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "spec.runs 1 (now 2)" in err[0]
