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
                    '[simulation]\nt_end_s = 0.5\n[controller]\nsolver = "reference"\n')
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
