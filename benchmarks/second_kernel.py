"""Run the numerics tests (or the whole suite) under a second BLAS kernel and numba CPU target.

The tests must pass with whatever arithmetic the machine gives (issue 18): OpenBLAS picks its
kernel per CPU (``SkylakeX`` on an AVX-512 CPU, ``Haswell``/``Zen`` on others) and numba
compiles for the host CPU. CI (``.ci/run``) runs them with the machine's own choice; this
script runs them once more with both overridden, so that a test whose outcome depends on the
kernel shows up on one machine::

    python benchmarks/second_kernel.py                       # numerics tests, Haswell/haswell
    python benchmarks/second_kernel.py --all                 # the whole suite
    python benchmarks/second_kernel.py --coretype Sandybridge --numba-cpu sandybridge
    python benchmarks/second_kernel.py -- -x -k golden       # extra pytest arguments

which is ``OPENBLAS_CORETYPE=Haswell NUMBA_CPU_NAME=haswell python -m pytest -q <tests>`` with
its own numba cache directory (``NUMBA_CACHE_DIR``, default ``/tmp/numba-<cpu>``) and the
arithmetic fingerprint of the child printed first (it shows the kernel OpenBLAS took; a
coretype that the CPU cannot run is ignored by OpenBLAS). Exit code: pytest's.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the tests whose results are floating-point numerics (solvers, design, closed loop, claims)
NUMERICS_TESTS = ("test_ipm.py", "test_ipm_fuzz.py", "test_ipm_golden.py", "test_tiebreak.py",
                  "test_online.py", "test_design.py", "test_offset_free.py", "test_claims.py",
                  "test_closed_loop.py", "test_baseline.py", "test_peers.py", "test_model.py")


def child_env(coretype: str, numba_cpu: str, cache: str | None) -> dict[str, str]:
    """The environment of the child: the two overrides and a numba cache of its own."""
    env = dict(os.environ)
    env["OPENBLAS_CORETYPE"] = coretype
    env["NUMBA_CPU_NAME"] = numba_cpu
    env["NUMBA_CACHE_DIR"] = cache or f"/tmp/numba-{numba_cpu}"
    return env


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coretype", default="Haswell", help="OPENBLAS_CORETYPE (default Haswell)")
    ap.add_argument("--numba-cpu", default="haswell", help="NUMBA_CPU_NAME (default haswell)")
    ap.add_argument("--cache", default=None, help="NUMBA_CACHE_DIR of the child")
    ap.add_argument("--all", action="store_true", help="the whole suite, not the numerics tests")
    ap.add_argument("pytest_args", nargs="*", help="after --: extra pytest arguments")
    args = ap.parse_args(argv)
    env = child_env(args.coretype, args.numba_cpu, args.cache)
    probe = ("import json; from camt_mpc.fingerprint import arithmetic_fingerprint as f; "
             "print(json.dumps(f()))")
    subprocess.run([sys.executable, "-c", probe], env=env, cwd=ROOT, check=True)
    tests = [] if args.all else [str(Path("tests") / t) for t in NUMERICS_TESTS]
    cmd = [sys.executable, "-m", "pytest", "-q", *tests, *args.pytest_args]
    print(f"OPENBLAS_CORETYPE={env['OPENBLAS_CORETYPE']} NUMBA_CPU_NAME={env['NUMBA_CPU_NAME']} "
          f"NUMBA_CACHE_DIR={env['NUMBA_CACHE_DIR']} {' '.join(cmd)}", flush=True)
    return subprocess.run(cmd, env=env, cwd=ROOT).returncode


if __name__ == "__main__":
    sys.exit(main())
