"""The interior-point kernel as it was before its split into named stages, taken from git.

The single-function kernel (one 623-line function with 37 arguments) is kept out of the tree
(no source file over 700 lines) and read from the repository's history when a benchmark needs
it: ``git show LEGACY_REV:LEGACY_PATH`` is written to a temporary folder and imported as the
module ``ipm_legacy``. Used by ``bench_ipm_kernels.py`` (old against new kernel, interleaved)
and ``make_ipm_golden.py --legacy``.
"""

from __future__ import annotations

import importlib.util
import subprocess
import tempfile
from pathlib import Path
from types import ModuleType

LEGACY_REV = "292b6c9"
"""The last commit with the single-function kernel."""

LEGACY_PATH = "src/camt_mpc/online/solvers/ipm/solver.py"

ROOT = Path(__file__).resolve().parents[1]


def load_legacy() -> ModuleType:
    """Import the legacy kernel module from git history (needs a clone with that commit)."""
    try:
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{LEGACY_REV}:{LEGACY_PATH}"],
                              check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as err:
        raise SystemExit(f"cannot read the legacy kernel from git ({LEGACY_REV}): {err}") from None
    folder = Path(tempfile.mkdtemp(prefix="ipm-legacy-"))
    path = folder / "ipm_legacy.py"
    path.write_text(text, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("ipm_legacy", path)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module
