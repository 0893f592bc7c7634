"""The interior-point kernel against ``tests/data/ipm_golden.json``.

The golden file (``benchmarks/make_ipm_golden.py``) holds the exact outputs (float.hex) of the
kernel on the recorded post-step problems and on a synthetic closed-loop sequence of the paper
problem, warm-started in sequence (the fixed standard blend, ``adaptive_warm=False``) and cold,
and the fingerprint of the machine that made it.

* On a machine with the same fingerprint (CPU, numpy, numba) the outputs must be bit-identical:
  a restructuring of the kernel that keeps the order of the floating-point operations
  reproduces every one of them.
* Elsewhere the BLAS kernels (chosen per CPU) and FMA contraction round differently, so only
  what rounding cannot change is checked: the same status everywhere, gamma to 1e-6 relative,
  the cold-started points to 1e-5 (the minimiser of min gamma is not unique, so a warm-started
  sequence may drift along the optimal face), and the iteration counts within 1 (cold) or 3
  (warm).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from camt_mpc.online.solvers.ipm import InteriorPointSolver

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "ipm_golden.json"
sys.path.insert(0, str(ROOT / "benchmarks"))
from make_ipm_golden import (  # noqa: E402
    build_problem,
    fingerprint,
    fromhex,
    problem_sets,
    run_sequence,
)


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.fixture(scope="module")
def problems(golden) -> dict:
    return problem_sets(golden)


@pytest.fixture(scope="module")
def probs() -> dict:
    return {}


def _same_machine(golden: dict) -> bool:
    return golden.get("machine") == fingerprint()


@pytest.mark.parametrize("mode", ["warm", "cold"])
@pytest.mark.parametrize("key", ["recorded", "synthetic"])
def test_iterates_match_the_golden_file(golden, problems, probs, key, mode):
    pname, seq = problems[key]
    if pname not in probs:
        probs[pname] = build_problem(pname)
    solver = InteriorPointSolver(probs[pname], warm_start=(mode == "warm"),
                                 reuse_certificates=False, adaptive_warm=False)
    got = run_sequence(solver, seq)
    want = golden["sets"][key][mode]
    assert len(got) == len(want)
    exact = _same_machine(golden)
    slack = 3 if mode == "warm" else 1
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g["status"] == w["status"], (key, mode, k)
        if exact:
            assert g["iterations"] == w["iterations"], (key, mode, k)
            assert g["z"] == w["z"], (key, mode, k)
            assert g["S"] == w["S"] and g["Z"] == w["Z"], (key, mode, k)
            assert g["info"] == w["info"], (key, mode, k)
            continue
        assert abs(g["iterations"] - w["iterations"]) <= slack, (key, mode, k)
        assert (g["z"] is None) == (w["z"] is None), (key, mode, k)
        if g["z"] is None:
            continue
        zg, zw = fromhex(g["z"]), fromhex(w["z"])
        assert abs(zg[-2] - zw[-2]) <= 1e-6 * abs(zw[-2]), (key, mode, k)
        if mode == "cold":
            assert np.max(np.abs(zg - zw)) <= 1e-5 * np.max(np.abs(zw)), (key, mode, k)


def test_status_map_covers_every_code():
    from camt_mpc.online.solvers.ipm import STATUS_OF_CODE, codes
    names = [k for k in dir(codes) if k.isupper() and k != "RUNNING"]
    assert sorted(STATUS_OF_CODE) == sorted(getattr(codes, k) for k in names)
    assert codes.RUNNING not in STATUS_OF_CODE


def test_settings_come_from_tol_ipm(probs):
    """max_iter, warm_weight (None = tol.ipm's) and the tolerances are read from tol.ipm."""
    import dataclasses

    from camt_mpc.settings import DEFAULT_TOLERANCES, IPMSettings
    if "paper" not in probs:
        probs["paper"] = build_problem("paper")
    prob = probs["paper"]
    tol = dataclasses.replace(DEFAULT_TOLERANCES, ipm=IPMSettings(max_iter=2, warm_weight=0.5))
    solver = InteriorPointSolver(prob, tol, warm_start=False)
    assert solver.warm_weight == 0.5
    assert InteriorPointSolver(prob, tol, warm_weight=0.25).warm_weight == 0.25
    r = solver.solve(np.zeros(prob.n), np.zeros((prob.m, prob.n)))
    assert r.status == "max_iter" and r.iterations == 2 and r.z is None
    with pytest.raises(ValueError):
        InteriorPointSolver(prob, warm_weight=1.0)
