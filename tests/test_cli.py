"""Command line: exit codes, one-line errors, JSON output, atomic output folders."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from camt_mpc.cli import main


def _run(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "camt_mpc.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def test_bad_option_exits_2_with_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--scenario", "3"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scenario" in err[0]


def test_malformed_scenario_exits_2_and_leaves_output_intact(tmp_path):
    out = tmp_path / "out"
    (out / "proposed").mkdir(parents=True)
    keep = out / "proposed" / "metrics.json"
    keep.write_text('{"old": true}\n')
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nbase = "scenario1"\n[controller]\nalpha = 2.0\n')
    proc = _run("simulate", str(bad), "--out", str(out))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "controller.alpha" in lines[0] and "Traceback" not in proc.stderr
    assert keep.read_text() == '{"old": true}\n'
    assert sorted(p.name for p in out.rglob("*")) == ["metrics.json", "proposed"]
    garbage = tmp_path / "garbage.toml"
    garbage.write_text("this is = = not toml")
    proc = _run("simulate", str(garbage), "--out", str(out))
    assert proc.returncode == 2 and "valid TOML" in proc.stderr
    proc = _run("design", "--config", str(tmp_path / "nope.toml"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_simulate_writes_results(tmp_path):
    scen = tmp_path / "short.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\nname = "short"\n'
                    '[simulation]\nt_end_s = 0.5\n[controller]\nsolver = "ipm"\n')
    out = tmp_path / "res"
    proc = _run("simulate", str(scen), "--out", str(out), "--no-figures")
    assert proc.returncode == 0, proc.stderr
    for kind in ("proposed", "baseline"):
        m = json.loads((out / kind / "metrics.json").read_text())
        assert m["controller"] == kind
        cfg = json.loads((out / kind / "config.json").read_text())
        assert cfg["scenario"]["simulation"]["t_end_s"] == 0.5
        assert cfg["seed"] == 0 and "numpy" in cfg["versions"]
        header = (out / kind / "trajectory.csv").read_text().splitlines()[0]
        assert header.startswith("t,omega_m,omega_w,phi")
    assert not list(tmp_path.glob(".res.staging-*"))


def test_design_json_has_the_required_keys():
    proc = _run("design", "--json")
    assert proc.returncode == 0, proc.stderr
    obj = json.loads(proc.stdout)
    for key in ("L", "gamma", "epsilon", "F_star", "certificate_max_eig", "certified",
                "theta_bounds", "observer_poles_max_real"):
        assert key in obj
    assert obj["certified"] is True
    assert len(obj["L"]) == 2 and len(obj["L"][0]) == 3
    assert obj["observer_poles_max_real"] < 0
    assert obj["epsilon"] < 0


def test_output_path_through_a_file_is_a_clear_error(tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("keep me\n")
    assert main(["reproduce", "--scenario", "1", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]
    assert blocker.read_text() == "keep me\n"


def test_version_and_help_state_defaults(capsys):
    from camt_mpc import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and __version__ in capsys.readouterr().out
    for cmd, needles in (("reproduce", ("default: all", "default: results/reproduce",
                                        "--no-figures", "--force", "--quiet")),
                         ("simulate", ("results/simulate/<scenario name>", "udds",
                                       "default: proposed,baseline", "--full-rate")),
                         ("campaign", ("default: 40", "--progress", "--force"))):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        for needle in needles:
            assert needle in text, (cmd, needle)


@pytest.mark.parametrize("argv, needles", [
    (["simulate", "scenario3"], ("a shipped scenario (scenario1, scenario2, udds",
                                 "did you mean 'scenario2'")),
    (["simulate", "scenario1", "--solver", "ipn"], ("ipm, reference, clarabel",
                                                    "did you mean 'ipm'")),
    (["simulate", "scenario1", "--controllers", "proposd"], ("did you mean 'proposed'",)),
    (["bench", "--paths", "clarabl"], ("did you mean 'clarabel'",)),
])
def test_unknown_names_list_the_valid_ones(argv, needles, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    for needle in needles:
        assert needle in err[0]


def test_unknown_cycle_suggests_a_name(tmp_path, capsys):
    scen = tmp_path / "c.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\n[reference]\ncycle = "uds"\n')
    assert main(["simulate", str(scen), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'udds'" in err and "hwfet" in err


def test_foreign_output_folder_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    assert main(["simulate", "scenario1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--force" in err[0] and "manifest.json" in err[0]
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


@pytest.mark.slow
def test_design_report_is_readable():
    proc = _run("design")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for needle in ("paper (51)", "135.3", "gamma", "epsilon", "F*", "(2,2)", "+-",
                   "refine_gain", "theta box"):
        assert needle in out, needle
    import re

    assert not re.search(r"\d\.\d{7,}", out)  # no 16-digit floats
    assert "[[" not in out and "array(" not in out
    assert "camt-mpc: design finished" in proc.stderr


@pytest.mark.slow
def test_simulate_rerun_replaces_the_result_and_writes_a_manifest(tmp_path):
    scen = tmp_path / "short.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\nname = "short"\n'
                    '[simulation]\nt_end_s = 0.3\n')
    out = tmp_path / "res"
    proc = _run("simulate", str(scen), "--out", str(out), "--no-figures",
                "--controllers", "proposed,baseline")
    assert proc.returncode == 0, proc.stderr
    assert f"camt-mpc: wrote {out}" in proc.stderr and "2 runs" in proc.stderr
    man = json.loads((out / "manifest.json").read_text())
    assert "simulate" in man["command"]
    listed = {f["path"] for f in man["files"]}
    assert "proposed/trajectory.csv" in listed and "baseline/metrics.json" in listed
    proc = _run("simulate", str(scen), "--out", str(out), "--no-figures", "--quiet",
                "--controllers", "baseline")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # --quiet: no bars, no summary
    assert sorted(p.name for p in out.iterdir()) == ["baseline", "manifest.json"]


@pytest.mark.slow
def test_simulate_warns_when_theta_leaves_the_box(tmp_path, capsys):
    scen = tmp_path / "short.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\nname = "short"\n'
                    '[simulation]\nt_end_s = 1.2\n')
    assert main(["simulate", str(scen), "--controllers", "proposed", "--no-figures",
                 "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(lines) == 1 and "design box [-0.58, 0.58]" in lines[0]


def test_bench_scenario_is_validated_before_recording(tmp_path, capsys):
    """`camt-mpc bench --scenario FILE`: a bad file is exit 2 with one line, before any run."""
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nbase = "scenario1"\n[controller]\nu_max = -3.0\n')
    assert main(["bench", "--scenario", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller.u_max" in err[0]
    assert main(["bench", "--scenario", str(tmp_path / "missing.toml"), "--quiet"]) == 2
