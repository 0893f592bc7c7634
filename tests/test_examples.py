"""The scripts of examples/ run, and the API reference builds without warnings."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    env["MPLBACKEND"] = "Agg"
    return env


def test_there_are_at_least_three_examples():
    assert len(EXAMPLES) >= 3


@pytest.mark.slow
@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    args = [str(tmp_path / "out")] if script.stem == "reproduce_scenario" else []
    proc = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True,
                          cwd=tmp_path, env=_env(), timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip()
    if args:
        assert (tmp_path / "out" / "manifest.json").is_file()


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("mkdocs") is None and not (
    Path(sys.executable).parent / "mkdocs").exists(), reason="mkdocs not installed (.[docs])")
def test_api_reference_builds_without_warnings(tmp_path):
    exe = Path(sys.executable).parent / "mkdocs"
    cmd = [str(exe)] if exe.exists() else ["mkdocs"]
    proc = subprocess.run([*cmd, "build", "--strict", "-d", str(tmp_path / "site")],
                          capture_output=True, text=True, cwd=ROOT, env=_env(), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "WARNING" not in proc.stderr
    assert (tmp_path / "site" / "api" / "sim" / "index.html").is_file()
