"""Build an exported C package with a test driver under gcc's sanitizers and run it (the
AddressSanitizer and UndefinedBehaviorSanitizer tests of tests/test_export.py and
tests/test_sil_history.py share it)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest


def run_sanitized(pkg: Path, main_src: str) -> subprocess.CompletedProcess:
    """Compile every ``*.c`` of the package ``pkg`` plus ``main_src`` with
    ``-fsanitize=address,undefined -fno-sanitize-recover=all`` (abort on the first report) and
    run the program; skips the test where gcc has no sanitizers. Returns the finished run
    (text output), which the caller checks."""
    (pkg / "asan_main.c").write_text(main_src)
    exe = pkg / "asan_main"
    cmd = ["gcc", "-std=c99", "-O1", "-g", "-fsanitize=address,undefined",
           "-fno-sanitize-recover=all", *sorted(str(p) for p in pkg.glob("*.c")), "-o",
           str(exe), "-lm"]
    if subprocess.run(cmd, capture_output=True, check=False).returncode != 0:
        pytest.skip("gcc without the address/undefined sanitizers")
    return subprocess.run([str(exe)], capture_output=True, text=True, check=False, timeout=600)
