"""Optional extras (issue 19, item 5): the base install runs ``camt-mpc reproduce``; a
feature whose extra is missing is one line naming the extra (exit 2), never a traceback.

The subprocesses block the optional packages with an import hook (as if only the base
dependencies were installed): ``[peers]`` casadi and osqp, ``[scale]`` dask and pyarrow,
``[fmu]`` fmpy.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OPTIONAL = ("casadi", "osqp", "dask", "distributed", "pyarrow", "fmpy")

_BLOCK = f"""
import sys
BLOCKED = {OPTIONAL!r}

class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)", name=name)
        return None

sys.meta_path.insert(0, Blocker())
from camt_mpc.cli import main
code = main(sys.argv[1:])
leaked = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
print("LEAKED", leaked, file=sys.stderr)
raise SystemExit(code)
"""


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    env["MPLBACKEND"] = "Agg"
    return subprocess.run([sys.executable, "-c", _BLOCK, *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)


def _one_line_error(proc: subprocess.CompletedProcess, extra: str) -> str:
    lines = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("LEAKED")]
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert f"camt-mpc[{extra}]" in lines[0]
    return lines[0]


@pytest.mark.slow
def test_base_install_reproduces_scenario_1(tmp_path):
    out = tmp_path / "rep"
    proc = _run("reproduce", "--scenario", "1", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "LEAKED []" in proc.stderr
    claims = json.loads((out / "claims.json").read_text())
    assert claims["claims"] and (out / "figures" / "fig5.png").is_file()


def test_missing_peers_extra_is_one_line_exit_2(tmp_path):
    line = _one_line_error(_run("simulate", "scenario1", "--controllers", "proposed,nmpc",
                                "--out", str(tmp_path / "o"), cwd=tmp_path), "peers")
    assert "nmpc" in line and "casadi" in line
    _one_line_error(_run("compare", "--scenarios", "scenario1", "--controllers",
                         "linear-mpc", "--out", str(tmp_path / "c"), cwd=tmp_path), "peers")
    assert not (tmp_path / "o").exists() and not (tmp_path / "c").exists()


@pytest.mark.slow
def test_missing_scale_extra_is_one_line_exit_2(tmp_path):
    line = _one_line_error(_run("campaign", "--runs", "1", "--out", str(tmp_path / "c"),
                                cwd=tmp_path), "scale")
    assert "pyarrow" in line
    _one_line_error(_run("compare", "--scenarios", "scenario1", "--controllers", "baseline",
                         "--campaign-runs", "2", "--out", str(tmp_path / "m"),
                         cwd=tmp_path), "scale")
    assert not (tmp_path / "c").exists() and not (tmp_path / "m").exists()


@pytest.mark.slow
def test_base_controllers_and_listing_work_without_extras(tmp_path):
    proc = _run("controllers", cwd=tmp_path)
    assert proc.returncode == 0 and "nmpc" in proc.stdout and "LEAKED []" in proc.stderr
    short = tmp_path / "short.toml"
    short.write_text('[scenario]\nbase = "scenario1"\nname = "short"\n'
                     '[simulation]\nt_end_s = 0.1\n')
    proc = _run("simulate", str(short), "--controllers", "proposed,lqr,pi", "--no-figures",
                "--out", str(tmp_path / "s"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "LEAKED []" in proc.stderr
    assert sorted(p.name for p in (tmp_path / "s").iterdir() if p.is_dir()) == [
        "lqr", "pi", "proposed"]
