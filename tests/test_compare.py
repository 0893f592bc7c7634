"""camt-mpc compare: one table of every controller on the same scenarios (and draws)."""

from __future__ import annotations

import csv
import json

import pytest

from camt_mpc.cli import main
from camt_mpc.study.compare import COLUMNS, MPC_COLUMNS, markdown_table

SHORT = '[scenario]\nbase = "scenario1"\nname = "short"\n[simulation]\nt_end_s = 0.4\n'


def _read_csv(path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_short_compare_writes_the_table_csv_md_json_and_a_figure(tmp_path, capsys):
    scen = tmp_path / "short.toml"
    scen.write_text(SHORT)
    out = tmp_path / "cmp"
    code = main(["compare", "--scenarios", str(scen), "--controllers", "pi,linear-mpc,baseline",
                 "--out", str(out)])
    assert code == 0
    err = capsys.readouterr().err
    assert f"camt-mpc: wrote {out}" in err and "3 runs" in err

    rows = _read_csv(out / "comparison.csv")
    assert [(r["scenario"], r["controller"]) for r in rows] == [
        ("short", "pi"), ("short", "linear-mpc"), ("short", "baseline")]
    assert list(rows[0]) == ["scenario", "controller", *(c.key for c in COLUMNS)]
    by = {r["controller"]: r for r in rows}
    for key in MPC_COLUMNS:                      # a PI and the baseline have no MPC log
        assert by["pi"][key] == "" and by["baseline"][key] == ""
        assert by["linear-mpc"][key] != ""
    assert int(by["linear-mpc"]["mpc_solved_steps"]) == 40   # 0.4 s at T = 10 ms
    assert by["baseline"]["compute_ms_median"] == ""          # continuous-time law
    assert float(by["pi"]["compute_ms_median"]) > 0
    assert float(by["pi"]["compute_ms_p99"]) >= float(by["pi"]["compute_ms_median"])
    for r in rows:                               # no cycle, no campaign
        assert r["cycle_rms_speed_err_kmh"] == "" and r["campaign_settled_fraction"] == ""
        assert float(r["peak_u_Nm"]) <= 100.0 + 1e-9
        assert float(r["rms_u_Nm"]) <= float(r["peak_u_Nm"])
        assert 0.0 <= float(r["u_saturated_fraction"]) <= 1.0

    md = (out / "comparison.md").read_text()
    assert "camt-mpc compare --scenarios" in md and "cores" in md and "Python" in md
    assert "wall times" in md
    assert "| short | pi |" in md and "MPC solves" in md
    assert "campaign settled" not in md and "cycle RMS" not in md   # empty columns left out

    doc = json.loads((out / "comparison.json").read_text())
    assert doc["config"]["controllers"] == ["pi", "linear-mpc", "baseline"]
    assert doc["config"]["versions"]["cpu_count"] >= 1
    assert [r["controller"] for r in doc["rows"]] == ["pi", "linear-mpc", "baseline"]
    assert doc["rows"][0]["mpc_solved_steps"] is None

    assert (out / "short" / "comparison.png").stat().st_size > 0
    assert (out / "short" / "comparison.pdf").is_file()
    assert (out / "short" / "pi" / "metrics.json").is_file()
    assert not list(out.rglob("trajectory.csv"))  # the folder stays small
    listed = {f["path"] for f in json.loads((out / "manifest.json").read_text())["files"]}
    assert {"comparison.csv", "comparison.md", "comparison.json"} <= listed


def test_compare_with_campaign_runs_fills_the_settled_fraction(tmp_path, capsys):
    scen = tmp_path / "short.toml"
    scen.write_text(SHORT)
    out = tmp_path / "cmp"
    code = main(["compare", "--scenarios", str(scen), "--controllers", "pi,baseline",
                 "--campaign-runs", "2", "--jobs", "1", "--no-figures", "--quiet",
                 "--out", str(out)])
    assert code == 0
    rows = _read_csv(out / "comparison.csv")
    for r in rows:
        frac = float(r["campaign_settled_fraction"])
        assert frac in (0.0, 0.5, 1.0)
    camp = _read_csv(out / "campaign" / "campaign.csv")
    assert sorted((int(r["run"]), r["controller"]) for r in camp) == [
        (0, "baseline"), (0, "pi"), (1, "baseline"), (1, "pi")]
    settled = {k: sum(r["converged"] == "True" for r in camp if r["controller"] == k) / 2
               for k in ("pi", "baseline")}
    assert {r["controller"]: float(r["campaign_settled_fraction"]) for r in rows} == settled
    assert "campaign settled" in (out / "comparison.md").read_text()
    assert not list(out.glob("short/*.png"))


@pytest.mark.slow
def test_drive_cycle_rows_have_no_settling_time_and_the_cycle_error_in_kmh(tmp_path):
    scen = tmp_path / "cycle.toml"
    scen.write_text('[scenario]\nbase = "udds"\nname = "udds-short"\n'
                    '[simulation]\nt_end_s = 5.0\n')
    out = tmp_path / "cmp"
    assert main(["compare", "--scenarios", str(scen), "--controllers", "pi,baseline",
                 "--no-figures", "--quiet", "--out", str(out)]) == 0
    rows = _read_csv(out / "comparison.csv")
    metrics = json.loads((out / "udds-short" / "pi" / "metrics.json").read_text())
    for r in rows:
        assert r["settling_time_s"] == ""
        assert float(r["cycle_rms_speed_err_kmh"]) >= 0
    assert float(rows[0]["cycle_rms_speed_err_kmh"]) == pytest.approx(
        metrics["cycle_rms_speed_err_kmh"], rel=1e-8)
    assert float(rows[0]["peak_twist_rad"]) == pytest.approx(
        metrics["cycle_peak_twist_dev_rad"], rel=1e-8)
    md = (out / "comparison.md").read_text()
    assert "cycle RMS err (km/h)" in md and "settling (s)" not in md


def test_bad_controller_exits_2_with_did_you_mean_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--controllers", "proposed,lqx", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--controllers" in err[0] and "did you mean 'lqr'" in err[0]
    assert not out.exists()


def test_bad_scenario_exits_2_with_did_you_mean(tmp_path, capsys):
    assert main(["compare", "--scenarios", "scenario3", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'scenario2'" in err


def test_markdown_table_rounds_and_marks_not_settled_and_empty_cells():
    row = {c.key: None for c in COLUMNS}
    row.update(scenario="s", controller="pi", settling_time_s=float("inf"),
               iae_x2_rad=0.123456, peak_u_Nm=100.0, u_total_variation_Nm=1634.4)
    table = markdown_table([row])
    assert "| s | pi | not settled | 0.123 | 100 | 1634 |" in table
    assert "MPC solves" not in table  # empty in every row: column left out
