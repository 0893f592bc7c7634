"""The success paths, checked by their content (issue 19, item 6): what ``reproduce`` writes
(claims.json, claims.txt, the figures), ``camt-mpc bench`` and :mod:`camt_mpc.study.replay`,
:func:`camt_mpc.plotting.figure6` and :func:`camt_mpc.plotting.plot_campaign`."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from test_figures import fake_run

from camt_mpc.cli import main
from camt_mpc.plotting import PNG_DPI, figure5, figure6, plot_campaign
from camt_mpc.sim.config import load_scenario
from camt_mpc.study.claims import CLAIM_TABLE

SHORT = '[scenario]\nbase = "scenario1"\nname = "short"\n[simulation]\nt_end_s = 0.3\n'


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.mark.slow
def test_reproduce_writes_claims_and_figures_of_its_runs(tmp_path):
    from camt_mpc.study.reproduce import reproduce

    out = tmp_path / "rep"
    rep = reproduce(("1",), out, report=None, figures=True)
    data = json.loads((out / "claims.json").read_text())
    # claims.json: every claim of the table, in order, with the verdicts of the evaluation
    assert [c["id"] for c in data["claims"]] == [s.id for s in CLAIM_TABLE]
    by_id = {c.id: c for c in rep.claims}
    for c in data["claims"]:
        assert c["verdict"] == by_id[c["id"]].verdict
        assert c["verdict"] in ("PASS", "FAIL", "NOT EVALUATED")
    assert data["passed"] == sum(c["verdict"] == "PASS" for c in data["claims"])
    assert data["total"] == len(CLAIM_TABLE)
    # scenario 2's claims have no runs here: listed as not evaluated, naming what is missing
    s21 = next(c for c in data["claims"] if c["id"] == "S2-1")
    assert s21["verdict"] == "NOT EVALUATED" and "s2_proposed" in s21["missing"]
    # the S1-7 numbers are the run's: samples = its MPC log
    s17 = next(c for c in data["claims"] if c["id"] == "S1-7")
    assert s17["proposed"]["samples"] == len(rep.runs["s1_proposed"].mpc_records)
    # claims.txt is the printed table, one line per claim verdict
    text = (out / "claims.txt").read_text()
    assert text == rep.claims_table() + "\n"
    for c in data["claims"]:
        assert any(ln.startswith(c["id"]) and c["verdict"] in ln for ln in text.splitlines())
    # Fig. 5 only (scenario 1): a PDF and a PNG at PNG_DPI of the figure of these runs
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert figs == ["fig5.pdf", "fig5.png"]
    fig = figure5(rep.runs["s1_proposed"], rep.runs["s1_baseline"])
    w, h = fig.get_size_inches()
    assert _png_size(out / "figures" / "fig5.png") == pytest.approx(
        (w * PNG_DPI, h * PNG_DPI), abs=2)
    assert (out / "figures" / "fig5.pdf").read_bytes()[:5] == b"%PDF-"
    # each run's metrics.json is its metrics
    m = json.loads((out / "scenario1" / "proposed" / "metrics.json").read_text())
    assert m["settling_time_wheel_speed_s"] == pytest.approx(
        rep.runs["s1_proposed"].metrics()["settling_time_wheel_speed_s"])


def test_figure6_draws_the_runs_it_is_given():
    prop, base = fake_run("proposed"), fake_run("baseline")
    fig = figure6(prop, base)
    axes = fig.axes
    assert len(axes) == 4                 # (a)-(c) states, (d) estimation error; no input
    for ax, (key, ref, est) in zip(axes[:3], (("omega_m", "omega_m_ref", "xhat1"),
                                               ("omega_w", "omega_w_ref", "xhat2"),
                                               ("phi", "phi_ref", "xhat3")), strict=True):
        ys = [ln.get_ydata() for ln in ax.get_lines()]
        assert len(ys) == 4               # reference, proposed, its estimate, baseline
        np.testing.assert_array_equal(ys[0], prop.data[ref])
        np.testing.assert_array_equal(ys[1], prop.data[key])
        np.testing.assert_array_equal(ys[2], prop.data[ref] + prop.data[est])
        np.testing.assert_array_equal(ys[3], base.data[key])
    est_lines = axes[3].get_lines()
    assert axes[3].get_yscale() == "log"
    assert any(np.allclose(ln.get_ydata(), prop.data["est_err_norm"][:len(ln.get_ydata())])
               for ln in est_lines)
    assert "Fig. 6" in fig._suptitle.get_text()


def test_plot_campaign_boxes_hold_the_finite_values_of_each_controller():
    rows = []
    for run in range(5):
        rows.append({"run": run, "controller": "proposed",
                     "settling_time_wheel_speed_s": 0.6 + 0.01 * run,
                     "final_abs_wheel_speed_err": 0.01 * run, "iae_wheel_speed": 1.0 + run,
                     "peak_abs_twist_dev_rad": 0.3, "osc_p2p_wheel_speed": 0.0,
                     "max_abs_u_Nm": 100.0})
        rows.append({"run": run, "controller": "baseline",
                     "settling_time_wheel_speed_s": float("inf") if run < 3 else 4.0,
                     "final_abs_wheel_speed_err": None, "iae_wheel_speed": 7.0,
                     "peak_abs_twist_dev_rad": 0.29, "osc_p2p_wheel_speed": 2.0,
                     "max_abs_u_Nm": 100.0})
    fig = plot_campaign(rows, ("proposed", "baseline"))
    settle = fig.axes[0]
    labels = [t.get_text() for t in settle.get_xticklabels()]
    assert labels == ["proposed\n5/5 settled", "baseline\n2/5 settled"]
    # the box of each controller spans the finite values only (whiskers at min and max)
    whiskers = [ln.get_ydata() for ln in settle.lines if len(ln.get_ydata()) == 2]
    tops = sorted({float(max(w)) for w in whiskers})
    assert 0.64 in [round(t, 10) for t in tops] and 4.0 in tops
    assert "5 draws" in fig._suptitle.get_text()


@pytest.mark.slow
def test_replay_records_every_solve_and_bench_replays_them(tmp_path, capsys):
    from camt_mpc.sim.closed_loop import build, simulate
    from camt_mpc.study.replay import record_closed_loop_problems, recorded_bench

    scen = tmp_path / "short.toml"
    scen.write_text(SHORT)
    prob, problems = record_closed_loop_problems((str(scen),))
    cfg = load_scenario(scen)
    res = simulate(build(cfg), "proposed")
    solves = [x for x in res.mpc_records if x.branch in ("solved", "fallback")]
    assert len(problems) == len(solves) == len(res.problem_log) > 0
    for (xs, Fs), (xs2, Fs2) in zip(problems, res.problem_log, strict=True):
        np.testing.assert_allclose(xs, xs2, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(Fs, Fs2, rtol=1e-12, atol=1e-15)
    assert prob.alpha == cfg.controller.alpha        # the nominal-alpha problem
    out = recorded_bench(paths=["reference", "ipm"], progress=False, scenario=str(scen))
    assert out["n_problems"] == len(problems)
    for path in ("reference", "ipm"):
        r = out["paths"][path]
        assert r["failures"] == 0 and r["max_violation"] <= 1e-6
    assert out["paths"]["ipm"]["max_gamma_rel_err"] < 1e-4
    # the command line prints the same replay as one JSON object
    assert main(["bench", "--json", "--scenario", str(scen), "--paths", "reference,ipm",
                 "--quiet"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["n_problems"] == len(problems)
    assert set(printed["paths"]) == {"reference", "ipm"}
    assert printed["paths"]["ipm"]["failures"] == 0
